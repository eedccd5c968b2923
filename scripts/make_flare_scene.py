#!/usr/bin/env python3
"""A night scene for lens flare (issue 26, docs/lens-flare.md): one bright street lamp in the
upper left of the frame, 5 m in front of a camera at the origin looking down -Z (glTF camera),
over a dark ground and in front of a dark wall 20 m away. The lamp is a small emissive sphere
(radius R, default 0.1 m; emissive strength S, default 20000), so bright that its ghosts, a fraction of a
percent of its light each, show against the night.

With --lamp-only the ground and the wall are left out: everything on the film off the lamp's
direct image is then ghost light (what scripts/bench-flare measures).

Usage: make_flare_scene.py OUT.gltf [--lamp-only] [--strength S] [--radius R]   (Python standard library only)
"""
import argparse
import base64
import json
import math
import struct


def sphere(levels=2):
    """An octahedron subdivided `levels` times and pushed onto the unit sphere."""
    verts = [(1, 0, 0), (-1, 0, 0), (0, 1, 0), (0, -1, 0), (0, 0, 1), (0, 0, -1)]
    faces = [(0, 2, 4), (2, 1, 4), (1, 3, 4), (3, 0, 4), (2, 0, 5), (1, 2, 5), (3, 1, 5), (0, 3, 5)]
    for _ in range(levels):
        cache, new = {}, []

        def mid(a, b):
            key = (min(a, b), max(a, b))
            if key not in cache:
                p = [(verts[a][i] + verts[b][i]) / 2 for i in range(3)]
                n = math.sqrt(sum(c * c for c in p))
                verts.append(tuple(c / n for c in p))
                cache[key] = len(verts) - 1
            return cache[key]

        for a, b, c in faces:
            ab, bc, ca = mid(a, b), mid(b, c), mid(c, a)
            new += [(a, ab, ca), (b, bc, ab), (c, ca, bc), (ab, bc, ca)]
        faces = new
    return verts, faces


def quad(p, a, b):
    """p, p + a, p + a + b, p + b; front face toward a x b."""
    v = [p, [p[i] + a[i] for i in range(3)], [p[i] + a[i] + b[i] for i in range(3)], [p[i] + b[i] for i in range(3)]]
    return [tuple(x) for x in v], [(0, 1, 2), (0, 2, 3)]


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("out")
    parser.add_argument("--lamp-only", action="store_true")
    parser.add_argument("--strength", type=float, default=20000.0)
    parser.add_argument("--radius", type=float, default=0.1, help="the lamp's radius, m")
    args = parser.parse_args()

    meshes = [("lamp", sphere(), 0)]
    if not args.lamp_only:
        meshes.append(("ground", quad([-30, -1.5, 2], [60, 0, 0], [0, 0, -22]), 1))  # faces +y
        meshes.append(("wall", quad([-30, -1.5, -20], [60, 0, 0], [0, 12, 0]), 2))   # faces +z
    blob, views, accessors, gl_meshes = b"", [], [], []
    for name, (verts, faces), material in meshes:
        pos = b"".join(struct.pack("<3f", *v) for v in verts)
        idx = b"".join(struct.pack("<3H", *f) for f in faces)
        for data in (pos, idx):
            views.append({"buffer": 0, "byteOffset": len(blob), "byteLength": len(data)})
            blob += data
            blob += b"\0" * (-len(blob) % 4)
        lo = [min(v[i] for v in verts) for i in range(3)]
        hi = [max(v[i] for v in verts) for i in range(3)]
        accessors.append({"bufferView": len(views) - 2, "componentType": 5126, "count": len(verts), "type": "VEC3",
                          "min": lo, "max": hi})
        accessors.append({"bufferView": len(views) - 1, "componentType": 5123, "count": 3 * len(faces),
                          "type": "SCALAR"})
        gl_meshes.append({"name": name, "primitives": [{"attributes": {"POSITION": len(accessors) - 2},
                                                       "indices": len(accessors) - 1, "material": material}]})
    materials = [
        {"name": "lamp", "pbrMetallicRoughness": {"baseColorFactor": [0, 0, 0, 1]}, "emissiveFactor": [1.0, 0.85, 0.6],
         "extensions": {"KHR_materials_emissive_strength": {"emissiveStrength": args.strength}}},
        {"name": "asphalt", "pbrMetallicRoughness": {"baseColorFactor": [0.12, 0.12, 0.13, 1], "metallicFactor": 0,
                                                     "roughnessFactor": 1}},
        {"name": "wall", "pbrMetallicRoughness": {"baseColorFactor": [0.08, 0.07, 0.065, 1], "metallicFactor": 0,
                                                  "roughnessFactor": 1}},
    ]
    nodes = [{"camera": 0, "name": "camera"},
             {"mesh": 0, "name": "lamp", "translation": [-1.2, 1.0, -5.0], "scale": [args.radius] * 3}]
    nodes += [{"mesh": k, "name": meshes[k][0]} for k in range(1, len(meshes))]
    gltf = {
        "asset": {"version": "2.0", "generator": "scripts/make_flare_scene.py"},
        "extensionsUsed": ["KHR_materials_emissive_strength"],
        "scene": 0, "scenes": [{"nodes": list(range(len(nodes)))}], "nodes": nodes,
        "cameras": [{"type": "perspective", "perspective": {"yfov": 0.5, "znear": 0.01}}],
        "materials": materials, "meshes": gl_meshes, "accessors": accessors, "bufferViews": views,
        "buffers": [{"byteLength": len(blob),
                     "uri": "data:application/octet-stream;base64," + base64.b64encode(blob).decode()}],
    }
    with open(args.out, "w") as f:
        json.dump(gltf, f)


if __name__ == "__main__":
    main()
