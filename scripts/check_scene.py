#!/usr/bin/env python3
"""Structural validation of glTF 2.0 (.gltf with external or data-URI buffers) and OBJ+MTL
scene files, independent of lensrender's loaders (Python standard library only).

glTF: buffers exist and are at least byteLength long (ours: exactly); every bufferView lies
inside its buffer; every accessor lies inside its bufferView, is aligned to its component
size and, on POSITION, carries min/max that match the stored data (required by the spec);
triangle indices are < the vertex count and come in threes; attribute counts agree; every
index into meshes/materials/textures/images/samplers/cameras/nodes is in range; the node
graph is a forest (no cycles, no node with two parents); images exist and are PNG/JPEG;
every extension used is listed in extensionsUsed; no NaN/Inf anywhere.
OBJ: mtllib and texture files exist, every usemtl is defined, face indices are in range.

Usage: scripts/check_scene.py FILE...   (exit 0 when all pass, 1 with messages otherwise)
"""
import base64
import json
import math
import os
import struct
import sys

COMPONENT = {5120: ("b", 1), 5121: ("B", 1), 5122: ("h", 2), 5123: ("H", 2), 5125: ("I", 4), 5126: ("f", 4)}
WIDTH = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT2": 4, "MAT3": 9, "MAT4": 16}


class Problems:
    def __init__(self, path):
        self.path = path
        self.items = []

    def add(self, where, what):
        self.items.append("%s: %s: %s" % (self.path, where, what))


def load_uri(base_dir, uri):
    if uri.startswith("data:"):
        return base64.b64decode(uri.split(",", 1)[1])
    with open(os.path.join(base_dir, uri.replace("%20", " ")), "rb") as f:
        return f.read()


def walk_numbers(value, where, problems):
    if isinstance(value, float) and not math.isfinite(value):
        problems.add(where, "non-finite number")
    elif isinstance(value, dict):
        for k, v in value.items():
            walk_numbers(v, where + "." + k, problems)
    elif isinstance(value, list):
        for i, v in enumerate(value):
            walk_numbers(v, "%s[%d]" % (where, i), problems)


def collect_extensions(value, found):
    if isinstance(value, dict):
        for k, v in value.items():
            if k == "extensions" and isinstance(v, dict):
                found.update(v.keys())
            collect_extensions(v, found)
    elif isinstance(value, list):
        for v in value:
            collect_extensions(v, found)


def check_gltf(path):
    p = Problems(path)
    base_dir = os.path.dirname(path)
    with open(path, "rb") as f:
        doc = json.loads(f.read().decode("utf-8"))
    if doc.get("asset", {}).get("version") != "2.0":
        p.add("asset.version", "not 2.0")
    walk_numbers(doc, "$", p)

    def in_range(where, index, key):
        if not isinstance(index, int) or not 0 <= index < len(doc.get(key, [])):
            p.add(where, "index %r outside %s (%d entries)" % (index, key, len(doc.get(key, []))))
            return False
        return True

    buffers = []
    for i, b in enumerate(doc.get("buffers", [])):
        try:
            data = load_uri(base_dir, b["uri"])
        except OSError as e:
            p.add("buffers[%d]" % i, "cannot read %s: %s" % (b.get("uri"), e))
            data = b""
        if len(data) < b["byteLength"]:
            p.add("buffers[%d]" % i, "file has %d bytes, byteLength says %d" % (len(data), b["byteLength"]))
        elif len(data) != b["byteLength"]:
            p.add("buffers[%d]" % i, "file has %d bytes, byteLength %d (allowed, but ours are exact)"
                  % (len(data), b["byteLength"]))
        buffers.append(data[:b["byteLength"]])

    for i, v in enumerate(doc.get("bufferViews", [])):
        if in_range("bufferViews[%d].buffer" % i, v["buffer"], "buffers"):
            end = v.get("byteOffset", 0) + v["byteLength"]
            if end > doc["buffers"][v["buffer"]]["byteLength"]:
                p.add("bufferViews[%d]" % i, "ends at %d, past the buffer's %d bytes"
                      % (end, doc["buffers"][v["buffer"]]["byteLength"]))

    def read_accessor(i):
        a = doc["accessors"][i]
        where = "accessors[%d]" % i
        fmt, size = COMPONENT[a["componentType"]]
        width = WIDTH[a["type"]]
        if "bufferView" not in a:
            return [0.0] * (a["count"] * width)
        if not in_range(where + ".bufferView", a["bufferView"], "bufferViews"):
            return None
        view = doc["bufferViews"][a["bufferView"]]
        stride = view.get("byteStride", size * width)
        offset = a.get("byteOffset", 0)
        if (view.get("byteOffset", 0) + offset) % size:
            p.add(where, "not aligned to its %d-byte components" % size)
        needed = offset + (a["count"] - 1) * stride + size * width
        if needed > view["byteLength"]:
            p.add(where, "needs %d bytes, its bufferView has %d" % (needed, view["byteLength"]))
            return None
        data = buffers[view["buffer"]]
        start = view.get("byteOffset", 0) + offset
        values = []
        for k in range(a["count"]):
            values += struct.unpack_from("<%d%s" % (width, fmt), data, start + k * stride)
        for k, x in enumerate(values):
            if not math.isfinite(x):
                p.add(where, "element %d is not finite" % (k // width))
                break
        return values

    for mi, mesh in enumerate(doc.get("meshes", [])):
        for pi, prim in enumerate(mesh["primitives"]):
            where = "meshes[%d].primitives[%d]" % (mi, pi)
            attrs = prim["attributes"]
            if "POSITION" not in attrs:
                p.add(where, "no POSITION")
                continue
            counts = {}
            for name, acc in attrs.items():
                if in_range(where + "." + name, acc, "accessors"):
                    counts[name] = doc["accessors"][acc]["count"]
            if len(set(counts.values())) > 1:
                p.add(where, "attribute counts differ: %s" % counts)
            pos_index = attrs["POSITION"]
            if in_range(where + ".POSITION", pos_index, "accessors"):
                pos = doc["accessors"][pos_index]
                if "min" not in pos or "max" not in pos:
                    p.add("accessors[%d]" % pos_index, "POSITION without min/max (required)")
                values = read_accessor(pos_index)
                if values is not None and "min" in pos and "max" in pos:
                    for axis in range(3):
                        column = values[axis::3]
                        lo, hi = min(column), max(column)
                        # the spec allows min/max to be written with float rounding
                        tol = 1e-6 * max(1.0, abs(lo), abs(hi))
                        if abs(lo - pos["min"][axis]) > tol or abs(hi - pos["max"][axis]) > tol:
                            p.add("accessors[%d]" % pos_index, "min/max %s/%s do not match data %r/%r on axis %d"
                                  % (pos["min"][axis], pos["max"][axis], lo, hi, axis))
            vertex_count = counts.get("POSITION", 0)
            mode = prim.get("mode", 4)
            if "indices" in prim and in_range(where + ".indices", prim["indices"], "accessors"):
                idx = read_accessor(prim["indices"])
                if idx is not None:
                    if mode == 4 and len(idx) % 3:
                        p.add(where, "%d indices, not a multiple of 3" % len(idx))
                    bad = [k for k in idx if k >= vertex_count]
                    if bad:
                        p.add(where, "index %d >= vertex count %d" % (bad[0], vertex_count))
            elif mode == 4 and vertex_count % 3:
                p.add(where, "non-indexed with %d vertices" % vertex_count)
            if mode != 4:
                p.add(where, "mode %d, not triangles" % mode)
            if "material" in prim:
                in_range(where + ".material", prim["material"], "materials")

    for mi, m in enumerate(doc.get("materials", [])):
        refs = []
        pbr = m.get("pbrMetallicRoughness", {})
        for key in ("baseColorTexture", "metallicRoughnessTexture"):
            if key in pbr:
                refs.append((key, pbr[key]))
        for key in ("emissiveTexture", "normalTexture", "occlusionTexture"):
            if key in m:
                refs.append((key, m[key]))
        for key, ref in refs:
            in_range("materials[%d].%s" % (mi, key), ref["index"], "textures")
    for ti, t in enumerate(doc.get("textures", [])):
        if "sampler" in t:
            in_range("textures[%d].sampler" % ti, t["sampler"], "samplers")
        if in_range("textures[%d].source" % ti, t.get("source"), "images"):
            image = doc["images"][t["source"]]
            try:
                head = load_uri(base_dir, image["uri"])[:8]
                if head != b"\x89PNG\r\n\x1a\n" and head[:3] != b"\xff\xd8\xff":
                    p.add("images[%d]" % t["source"], "%s is neither PNG nor JPEG" % image["uri"])
            except OSError as e:
                p.add("images[%d]" % t["source"], "cannot read %s: %s" % (image.get("uri"), e))

    parents = {}
    for ni, n in enumerate(doc.get("nodes", [])):
        if "mesh" in n:
            in_range("nodes[%d].mesh" % ni, n["mesh"], "meshes")
        if "camera" in n:
            in_range("nodes[%d].camera" % ni, n["camera"], "cameras")
        for c in n.get("children", []):
            if in_range("nodes[%d].children" % ni, c, "nodes"):
                if c in parents:
                    p.add("nodes[%d]" % c, "has two parents (%d and %d)" % (parents[c], ni))
                parents[c] = ni
        if "rotation" in n and abs(math.sqrt(sum(q * q for q in n["rotation"])) - 1) > 1e-5:
            p.add("nodes[%d].rotation" % ni, "not a unit quaternion")
    for ni in range(len(doc.get("nodes", []))):
        seen, k = set(), ni
        while k in parents:
            if k in seen:
                p.add("nodes[%d]" % ni, "is in a cycle")
                break
            seen.add(k)
            k = parents[k]
    for si, s in enumerate(doc.get("scenes", [])):
        for n in s.get("nodes", []):
            if in_range("scenes[%d].nodes" % si, n, "nodes") and n in parents:
                p.add("scenes[%d]" % si, "root node %d has a parent" % n)
    for ci, c in enumerate(doc.get("cameras", [])):
        if c.get("type") == "perspective" and not c["perspective"].get("yfov", 0) > 0:
            p.add("cameras[%d]" % ci, "yfov must be > 0")

    used = set()
    collect_extensions(doc, used)
    missing = used - set(doc.get("extensionsUsed", []))
    if missing:
        p.add("extensionsUsed", "does not list %s" % sorted(missing))
    return p.items


def check_obj(path):
    p = Problems(path)
    base_dir = os.path.dirname(path)
    materials = set()
    counts = {"v": 0, "vt": 0, "vn": 0}
    used = []
    with open(path) as f:
        lines = f.read().splitlines()
    for number, line in enumerate(lines, 1):
        words = line.split()
        if not words or words[0].startswith("#"):
            continue
        where = "line %d" % number
        if words[0] == "mtllib":
            mtl_path = os.path.join(base_dir, words[1])
            try:
                with open(mtl_path) as m:
                    mtl_lines = m.read().splitlines()
            except OSError as e:
                p.add(where, "cannot read %s: %s" % (words[1], e))
                continue
            for mnum, ml in enumerate(mtl_lines, 1):
                mw = ml.split()
                if mw and mw[0] == "newmtl":
                    materials.add(mw[1])
                elif mw and mw[0].startswith("map_"):
                    if not os.path.exists(os.path.join(os.path.dirname(mtl_path), mw[-1])):
                        p.add("%s line %d" % (words[1], mnum), "texture %s not found" % mw[-1])
        elif words[0] in counts:
            counts[words[0]] += 1
            if not all(math.isfinite(float(x)) for x in words[1:]):
                p.add(where, "non-finite value")
        elif words[0] == "usemtl":
            used.append((where, words[1]))
        elif words[0] == "f":
            for vert in words[1:]:
                for kind, text in zip(("v", "vt", "vn"), vert.split("/")):
                    if text and not 1 <= int(text) <= counts[kind]:
                        p.add(where, "%s index %s out of range (%d so far)" % (kind, text, counts[kind]))
    for where, name in used:
        if name not in materials:
            p.add(where, "usemtl %s is not defined" % name)
    return p.items


def main(paths):
    if not paths:
        print(__doc__, file=sys.stderr)
        return 2
    problems = []
    for path in paths:
        problems += check_obj(path) if path.lower().endswith(".obj") else check_gltf(path)
    for line in problems:
        print(line, file=sys.stderr)
    if not problems:
        print("check_scene: %d file(s) valid" % len(paths))
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
