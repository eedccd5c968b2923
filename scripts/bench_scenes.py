#!/usr/bin/env python3
"""Scenes for scripts/bench that are generated at run time (not shipped):

  helmet DIR LENSRENDER   a stand-in for Khronos' DamagedHelmet (the sample models are not
                          reachable from this machine): the same texture load, five
                          2048x2048 JPEG textures (base colour, metallic-roughness,
                          emissive, normal, occlusion; rendered by lensrender itself so
                          that they compress like photographs), on a UV sphere of 14,400
                          triangles (the helmet has 14,556). Writes DIR/helmet.gltf.
  emitters DIR N          a floor lit by a 1 m^2 emissive square split into N triangles
                          (N = 1 gives 2 triangles): same power and image whatever N, so
                          render times compare the light sampler's cost. Writes
                          DIR/emitters_N.gltf.
  spheres DIR N           a stand-in for Khronos' MetalRoughSpheres at N triangles (1M for
                          the memory target): a 7 x 7 grid of spheres in one primitive,
                          metallic rising along the rows and roughness along the columns
                          through a 1024^2 metallic-roughness PNG, a 1024^2 base colour
                          PNG. Writes DIR/spheres.gltf.
"""
import json
import math
import os
import struct
import subprocess
import sys


def write_gltf(path, positions, normals, uvs, indices, materials, prims, extra=None):
    """One buffer (base64-free: a .bin beside the .gltf); prims: (index offset, count, material)."""
    blobs = [struct.pack("<%df" % len(positions), *positions), struct.pack("<%df" % len(normals), *normals),
             struct.pack("<%df" % len(uvs), *uvs), struct.pack("<%dI" % len(indices), *indices)]
    views, offset = [], 0
    for b in blobs:
        views.append({"buffer": 0, "byteOffset": offset, "byteLength": len(b)})
        offset += len(b)
    n = len(positions) // 3
    xs, ys, zs = positions[0::3], positions[1::3], positions[2::3]
    accessors = [
        {"bufferView": 0, "componentType": 5126, "count": n, "type": "VEC3",
         "min": [min(xs), min(ys), min(zs)], "max": [max(xs), max(ys), max(zs)]},
        {"bufferView": 1, "componentType": 5126, "count": n, "type": "VEC3"},
        {"bufferView": 2, "componentType": 5126, "count": n, "type": "VEC2"}]
    meshes = []
    for first, count, material in prims:
        accessors.append({"bufferView": 3, "byteOffset": 4 * first, "componentType": 5125, "count": count,
                          "type": "SCALAR"})
        meshes.append({"primitives": [{"attributes": {"POSITION": 0, "NORMAL": 1, "TEXCOORD_0": 2},
                                       "indices": len(accessors) - 1, "material": material}]})
    doc = {"asset": {"version": "2.0"}, "buffers": [{"uri": os.path.basename(path) + ".bin", "byteLength": offset}],
           "bufferViews": views, "accessors": accessors, "materials": materials, "meshes": meshes,
           "nodes": [{"mesh": i} for i in range(len(meshes))], "scenes": [{"nodes": list(range(len(meshes)))}],
           "scene": 0}
    doc.update(extra or {})
    with open(path + ".bin", "wb") as f:
        f.write(b"".join(blobs))
    with open(path, "w") as f:
        json.dump(doc, f)


def sphere(segments, rings):
    pos, nrm, uv, idx = [], [], [], []
    for i in range(rings + 1):
        theta = math.pi * i / rings
        for j in range(segments + 1):
            phi = 2 * math.pi * j / segments
            p = (math.sin(theta) * math.sin(phi), math.cos(theta), math.sin(theta) * math.cos(phi))
            pos += p
            nrm += p
            uv += (j / segments, i / rings)
    row = segments + 1
    for i in range(rings):
        for j in range(segments):
            a, b, c, d = i * row + j, i * row + j + 1, (i + 1) * row + j, (i + 1) * row + j + 1
            idx += [a, c, b, b, c, d]
    return pos, nrm, uv, idx


def helmet(out_dir, lensrender):
    views = [("0,1,0", "0,0.72,-4"), ("0,3,2", "0,0,-4"), ("2,1,1", "-1,0.5,-6"), ("-2,0.5,0", "1,1,-5"),
             ("0,0.3,-1", "0,1,-10")]
    names = ["base_color", "metallic_roughness", "emissive", "normal", "occlusion"]
    for (frm, at), name in zip(views, names):
        jpg = os.path.join(out_dir, name + ".jpg")
        if not os.path.exists(jpg):
            subprocess.run([lensrender, "scenes/dof.gltf", "--camera-model", "pinhole", "--look-from", frm,
                            "--look-at", at, "--up", "0,1,0", "--resolution", "2048x2048", "--spp", "1",
                            "--max-depth", "2", "--env", "0.4", "-q", "-o", jpg], check=True)
    pos, nrm, uv, idx = sphere(120, 60)  # 14,400 triangles, 14,160 after the degenerate ones at the poles
    tex = {"images": [{"uri": n + ".jpg"} for n in names],
           "textures": [{"source": i} for i in range(5)],
           "samplers": [{"magFilter": 9729, "minFilter": 9987}]}
    material = {"pbrMetallicRoughness": {"baseColorTexture": {"index": 0}, "metallicRoughnessTexture": {"index": 1}},
                "emissiveTexture": {"index": 2}, "emissiveFactor": [1, 1, 1], "normalTexture": {"index": 3},
                "occlusionTexture": {"index": 4}}
    path = os.path.join(out_dir, "helmet.gltf")
    write_gltf(path, pos, nrm, uv, idx, [material], [(0, len(idx), 0)], tex)
    jpeg_mb = sum(os.path.getsize(os.path.join(out_dir, n + ".jpg")) for n in names) / 2**20
    print(json.dumps({"path": path, "triangles": len(idx) // 3, "jpeg_mb": round(jpeg_mb, 2)}))


def emitters(out_dir, n):
    """Floor 4 m x 4 m at y = 0; an emissive 1 m x 1 m square at y = 2 facing down, as k x m
    quads (2 triangles each) with 2 k m = n (n even)."""
    half = max(1, n // 2)
    k = max(d for d in range(1, int(math.sqrt(half)) + 1) if half % d == 0)
    m = half // k
    pos = [-2, 0, 2, 2, 0, 2, 2, 0, -2, -2, 0, -2]
    nrm = [0, 1, 0] * 4
    uv = [0, 0] * 4
    idx = [0, 1, 2, 0, 2, 3]
    for i in range(k + 1):
        for j in range(m + 1):
            pos += [-0.5 + i / k, 2.0, -0.5 + j / m]
            nrm += [0, -1, 0]
            uv += [0, 0]
    base = 4
    for i in range(k):
        for j in range(m):
            a = base + i * (m + 1) + j
            b, c, d = a + 1, a + (m + 1), a + (m + 1) + 1
            idx += [a, c, b, b, c, d]  # counter-clockwise seen from below: emits down (-y)
    materials = [{"pbrMetallicRoughness": {"baseColorFactor": [0.8, 0.8, 0.8, 1], "metallicFactor": 0}},
                 {"pbrMetallicRoughness": {"baseColorFactor": [0, 0, 0, 1]}, "emissiveFactor": [1, 1, 1],
                  "extensions": {"KHR_materials_emissive_strength": {"emissiveStrength": 10}}}]
    path = os.path.join(out_dir, "emitters_%d.gltf" % n)
    write_gltf(path, pos, nrm, uv, idx, materials, [(0, 6, 0), (6, len(idx) - 6, 1)],
               {"extensionsUsed": ["KHR_materials_emissive_strength"]})
    print(json.dumps({"path": path, "emissive_triangles": (len(idx) - 6) // 3}))


def spheres(out_dir, triangles):
    """7 x 7 unit spheres 2.5 m apart in the z = 0 plane; sphere (i, j) samples cell (i, j) of
    both textures (metallic = i / 6 in blue, roughness = j / 6 in green, as glTF packs them)."""
    from make_scenes import png_bytes, srgb_byte  # same folder
    grid, size = 7, 1024
    rings = max(2, round(math.sqrt(triangles / (grid * grid) / 4)))
    segments = max(3, round(triangles / (grid * grid) / (2 * rings)))
    s_pos, s_nrm, s_uv, s_idx = sphere(segments, rings)
    pos, nrm, uv, idx = [], [], [], []
    for i in range(grid):
        for j in range(grid):
            base = len(pos) // 3
            cx, cy = 2.5 * (i - (grid - 1) / 2), 2.5 * (j - (grid - 1) / 2)
            for k in range(0, len(s_pos), 3):
                pos += (s_pos[k] + cx, s_pos[k + 1] + cy, s_pos[k + 2])
            nrm += s_nrm
            for k in range(0, len(s_uv), 2):  # into the cell's middle 80%
                uv += ((i + 0.1 + 0.8 * s_uv[k]) / grid, (j + 0.1 + 0.8 * s_uv[k + 1]) / grid)
            idx += [base + v for v in s_idx]
    cell = size // grid
    def cell_of(x):
        return min(grid - 1, x // cell)
    mr = [bytes(b for x in range(size) for b in (255, round(255 * cell_of(y) / (grid - 1)),
                                                  round(255 * cell_of(x) / (grid - 1)))) for y in range(size)]
    colour = [bytes(b for x in range(size) for b in (srgb_byte(0.9), srgb_byte(0.2 + 0.1 * cell_of(x)),
                                                      srgb_byte(0.1 + 0.1 * cell_of(y)))) for y in range(size)]
    for name, rows in (("spheres_metal_rough.png", mr), ("spheres_base_color.png", colour)):
        with open(os.path.join(out_dir, name), "wb") as f:
            f.write(png_bytes(size, size, rows))
    tex = {"images": [{"uri": "spheres_base_color.png"}, {"uri": "spheres_metal_rough.png"}],
           "textures": [{"source": 0}, {"source": 1}], "samplers": [{"magFilter": 9729, "minFilter": 9987}]}
    material = {"pbrMetallicRoughness": {"baseColorTexture": {"index": 0}, "metallicRoughnessTexture": {"index": 1}}}
    path = os.path.join(out_dir, "spheres.gltf")
    write_gltf(path, pos, nrm, uv, idx, [material], [(0, len(idx), 0)], tex)
    print(json.dumps({"path": path, "triangles": len(idx) // 3}))


if __name__ == "__main__":
    if sys.argv[1] == "helmet":
        helmet(sys.argv[2], sys.argv[3])
    elif sys.argv[1] == "spheres":
        spheres(sys.argv[2], int(sys.argv[3]))
    else:
        emitters(sys.argv[2], int(sys.argv[3]))
