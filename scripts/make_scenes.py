#!/usr/bin/env python3
"""Generates the shipped scenes (scenes/*.gltf, scenes/dof.obj + .mtl) and their buffers and
textures under assets/. Python 3 standard library only; the output is deterministic (same
bytes on every run with the same zlib), so the generated files are committed and this
script is their source of truth.

Usage:
  scripts/make_scenes.py            write the files into the repository
  scripts/make_scenes.py --check    regenerate into a temporary folder and fail (exit 1)
                                    if the committed files differ (PNG: decoded pixels)
  scripts/make_scenes.py --out DIR  write into DIR instead of the repository root

Conventions (glTF 2.0): metres, +Y up, counter-clockwise front faces. A camera node holds
the film centre and looks down its -Z; the lens replaces glTF's projection (yfov is only
informational: it is the field of a 50 mm lens on the default 35 mm film diagonal).
"""
import argparse
import filecmp
import json
import math
import os
import struct
import sys
import tempfile
import zlib

# ---------------------------------------------------------------------------------------
# PNG (8-bit RGB, no filtering tricks: filter type 0 on every row keeps it simple and exact)


def png_bytes(width, height, rgb_rows):
    """rgb_rows: list of `height` bytes objects of 3*width bytes, top row first."""
    raw = b"".join(b"\x00" + row for row in rgb_rows)

    def chunk(tag, data):
        return (struct.pack(">I", len(data)) + tag + data +
                struct.pack(">I", zlib.crc32(tag + data) & 0xFFFFFFFF))

    ihdr = struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0)
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) +
            chunk(b"IDAT", zlib.compress(raw, 9)) + chunk(b"IEND", b""))


def png_pixels(data):
    """Decoded scanline bytes of a PNG written by png_bytes (for --check)."""
    pos, idat = 8, b""
    while pos < len(data):
        (length,) = struct.unpack(">I", data[pos:pos + 4])
        tag = data[pos + 4:pos + 8]
        if tag == b"IDAT":
            idat += data[pos + 8:pos + 8 + length]
        pos += 12 + length
    return zlib.decompress(idat)


def srgb_byte(linear):
    """Linear [0,1] -> 8-bit sRGB (IEC 61966-2-1): texture colours in glTF are sRGB."""
    c = min(max(linear, 0.0), 1.0)
    s = 12.92 * c if c <= 0.0031308 else 1.055 * c ** (1 / 2.4) - 0.055
    return int(round(255 * s))


def make_checker_texture(size=512, cells=16):
    """Fine checker with thin dark lines on the cell borders and a dot in each light cell:
    sharp edges at several scales, so defocus blur is visible at any depth."""
    light, dark, line = srgb_byte(0.75), srgb_byte(0.05), srgb_byte(0.02)
    cell = size // cells
    rows = []
    for y in range(size):
        row = bytearray()
        cy, fy = divmod(y, cell)
        for x in range(size):
            cx, fx = divmod(x, cell)
            is_light = (cx + cy) % 2 == 0
            v = light if is_light else dark
            if fx == 0 or fy == 0:
                v = line
            elif is_light and abs(fx - cell // 2) <= 1 and abs(fy - cell // 2) <= 1:
                v = dark
            row += bytes((v, v, v))
        rows.append(bytes(row))
    return png_bytes(size, size, rows)


def make_star_texture(size=512, spokes=36, with_bars=False):
    """Siemens star (`spokes` black/white sector pairs) inside a black frame; spatial
    frequency rises toward the centre, so the radius where the spokes blur together reads
    off the blur size. With `with_bars`, groups of fine bars in the corners (2, 3, 4 and 6 px
    periods) give a second, direction-resolved focus measure. 2x2 supersampled."""
    white, black = 0.8, 0.03
    half = size / 2
    frame = size // 32
    rows = []
    for y in range(size):
        row = bytearray()
        for x in range(size):
            if x < frame or y < frame or x >= size - frame or y >= size - frame:
                v = black
            else:
                acc = 0.0
                for sy in (0.25, 0.75):
                    for sx in (0.25, 0.75):
                        px, py = x + sx - half, y + sy - half
                        r = math.hypot(px, py)
                        if r < 0.44 * size:
                            sector = int((math.atan2(py, px) + math.pi) / (2 * math.pi) * 2 * spokes)
                            acc += white if sector % 2 == 0 else black
                        elif with_bars and r > 0.47 * size and min(x, y, size - 1 - x, size - 1 - y) > 2 * frame:
                            # corner bar groups: vertical bars left, horizontal bars right
                            period = (2, 3) if y < half else (4, 6)
                            period = period[0] if x < half else period[1]
                            coord = x if (x < half) == (y < half) else y
                            acc += white if (coord // period) % 2 == 0 else black
                        else:
                            acc += white
                v = acc / 4
            b = srgb_byte(v)
            row += bytes((b, b, b))
        rows.append(bytes(row))
    return png_bytes(size, size, rows)


# ---------------------------------------------------------------------------------------
# Meshes: (positions, normals, texcoords, indices), counter-clockwise seen from outside.


def mesh_box():
    """Unit cube centred at the origin; each face carries the whole texture (u right, v down
    as seen from outside, glTF's UV convention: v = 0 at the image's top row)."""
    faces = [  # normal, right (u), up (-v)
        ((0, 0, 1), (1, 0, 0), (0, 1, 0)),
        ((0, 0, -1), (-1, 0, 0), (0, 1, 0)),
        ((1, 0, 0), (0, 0, -1), (0, 1, 0)),
        ((-1, 0, 0), (0, 0, 1), (0, 1, 0)),
        ((0, 1, 0), (1, 0, 0), (0, 0, -1)),
        ((0, -1, 0), (1, 0, 0), (0, 0, 1)),
    ]
    pos, nrm, uv, idx = [], [], [], []
    for n, r, u in faces:
        base = len(pos)
        for su, sv in ((-1, -1), (1, -1), (1, 1), (-1, 1)):
            pos.append(tuple(0.5 * (n[k] + su * r[k] + sv * u[k]) for k in range(3)))
            nrm.append(n)
            uv.append((0.5 * (su + 1), 0.5 * (1 - sv)))
        idx += [base, base + 1, base + 2, base, base + 2, base + 3]
    return pos, nrm, uv, idx


def mesh_sphere(segments, rings):
    """Unit UV sphere; poles are single vertices per segment column (triangle fans)."""
    pos, nrm, uv, idx = [], [], [], []
    for i in range(rings + 1):
        theta = math.pi * i / rings
        for j in range(segments + 1):
            phi = 2 * math.pi * j / segments
            p = (math.sin(theta) * math.sin(phi), math.cos(theta), math.sin(theta) * math.cos(phi))
            pos.append(p)
            nrm.append(p)
            uv.append((j / segments, i / rings))
    row = segments + 1
    for i in range(rings):
        for j in range(segments):
            a, b = i * row + j, i * row + j + 1
            c, d = (i + 1) * row + j, (i + 1) * row + j + 1
            if i != 0:
                idx += [a, c, b]
            if i != rings - 1:
                idx += [b, c, d]
    return pos, nrm, uv, idx


def mesh_cylinder(segments):
    """Radius 1, from y = 0 to y = 1, with caps."""
    pos, nrm, uv, idx = [], [], [], []
    for j in range(segments + 1):
        phi = 2 * math.pi * j / segments
        s, c = math.sin(phi), math.cos(phi)
        for y in (0.0, 1.0):
            pos.append((s, y, c))
            nrm.append((s, 0.0, c))
            uv.append((j / segments, 1 - y))
    for j in range(segments):
        a, b, c, d = 2 * j, 2 * j + 1, 2 * j + 2, 2 * j + 3
        idx += [a, c, b, b, c, d]
    for y, ny in ((0.0, -1.0), (1.0, 1.0)):
        base = len(pos)
        for j in range(segments):
            phi = 2 * math.pi * j / segments
            pos.append((math.sin(phi), y, math.cos(phi)))
            nrm.append((0.0, ny, 0.0))
            uv.append((0.5 + 0.5 * math.sin(phi), 0.5 - 0.5 * math.cos(phi)))
        for j in range(1, segments - 1):
            tri = [base, base + j, base + j + 1]
            idx += tri if ny > 0 else [tri[0], tri[2], tri[1]]
    return pos, nrm, uv, idx


def mesh_grid(n):
    """Unit square in the XZ plane centred at the origin, normal +Y, n x n cells, uv 0..1
    (u along +X, v along +Z)."""
    pos, nrm, uv, idx = [], [], [], []
    for i in range(n + 1):
        for j in range(n + 1):
            pos.append((j / n - 0.5, 0.0, i / n - 0.5))
            nrm.append((0.0, 1.0, 0.0))
            uv.append((j / n, i / n))
    for i in range(n):
        for j in range(n):
            a, b = i * (n + 1) + j, i * (n + 1) + j + 1
            c, d = a + n + 1, b + n + 1
            idx += [a, c, b, b, c, d]
    return pos, nrm, uv, idx


def mesh_quad():
    """Unit square in the XY plane centred at the origin, normal +Z, full texture."""
    pos = [(-0.5, -0.5, 0.0), (0.5, -0.5, 0.0), (0.5, 0.5, 0.0), (-0.5, 0.5, 0.0)]
    nrm = [(0.0, 0.0, 1.0)] * 4
    uv = [(0.0, 1.0), (1.0, 1.0), (1.0, 0.0), (0.0, 0.0)]
    return pos, nrm, uv, [0, 1, 2, 0, 2, 3]


# ---------------------------------------------------------------------------------------
# Small math for placing things


def quat_from_axis_angle(axis, angle):
    s = math.sin(angle / 2)
    return [axis[0] * s, axis[1] * s, axis[2] * s, math.cos(angle / 2)]  # glTF order x, y, z, w


def quat_mul(a, b):
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return [aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
            aw * bw - ax * bx - ay * by - az * bz]


def quat_rotate(q, v):
    x, y, z, w = q
    # v' = v + 2 w (q x v) + 2 q x (q x v)
    cx = y * v[2] - z * v[1]
    cy = z * v[0] - x * v[2]
    cz = x * v[1] - y * v[0]
    ccx = y * cz - z * cy
    ccy = z * cx - x * cz
    ccz = x * cy - y * cx
    return (v[0] + 2 * (w * cx + ccx), v[1] + 2 * (w * cy + ccy), v[2] + 2 * (w * cz + ccz))


def transform_point(node, p):
    s = node.get("scale", [1, 1, 1])
    q = node.get("rotation", [0, 0, 0, 1])
    t = node.get("translation", [0, 0, 0])
    r = quat_rotate(q, (p[0] * s[0], p[1] * s[1], p[2] * s[2]))
    return (r[0] + t[0], r[1] + t[1], r[2] + t[2])


def transform_normal(node, n):
    s = node.get("scale", [1, 1, 1])
    q = node.get("rotation", [0, 0, 0, 1])
    m = quat_rotate(q, (n[0] / s[0], n[1] / s[1], n[2] / s[2]))
    length = math.sqrt(sum(c * c for c in m))
    return tuple(c / length for c in m)


def clean(x):
    """Round for readable, stable JSON/OBJ text (1e-7 m is far below anything visible)."""
    v = round(x, 7)
    return 0.0 if v == 0 else v


# ---------------------------------------------------------------------------------------
# glTF builder


class Gltf:
    def __init__(self, name, bin_uri):
        self.name = name
        self.bin_uri = bin_uri
        self.data = bytearray()
        self.doc = {
            "asset": {"version": "2.0", "generator": "lensrender scripts/make_scenes.py"},
            "scene": 0,
            "scenes": [{"name": name, "nodes": []}],
            "nodes": [], "meshes": [], "materials": [], "accessors": [], "bufferViews": [],
            "buffers": [], "cameras": [], "textures": [], "images": [], "samplers": [],
        }
        self.extensions_used = set()
        self.mesh_accessors = {}
        self.obj_groups = []  # (name, material name, world positions, normals, uvs, indices)

    def _view(self, payload, target):
        while len(self.data) % 4:
            self.data.append(0)
        view = {"buffer": 0, "byteOffset": len(self.data), "byteLength": len(payload), "target": target}
        self.data += payload
        self.doc["bufferViews"].append(view)
        return len(self.doc["bufferViews"]) - 1

    def _accessor(self, values, kind):
        if kind == "SCALAR_U16":
            payload = struct.pack("<%dH" % len(values), *values)
            view = self._view(payload, 34963)
            acc = {"bufferView": view, "componentType": 5123, "count": len(values), "type": "SCALAR"}
        else:
            width = {"VEC2": 2, "VEC3": 3}[kind]
            flat = [c for v in values for c in v]
            payload = struct.pack("<%df" % len(flat), *flat)
            view = self._view(payload, 34962)
            acc = {"bufferView": view, "componentType": 5126, "count": len(values), "type": kind}
            # min/max from the float32 values actually stored (required on POSITION)
            stored = struct.unpack("<%df" % len(flat), payload)
            acc["min"] = [min(stored[k::width]) for k in range(width)]
            acc["max"] = [max(stored[k::width]) for k in range(width)]
        self.doc["accessors"].append(acc)
        return len(self.doc["accessors"]) - 1

    def geometry(self, key, mesh):
        """Stores a mesh's vertex data once; meshes of several materials share it."""
        if key not in self.mesh_accessors:
            pos, nrm, uv, idx = mesh
            assert len(pos) < 65536
            self.mesh_accessors[key] = (
                {"POSITION": self._accessor(pos, "VEC3"), "NORMAL": self._accessor(nrm, "VEC3"),
                 "TEXCOORD_0": self._accessor(uv, "VEC2")},
                self._accessor(idx, "SCALAR_U16"), mesh)
        return self.mesh_accessors[key]

    def sampler(self):
        if not self.doc["samplers"]:
            # LINEAR_MIPMAP_LINEAR / LINEAR, REPEAT
            self.doc["samplers"].append({"magFilter": 9729, "minFilter": 9987, "wrapS": 10497, "wrapT": 10497})
        return 0

    def texture(self, uri):
        for i, image in enumerate(self.doc["images"]):
            if image["uri"] == uri:
                return i
        self.doc["images"].append({"uri": uri})
        self.doc["textures"].append({"sampler": self.sampler(), "source": len(self.doc["images"]) - 1})
        return len(self.doc["textures"]) - 1

    def material(self, name, base=(0.8, 0.8, 0.8), texture=None, uv_scale=None, metallic=0.0,
                 roughness=1.0, emissive=None, emissive_strength=None, obj=None, double_sided=True,
                 extensions=None):
        pbr = {"baseColorFactor": [clean(c) for c in base] + [1.0], "metallicFactor": metallic,
               "roughnessFactor": roughness}
        if texture is not None:
            info = {"index": self.texture(texture)}
            if uv_scale is not None:
                info["extensions"] = {"KHR_texture_transform": {"scale": [uv_scale, uv_scale]}}
                self.extensions_used.add("KHR_texture_transform")
            pbr["baseColorTexture"] = info
        m = {"name": name, "pbrMetallicRoughness": pbr}
        if emissive is not None:
            m["emissiveFactor"] = list(emissive)
            if emissive_strength is not None:
                m["extensions"] = {"KHR_materials_emissive_strength": {"emissiveStrength": emissive_strength}}
                self.extensions_used.add("KHR_materials_emissive_strength")
        for ext, value in (extensions or {}).items():
            m.setdefault("extensions", {})[ext] = value
            self.extensions_used.add(ext)
        if double_sided:
            m["doubleSided"] = True
        self.doc["materials"].append(m)
        m_index = len(self.doc["materials"]) - 1
        m["_obj"] = obj  # MTL statements for the OBJ version (stripped before writing)
        return m_index

    def node(self, name, key, mesh, material, translation=None, rotation=None, scale=None,
             obj_uv_scale=1.0):
        attributes, indices, data = self.geometry(key, mesh)
        mesh_index = None
        for i, m in enumerate(self.doc["meshes"]):
            p = m["primitives"][0]
            if p["indices"] == indices and p["material"] == material:
                mesh_index = i
        if mesh_index is None:
            self.doc["meshes"].append({"name": "%s_%s" % (key, self.doc["materials"][material]["name"]),
                                       "primitives": [{"attributes": dict(attributes), "indices": indices,
                                                       "material": material, "mode": 4}]})
            mesh_index = len(self.doc["meshes"]) - 1
        n = {"name": name, "mesh": mesh_index}
        if translation is not None:
            n["translation"] = [clean(c) for c in translation]
        if rotation is not None:
            n["rotation"] = [clean(c) for c in rotation]
        if scale is not None:
            n["scale"] = [clean(c) for c in scale]
        self.doc["nodes"].append(n)
        self.doc["scenes"][0]["nodes"].append(len(self.doc["nodes"]) - 1)
        pos, nrm, uv, idx = data
        self.obj_groups.append((name, self.doc["materials"][material]["name"],
                                [transform_point(n, p) for p in pos],
                                [transform_normal(n, v) for v in nrm],
                                [(u * obj_uv_scale, v * obj_uv_scale) for u, v in uv], idx))

    def camera(self, name, translation, rotation, yfov):
        self.doc["cameras"].append({"name": name, "type": "perspective",
                                    "perspective": {"yfov": clean(yfov), "znear": 0.01}})
        self.doc["nodes"].append({"name": name, "camera": len(self.doc["cameras"]) - 1,
                                  "translation": [clean(c) for c in translation],
                                  "rotation": [clean(c) for c in rotation]})
        self.doc["scenes"][0]["nodes"].append(len(self.doc["nodes"]) - 1)

    def triangle_count(self):
        return sum(len(g[5]) // 3 for g in self.obj_groups)

    def write(self, out_dir, gltf_rel, bin_rel):
        while len(self.data) % 4:
            self.data.append(0)
        self.doc["buffers"] = [{"uri": self.bin_uri, "byteLength": len(self.data)}]
        if self.extensions_used:
            self.doc["extensionsUsed"] = sorted(self.extensions_used)
        for key in ("textures", "images", "samplers"):
            if not self.doc[key]:
                del self.doc[key]
        for m in self.doc["materials"]:
            m.pop("_obj", None)
        write_file(out_dir, bin_rel, bytes(self.data))
        write_file(out_dir, gltf_rel, (json.dumps(self.doc, indent=1) + "\n").encode())


def write_file(out_dir, rel, data):
    path = os.path.join(out_dir, rel)
    os.makedirs(os.path.dirname(path), exist_ok=True)
    with open(path, "wb") as f:
        f.write(data)


# Field of a 50 mm lens on the default 35 mm film diagonal, square image (informational).
DEFAULT_YFOV = 2 * math.atan(0.5 * 35.0 / math.sqrt(2) / 50.0)

# ---------------------------------------------------------------------------------------
# Scenes

# The dof camera: film centre 1 m above the ground at the origin, looking down -Z, tilted
# down so that the look-at point is (0, 0.72, -4) (documented for the OBJ version).
DOF_EYE = (0.0, 1.0, 0.0)
DOF_LOOK_AT = (0.0, 0.72, -4.0)
# (depth along the view direction in m, image position as a fraction of the half field
# (right, up), kind) -- sizes are 0.08 x depth, so each object spans about the same part of
# the frame and only its blur tells the depths apart.
DOF_OBJECTS = [
    (0.5, (-0.55, -0.45), "box", "red_star"),
    (1.0, (0.55, -0.40), "sphere", "gold_metal"),
    (2.0, (-0.40, 0.10), "box", "green_star"),
    (4.0, (0.35, 0.20), "sphere", "blue_glossy"),
    (10.0, (0.0, 0.30), "box", "white_star"),
]


def build_dof():
    g = Gltf("dof", "../assets/dof/dof.bin")
    checker = "../assets/dof/checker.png"
    star = "../assets/dof/star.png"
    ground_size, tiles = 40.0, 50  # 0.8 m per texture tile: 5 cm checker cells
    m_ground = g.material("ground_checker", base=(1, 1, 1), texture=checker, uv_scale=tiles, roughness=0.9,
                          obj=["Kd 1 1 1", "map_Kd ../assets/dof/checker.png"])
    m_wall = g.material("wall_checker", base=(0.6, 0.7, 0.9), texture=checker, uv_scale=8, roughness=0.8,
                        obj=["Kd 0.6 0.7 0.9", "map_Kd ../assets/dof/checker.png"])
    m_column = g.material("column_grey", base=(0.35, 0.35, 0.35), roughness=0.8, obj=["Kd 0.35 0.35 0.35"])
    mats = {
        "red_star": g.material("red_star", base=(0.9, 0.25, 0.2), texture=star, roughness=0.8,
                               obj=["Kd 0.9 0.25 0.2", "map_Kd ../assets/dof/star.png"]),
        "green_star": g.material("green_star", base=(0.3, 0.85, 0.3), texture=star, roughness=0.8,
                                 obj=["Kd 0.3 0.85 0.3", "map_Kd ../assets/dof/star.png"]),
        "white_star": g.material("white_star", base=(1, 1, 1), texture=star, roughness=0.8,
                                 obj=["Kd 1 1 1", "map_Kd ../assets/dof/star.png"]),
        # metallic: gold-coloured, fairly sharp reflections
        "gold_metal": g.material("gold_metal", base=(1.0, 0.78, 0.34), metallic=1.0, roughness=0.15,
                                 obj=["Kd 1 0.78 0.34", "Ks 1 0.78 0.34", "Ns 3948", "Pm 1", "Pr 0.15"]),
        # rough-glossy dielectric: blue plastic
        "blue_glossy": g.material("blue_glossy", base=(0.1, 0.25, 0.8), metallic=0.0, roughness=0.35,
                                  obj=["Kd 0.1 0.25 0.8", "Ks 0.04 0.04 0.04", "Ns 131"]),
    }
    # OBJ: Ns = 2 / alpha^2 - 2 with alpha = roughness^2 (Blinn-Phong ~ Beckmann, Walter et
    # al. 2007) matches the glTF roughness; the metal also gets the Pm/Pr PBR extension,
    # since Kd/Ks alone cannot say "metal".
    # The area light: 1.5 m x 1.5 m, 3 m above the ground over the row, facing down; radiance
    # 20 (x colour) gives ~0.6 W/m^2/sr off the white checker cells below it.
    m_light = g.material("area_light", base=(0, 0, 0), emissive=(1.0, 0.95, 0.85), emissive_strength=20.0,
                         double_sided=False, obj=["Kd 0 0 0", "Ke 20 19 17"])

    g.node("ground", "grid", mesh_grid(20), m_ground, scale=(ground_size, 1, ground_size), obj_uv_scale=tiles)
    g.node("back_wall", "quad", mesh_quad(), m_wall, translation=(0, 1.5, -16), scale=(24, 3, 1), obj_uv_scale=8)
    g.node("area_light", "quad", mesh_quad(), m_light, translation=(0, 3.0, -2.0),
           rotation=quat_from_axis_angle((1, 0, 0), math.pi / 2), scale=(1.5, 1.5, 1))

    tilt = math.atan2(DOF_EYE[1] - DOF_LOOK_AT[1], DOF_EYE[2] - DOF_LOOK_AT[2])
    cam_q = quat_from_axis_angle((1, 0, 0), -tilt)
    forward = quat_rotate(cam_q, (0, 0, -1))
    right = quat_rotate(cam_q, (1, 0, 0))
    up = quat_rotate(cam_q, (0, 1, 0))
    tan_half = math.tan(DEFAULT_YFOV / 2)
    for depth, (u, v), kind, mat in DOF_OBJECTS:
        centre = [DOF_EYE[k] + depth * (forward[k] + u * tan_half * right[k] + v * tan_half * up[k])
                  for k in range(3)]
        size = 0.08 * depth
        bottom = centre[1] - 0.5 * size
        if bottom < 0.02:  # would sink into the ground: stand on it instead
            centre[1] = 0.5 * size
            bottom = 0.0
        name = "%s_%gm" % (kind, depth)
        if kind == "box":
            # turn the textured +Z face toward the camera
            yaw = math.atan2(DOF_EYE[0] - centre[0], DOF_EYE[2] - centre[2])
            g.node(name, "box", mesh_box(), mats[mat], translation=centre,
                   rotation=quat_from_axis_angle((0, 1, 0), yaw), scale=(size, size, size))
        else:
            g.node(name, "sphere", mesh_sphere(32, 16), mats[mat], translation=centre,
                   scale=(size / 2, size / 2, size / 2))
        if bottom > 0:
            radius = 0.06 * size
            g.node("column_%gm" % depth, "cylinder", mesh_cylinder(24), m_column,
                   translation=(centre[0], 0, centre[2]), scale=(radius, bottom, radius))

    g.camera("camera", DOF_EYE, cam_q, DEFAULT_YFOV)
    return g


def build_furnace():
    """White Lambertian sphere (radius 1 m) 5 m in front of the camera; with --env 1 every
    pixel should read 1 (the sphere reflects all it receives, the background is the env)."""
    g = Gltf("furnace", "../assets/furnace/furnace.bin")
    m = g.material("white_diffuse", base=(1, 1, 1), metallic=0.0, roughness=1.0, obj=["Kd 1 1 1"])
    g.node("sphere", "sphere", mesh_sphere(64, 32), m)
    g.camera("camera", (0, 0, 5), [0, 0, 0, 1], DEFAULT_YFOV)
    return g


# Focus chart: (distance from the film plane in m, image position (right, up) as a fraction
# of the half field). Each target is a square of side 0.12 x distance facing the camera.
FOCUS_TARGETS = [(1.0, (-0.55, -0.3)), (2.0, (0.0, 0.0)), (4.0, (0.55, 0.3))]


def build_focus_chart():
    g = Gltf("focus_chart", "../assets/focus_chart/focus_chart.bin")
    target = g.material("star_target", base=(1, 1, 1), texture="../assets/focus_chart/target.png",
                        roughness=1.0, obj=["Kd 1 1 1", "map_Kd ../assets/focus_chart/target.png"])
    backdrop = g.material("backdrop_grey", base=(0.18, 0.18, 0.18), roughness=1.0, obj=["Kd 0.18 0.18 0.18"])
    light = g.material("area_light", base=(0, 0, 0), emissive=(1, 1, 1), emissive_strength=8.0,
                       double_sided=False, obj=["Kd 0 0 0", "Ke 8 8 8"])
    eye = (0.0, 1.0, 0.0)
    tan_half = math.tan(DEFAULT_YFOV / 2)
    for distance, (u, v) in FOCUS_TARGETS:
        side = 0.12 * distance
        g.node("target_%gm" % distance, "quad", mesh_quad(), target,
               translation=(eye[0] + u * tan_half * distance, eye[1] + v * tan_half * distance, -distance),
               scale=(side, side, 1))
    g.node("backdrop", "quad", mesh_quad(), backdrop, translation=(0, 1, -8), scale=(12, 8, 1))
    # 2 m x 2 m light 1.5 m behind the film plane, facing the targets (-Z): the camera is not
    # geometry, so it lights the targets head-on without being in view.
    g.node("area_light", "quad", mesh_quad(), light, translation=(0, 1.5, 1.5),
           rotation=quat_from_axis_angle((0, 1, 0), math.pi), scale=(2, 2, 1))
    g.camera("camera", eye, [0, 0, 0, 1], DEFAULT_YFOV)
    return g


def build_cornell():
    """A Cornell box (1 m room, red left and green right walls) with a clear glass sphere and a
    mirror sphere; the light is a quad 1 cm under the ceiling facing down, emitting from its
    front only (McGuire's layout, where two-sided emission would light the ceiling)."""
    g = Gltf("cornell", "../assets/cornell/cornell.bin")
    white = g.material("white", base=(0.73, 0.73, 0.73), obj=["Kd 0.73 0.73 0.73"])
    red = g.material("red", base=(0.63, 0.065, 0.05), obj=["Kd 0.63 0.065 0.05"])
    green = g.material("green", base=(0.14, 0.45, 0.091), obj=["Kd 0.14 0.45 0.091"])
    glass = g.material("glass", base=(1, 1, 1), roughness=0.0, obj=["Kd 0 0 0", "Ni 1.5", "Tf 1 1 1", "illum 7"],
                       extensions={"KHR_materials_transmission": {"transmissionFactor": 1.0},
                                   "KHR_materials_ior": {"ior": 1.5},
                                   "KHR_materials_volume": {"thicknessFactor": 0.32}})
    mirror = g.material("mirror", base=(0.95, 0.95, 0.95), metallic=1.0, roughness=0.0,
                        obj=["Kd 0 0 0", "Ks 0.95 0.95 0.95", "illum 3"])
    light = g.material("light", base=(0, 0, 0), emissive=(1.0, 0.85, 0.6), emissive_strength=17.0,
                       double_sided=False, obj=["Kd 0 0 0", "Ke 17 14.45 10.2"])
    q = mesh_quad()
    half_turn = quat_from_axis_angle((1, 0, 0), math.pi)
    g.node("floor", "grid", mesh_grid(1), white, translation=(0, 0, 0))
    g.node("ceiling", "grid", mesh_grid(1), white, translation=(0, 1, 0), rotation=half_turn)
    g.node("back", "quad", q, white, translation=(0, 0.5, -0.5))
    g.node("left", "quad", q, red, translation=(-0.5, 0.5, 0), rotation=quat_from_axis_angle((0, 1, 0), math.pi / 2))
    g.node("right", "quad", q, green, translation=(0.5, 0.5, 0), rotation=quat_from_axis_angle((0, 1, 0), -math.pi / 2))
    g.node("light", "quad", q, light, translation=(0, 0.99, 0), rotation=quat_from_axis_angle((1, 0, 0), math.pi / 2),
           scale=(0.25, 0.25, 1))
    g.node("glass_sphere", "sphere", mesh_sphere(64, 32), glass, translation=(0.2, 0.16, 0.12), scale=(0.16, 0.16, 0.16))
    g.node("mirror_sphere", "sphere", mesh_sphere(64, 32), mirror, translation=(-0.2, 0.16, -0.17),
           scale=(0.16, 0.16, 0.16))
    g.camera("camera", (0, 0.5, 1.6), [0, 0, 0, 1], DEFAULT_YFOV)
    return g


def build_highlights():
    """Out-of-focus specular highlights (issue 21): chrome and glass spheres 3-6 m away on a dark
    floor, lit by six lamps 1 cm across (emissive spheres, radius 5 mm) and a faint sky; the
    camera 1 m above the floor looks down -Z at a grey card 1 m away, where it focuses. What a
    photograph shows as bright discs (the iris's shape) are the lamps' reflections and
    refractions: camera -> chrome or glass -> lamp paths, which only a camera path that happens
    to hit a lamp finds."""
    g = Gltf("highlights", "../assets/highlights/highlights.bin")
    floor = g.material("floor", base=(0.05, 0.05, 0.05), obj=["Kd 0.05 0.05 0.05"])
    card = g.material("card", base=(0.5, 0.5, 0.5), obj=["Kd 0.5 0.5 0.5"])
    chrome = g.material("chrome", base=(0.95, 0.95, 0.95), metallic=1.0, roughness=0.0,
                        obj=["Kd 0 0 0", "Ks 0.95 0.95 0.95", "illum 3"])
    glass = g.material("glass", base=(1, 1, 1), roughness=0.0, obj=["Kd 0 0 0", "Ni 1.5", "Tf 1 1 1", "illum 7"],
                       extensions={"KHR_materials_transmission": {"transmissionFactor": 1.0},
                                   "KHR_materials_ior": {"ior": 1.5},
                                   "KHR_materials_volume": {"thicknessFactor": 0.5}})
    lamp = g.material("lamp", base=(0, 0, 0), emissive=(1.0, 0.9, 0.75), emissive_strength=20000.0,
                      obj=["Kd 0 0 0", "Ke 20000 18000 15000"])
    sphere = mesh_sphere(64, 32)
    g.node("floor", "grid", mesh_grid(1), floor, translation=(0, 0, -5), scale=(12, 1, 12))
    g.node("card", "quad", mesh_quad(), card, translation=(0.12, 0.82, -1.0), scale=(0.08, 0.08, 1))
    for i, (x, z, r, m) in enumerate([(-0.9, -3.0, 0.25, chrome), (0.5, -3.6, 0.3, glass), (-0.2, -4.4, 0.3, chrome),
                                      (1.2, -5.2, 0.35, chrome), (-1.4, -5.8, 0.35, glass)]):
        g.node("sphere_%d" % i, "sphere", sphere, m, translation=(x, r, z), scale=(r, r, r))
    lamps = [(-2.0, 2.2, -1.5), (-0.6, 2.6, -2.0), (0.8, 2.4, -1.8), (2.0, 2.0, -2.5), (-1.5, 1.6, -7.0), (1.5, 1.8, -7.5)]
    for i, position in enumerate(lamps):
        g.node("lamp_%d" % i, "lamp", mesh_sphere(16, 8), lamp, translation=position, scale=(0.005, 0.005, 0.005))
    g.camera("camera", (0, 1, 0), quat_from_axis_angle((1, 0, 0), -math.radians(8.0)), DEFAULT_YFOV)
    return g


def write_obj(g, out_dir, obj_rel, mtl_rel, header):
    lines = ["# " + h for h in header] + ["mtllib " + os.path.basename(mtl_rel)]
    base = 1
    for name, material, pos, nrm, uv, idx in g.obj_groups:
        lines.append("g " + name)
        lines.append("usemtl " + material)
        lines += ["v %r %r %r" % tuple(clean(c) for c in p) for p in pos]
        lines += ["vt %r %r" % (clean(t[0]), clean(1 - t[1])) for t in uv]  # OBJ: v up
        lines += ["vn %r %r %r" % tuple(clean(c) for c in n) for n in nrm]
        for k in range(0, len(idx), 3):
            lines.append("f " + " ".join("%d/%d/%d" % ((idx[k + j] + base,) * 3) for j in range(3)))
        base += len(pos)
    write_file(out_dir, obj_rel, ("\n".join(lines) + "\n").encode())
    mtl = ["# Materials of %s (generated by scripts/make_scenes.py)" % os.path.basename(obj_rel)]
    seen = set()
    for m in g.doc["materials"]:
        if m["name"] in seen:
            continue
        seen.add(m["name"])
        mtl += ["", "newmtl " + m["name"]] + m["_obj"]
    write_file(out_dir, mtl_rel, ("\n".join(mtl) + "\n").encode())


def generate(out_dir):
    write_file(out_dir, "assets/dof/checker.png", make_checker_texture())
    write_file(out_dir, "assets/dof/star.png", make_star_texture())
    write_file(out_dir, "assets/focus_chart/target.png", make_star_texture(with_bars=True))
    dof = build_dof()
    look = "--look-from %g,%g,%g --look-at %g,%g,%g --up 0,1,0" % (DOF_EYE + DOF_LOOK_AT)
    write_obj(dof, out_dir, "scenes/dof.obj", "scenes/dof.mtl", [
        "Depth-of-field test scene (generated by scripts/make_scenes.py; edit that, not this).",
        "Metres, +Y up. Same geometry as scenes/dof.gltf, baked to world space.",
        "OBJ has no camera; render it with",
        "  lensrender --lens dgauss.50mm --film 36.36 " + look + " scenes/dof.obj",
        "%d triangles; objects at 0.5, 1, 2, 4 and 10 m along the view direction." % dof.triangle_count(),
    ])
    dof.write(out_dir, "scenes/dof.gltf", "assets/dof/dof.bin")
    furnace = build_furnace()
    furnace.write(out_dir, "scenes/furnace.gltf", "assets/furnace/furnace.bin")
    chart = build_focus_chart()
    chart.write(out_dir, "scenes/focus_chart.gltf", "assets/focus_chart/focus_chart.bin")
    cornell = build_cornell()
    write_obj(cornell, out_dir, "scenes/cornell.obj", "scenes/cornell.mtl", [
        "Cornell box with a glass and a mirror sphere (generated by scripts/make_scenes.py).",
        "Metres, +Y up; the same as scenes/cornell.gltf. OBJ has no camera; render it with",
        "  lensrender --lens dgauss.50mm --focus 1.6 --look-from 0,0.5,1.6 --look-at 0,0.5,0 --up 0,1,0 scenes/cornell.obj",
    ])
    cornell.write(out_dir, "scenes/cornell.gltf", "assets/cornell/cornell.bin")
    highlights = build_highlights()
    highlights.write(out_dir, "scenes/highlights.gltf", "assets/highlights/highlights.bin")
    return {"dof": dof.triangle_count(), "furnace": furnace.triangle_count(), "focus_chart": chart.triangle_count(),
            "cornell": cornell.triangle_count(), "highlights": highlights.triangle_count()}


GENERATED = ["assets/dof/checker.png", "assets/dof/star.png", "assets/focus_chart/target.png",
             "scenes/dof.obj", "scenes/dof.mtl", "scenes/dof.gltf", "assets/dof/dof.bin",
             "scenes/furnace.gltf", "assets/furnace/furnace.bin",
             "scenes/focus_chart.gltf", "assets/focus_chart/focus_chart.bin",
             "scenes/cornell.gltf", "assets/cornell/cornell.bin", "scenes/cornell.obj", "scenes/cornell.mtl",
             "scenes/highlights.gltf", "assets/highlights/highlights.bin"]


def check(repo):
    with tempfile.TemporaryDirectory() as tmp:
        generate(tmp)
        stale = []
        for rel in GENERATED:
            ours, theirs = os.path.join(tmp, rel), os.path.join(repo, rel)
            if not os.path.exists(theirs):
                stale.append(rel + " (missing)")
            elif rel.endswith(".png"):
                with open(ours, "rb") as a, open(theirs, "rb") as b:
                    if png_pixels(a.read()) != png_pixels(b.read()):
                        stale.append(rel)
            elif not filecmp.cmp(ours, theirs, shallow=False):
                stale.append(rel)
        if stale:
            print("make_scenes: committed files differ from the generator: " + ", ".join(stale) +
                  "\nrun scripts/make_scenes.py and commit the result", file=sys.stderr)
            return 1
    print("make_scenes: %d generated files up to date" % len(GENERATED))
    return 0


def main():
    repo = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--check", action="store_true", help="compare against the committed files")
    parser.add_argument("--out", default=repo, help="output root (default: the repository)")
    args = parser.parse_args()
    if args.check:
        return check(repo)
    counts = generate(args.out)
    print("make_scenes: wrote %d files; triangles: %s" % (len(GENERATED),
          ", ".join("%s %d" % kv for kv in counts.items())))
    return 0


if __name__ == "__main__":
    sys.exit(main())
