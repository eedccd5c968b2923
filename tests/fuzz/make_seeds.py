#!/usr/bin/env python3
"""Writes the fuzz targets' seed corpora (tests/fuzz/seeds/NAME/) from the project's own
files: the shipped lenses and the hardening examples, the shipped scenes made
self-contained (buffers and a tiny PNG as data URIs, and a .glb), the OBJ scene with its
MTL, TOML configs and series specs like the tests use. Run from the repository root;
the output is committed (the replay tests read it)."""
import base64, json, os, shutil, struct, zlib

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SEEDS = os.path.join(ROOT, "tests", "fuzz", "seeds")


def out(target, name, data):
    d = os.path.join(SEEDS, target)
    os.makedirs(d, exist_ok=True)
    with open(os.path.join(d, name), "wb") as f:
        f.write(data if isinstance(data, bytes) else data.encode())


def tiny_png(w=4, h=4):
    raw = b"".join(b"\0" + b"".join(bytes((x * 60 % 256, y * 60 % 256, 128, 255)) for x in range(w)) for y in range(h))
    def chunk(tag, body):
        return struct.pack(">I", len(body)) + tag + body + struct.pack(">I", zlib.crc32(tag + body) & 0xffffffff)
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 6, 0, 0, 0)) +
            chunk(b"IDAT", zlib.compress(raw)) + chunk(b"IEND", b""))


def data_uri(mime, data):
    return "data:%s;base64,%s" % (mime, base64.b64encode(data).decode())


def glb(doc, binary):
    binary += b"\0" * (-len(binary) % 4)
    js = json.dumps(doc, separators=(",", ":")).encode()
    js += b" " * (-len(js) % 4)
    body = struct.pack("<II", len(js), 0x4E4F534A) + js + struct.pack("<II", len(binary), 0x004E4942) + binary
    return struct.pack("<III", 0x46546C67, 2, 12 + len(body)) + body


def lens_seeds():
    # The first byte picks the format (fuzz_lens_file.cpp): 0 tables, 1 Zemax, 2 JSON.
    prefix = {".dat": b"\x00", ".zmx": b"\x01", ".json": b"\x02"}
    for base, _, files in os.walk(os.path.join(ROOT, "lenses")):
        for f in sorted(files):
            ext = os.path.splitext(f)[1]
            if ext in prefix:
                rel = os.path.relpath(os.path.join(base, f), os.path.join(ROOT, "lenses")).replace("/", "_")
                out("lens_file", rel, prefix[ext] + open(os.path.join(base, f), "rb").read())
    ex = os.path.join(ROOT, "tests", "data", "hardening")
    for f in sorted(os.listdir(ex)):
        if f.endswith(".dat"):
            out("lens_file", "hardening_" + f, b"\x00" + open(os.path.join(ex, f), "rb").read())
    # Shapes the shipped files do not have (issue 25), for the fuzzer to grow from: JSON of
    # both kinds, nesting near the 64-level limit, a long comment line, a chain of .zmx glass
    # pickups and unknown keywords inside SURF blocks.
    lensrender = {"format": "lensrender-lens", "version": 1, "name": "singlet", "comments": [" seed"],
                  "surfaces": [{"radius_mm": 0, "thickness_mm": 2, "ior": 1, "semi_aperture_mm": 5, "stop": True},
                               {"radius_mm": 50, "thickness_mm": 5, "glass": "N-BK7", "glass_catalog": "SCHOTT",
                                "semi_aperture_mm": 10},
                               {"curvature_per_mm": -0.02, "thickness_mm": 45, "ior": 1, "semi_aperture_mm": 10,
                                "conic": -1, "asphere_coefficients": [0, 1e-6]}]}
    out("lens_file", "json_singlet.json", b"\x02" + json.dumps(lensrender, indent=1).encode())
    iset = {"name": "singlet", "description": "seed", "type": "multi element lens",
            "surfaces": [{"radius": 0, "thickness": 2, "ior": 1, "semi_aperture": 5, "conic_constant": 0,
                          "transform": [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]},
                         {"radius": 50, "thickness": 5, "ior": 1.5, "semi_aperture": [10, 10]},
                         {"radius": -50, "thickness": 45, "ior": 1, "semi_aperture": 10}]}
    out("lens_file", "json_iset_singlet.json", b"\x02" + json.dumps(iset).encode())
    out("lens_file", "json_deep_nesting.json", b"\x02" + b'{"surfaces": ' + b"[" * 60 + b"]" * 60 + b"}")
    out("lens_file", "table_long_comment.dat",
        b"\x00# " + b"x" * 20000 + b"\n0 2 0 10\n50 5 1.5 20\n-50 0 1 20\n")
    chain = ["MODE SEQ", "ENPD 4", "SURF 0", "  DISZ INFINITY"]
    for i in range(1, 41):
        chain += ["SURF %d" % i, "  ZZZZ 1" if i == 3 else "  COMM seed", "  DISZ 1", "  DIAM 5"]
        if i == 1:
            chain += ["  STOP", "  GLAS ___BLANK 1 0 1.6 50"]
        elif i % 2:
            chain += ["  GLAS ___BLANK 2 %d" % (i - 2)]
    chain += ["SURF 41", "  DISZ 0"]
    out("lens_file", "zemax_pickup_chain.zmx", b"\x01" + "\n".join(chain).encode() + b"\n")


def gltf_seeds():
    for scene in ["focus_chart"]:
        path = os.path.join(ROOT, "scenes", scene + ".gltf")
        doc = json.load(open(path))
        for b in doc.get("buffers", []):
            data = open(os.path.join(ROOT, "scenes", b["uri"]), "rb").read()
            b["uri"] = data_uri("application/octet-stream", data)
        for im in doc.get("images", []):
            im["uri"] = data_uri("image/png", tiny_png())
        out("gltf", scene + ".gltf", json.dumps(doc, indent=1))
        # The same as .glb: buffer 0 in the binary chunk, the image in a bufferView.
        bin_data = base64.b64decode(doc["buffers"][0]["uri"].split(",", 1)[1])
        png = tiny_png()
        g = json.loads(json.dumps(doc))
        g["buffers"] = [{"byteLength": 0}]
        offset = len(bin_data) + (-len(bin_data) % 4)
        blob = bin_data + b"\0" * (offset - len(bin_data)) + png
        g["buffers"][0]["byteLength"] = len(blob)
        for im in g.get("images", []):
            im.pop("uri", None)
            im["bufferView"] = len(g["bufferViews"])
            im["mimeType"] = "image/png"
        if g.get("images"):
            g["bufferViews"].append({"buffer": 0, "byteOffset": offset, "byteLength": len(png)})
        out("gltf", scene + ".glb", glb(g, blob))
    compressed_gltf_seeds()


# A unit quad (normals +Z) compressed both ways, for the decoders of issue 23. The streams were
# written once by the libraries' encoders (libdraco 1.5.5: draco::Encoder, sequential encoding,
# no quantization, POSITION id 0, NORMAL id 1; meshoptimizer 0.18: meshopt_encodeVertexBuffer
# of the positions and of the normals through meshopt_encodeFilterOct at 8 bits,
# meshopt_encodeIndexBuffer of 0 1 2 0 2 3).
DRACO_QUAD = ("RFJBQ08CAgEAAAACBAEAAQIAAgMBAgAJAwAAAQkDAAEAAAAAgL8AAIC/AAAAAAAAgD8AAIC/AAAAAAAAgD8AAIA/AAAAAAAAgL8AAIA/"
              "AAAAAAAAAAAAAAAAAACAPwAAAAAAAAAAAACAPwAAAAAAAAAAAACAPwAAAAAAAAAAAACAPw==")
MESHOPT_POSITIONS = "oAAAAAEzAAAA//8AAAABDAAAAP8AAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAIC/AACAvwAAAAA="
MESHOPT_OCT_NORMALS = "oAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAB/AA=="
MESHOPT_TRIANGLES = "4PAAAHaHVmd4qYZliWiYAWkAAA=="


def compressed_gltf_seeds():
    base = {"asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": [0]}], "nodes": [{"mesh": 0}]}
    draco = base64.b64decode(DRACO_QUAD)
    d = dict(base)
    d["meshes"] = [{"primitives": [{"attributes": {"POSITION": 0, "NORMAL": 1}, "indices": 2, "extensions": {
        "KHR_draco_mesh_compression": {"bufferView": 0, "attributes": {"POSITION": 0, "NORMAL": 1}}}}]}]
    d["accessors"] = [{"componentType": 5126, "count": 4, "type": "VEC3", "min": [-1, -1, 0], "max": [1, 1, 0]},
                      {"componentType": 5126, "count": 4, "type": "VEC3"},
                      {"componentType": 5123, "count": 6, "type": "SCALAR"}]
    d["bufferViews"] = [{"buffer": 0, "byteLength": len(draco)}]
    d["buffers"] = [{"byteLength": len(draco)}]
    d["extensionsUsed"] = d["extensionsRequired"] = ["KHR_draco_mesh_compression"]
    out("gltf", "draco_quad.glb", glb(d, draco))
    # gltfpack's layout: the compressed bytes in buffer 0, the views in a fallback without data.
    m = dict(base)
    blob, views, fallback = b"", [], 0
    for stream, count, stride, mode, filt in [(MESHOPT_POSITIONS, 4, 12, "ATTRIBUTES", None),
                                              (MESHOPT_OCT_NORMALS, 4, 4, "ATTRIBUTES", "OCTAHEDRAL"),
                                              (MESHOPT_TRIANGLES, 6, 2, "TRIANGLES", None)]:
        data = base64.b64decode(stream)
        ext = {"buffer": 0, "byteOffset": len(blob), "byteLength": len(data), "byteStride": stride, "count": count,
               "mode": mode}
        if filt:
            ext["filter"] = filt
        view = {"buffer": 1, "byteOffset": fallback, "byteLength": count * stride,
                "extensions": {"EXT_meshopt_compression": ext}}
        if mode == "ATTRIBUTES":
            view["byteStride"] = stride
        views.append(view)
        blob += data + b"\0" * (-len(data) % 4)
        fallback += count * stride + (-(count * stride) % 4)
    m["meshes"] = [{"primitives": [{"attributes": {"POSITION": 0, "NORMAL": 1}, "indices": 2}]}]
    m["accessors"] = [{"bufferView": 0, "componentType": 5126, "count": 4, "type": "VEC3", "min": [-1, -1, 0],
                       "max": [1, 1, 0]},
                      {"bufferView": 1, "componentType": 5120, "normalized": True, "count": 4, "type": "VEC3"},
                      {"bufferView": 2, "componentType": 5123, "count": 6, "type": "SCALAR"}]
    m["bufferViews"] = views
    m["buffers"] = [{"byteLength": len(blob)},
                    {"byteLength": fallback, "extensions": {"EXT_meshopt_compression": {"fallback": True}}}]
    m["extensionsUsed"] = m["extensionsRequired"] = ["EXT_meshopt_compression", "KHR_mesh_quantization"]
    out("gltf", "meshopt_quad.glb", glb(m, blob))


def obj_seeds():
    obj = open(os.path.join(ROOT, "scenes", "dof.obj"), "rb").read()
    mtl = open(os.path.join(ROOT, "scenes", "dof.mtl"), "rb").read()
    quad = (b"mtllib dof.mtl\no quad\nv -1 -1 0\nv 1 -1 0\nv 1 1 0\nv -1 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\n"
            b"vn 0 0 1\nusemtl " + mtl.split(b"newmtl ")[1].split(b"\n")[0].strip() + b"\nf 1/1/1 2/2/1 3/3/1 4/4/1\n"
            b"f -4/-4/-1 -3/-3/-1 -2/-2/-1\n")
    out("obj", "quad_with_mtl.obj", quad + b"\0" + mtl)
    out("obj", "quad.obj", quad)
    cube = b"o cube\n" + b"".join(b"v %d %d %d\n" % (x, y, z) for x in (0, 1) for y in (0, 1) for z in (0, 1)) + (
        b"f 1 2 4 3\nf 5 7 8 6\nf 1 5 6 2\nf 3 4 8 7\nf 1 3 7 5\nf 2 6 8 4\n")
    out("obj", "cube.obj", cube)


def config_seeds():
    out("config", "basic.toml", 'spp = 4\nresolution = "64x48"\nlens = "dgauss"\nquiet = true\n')
    out("config", "series.toml", '# a series\nfilm = "36,36.5"\naperture = "17.1:8.55:3"\nseed = 7\n')
    out("config", "render_section.toml", '[render]\nspp = 2\nfocus = "1,2,inf"\nexposure = -1.5\n')
    out("config", "flags.toml", 'no-contact-sheet = true\nallow-missing-textures = false\nthreads = 2\n')


def sweep_seeds():
    for i, spec in enumerate(["\x00" + "36.36", "\x00" + "36.15, 36.36,36.60", "\x00" + "36.0:36.8:9",
                              "\x01" + "1,2,4,8,inf", "\x02" + "17.1,8.55\n4:8:3", "\x03" + "2,2.8,4"]):
        out("sweep", "spec%d" % i, spec)


def slurm_script_seeds():
    # Fields separated by 0xff: executable, -o, --partition, --time, --mem, scene, lens, env,
    # two shard files (fuzz_slurm_script.cpp).
    def job(*fields):
        return b"\xff".join(f.encode() if isinstance(f, str) else f for f in fields)
    out("slurm_script", "plain", job("/opt/lensrender", "/shared/out/dof", "gpu", "4:00:00", "4G",
                                     "/shared/scenes/dof.gltf", "/shared/lenses/dgauss.dat", "1",
                                     "/shared/out/dof.shard-1-of-2.exr", "/shared/out/dof.shard-2-of-2.exr"))
    out("slurm_script", "metacharacters", job("/opt/lens render", "/shared/o u\"t $(id) `id`; x %j/dof", "", "", "",
                                              "/s/sc'ene\n$(touch p)/a.gltf", "/l/it's.dat", "/e/\x1b[2J.exr",
                                              "/o/a b.exr", "/o/'q'.exr"))
    out("slurm_script", "newline_in_output", job("/x", "/shared/out\nrm -rf /", "", "", "", "/s.gltf", "/l", "1", "/a", "/b"))
    out("slurm_script", "both_quotes", job("/x", "/o/'a\"b", "", "", "", "/s.gltf", "/l", "1", "/a", "/b"))


if __name__ == "__main__":
    for t in ["lens_file", "gltf", "obj", "config", "sweep", "slurm_script"]:
        d = os.path.join(SEEDS, t)
        shutil.rmtree(d, ignore_errors=True)
        os.makedirs(d)
    lens_seeds(); gltf_seeds(); obj_seeds(); config_seeds(); sweep_seeds(); slurm_script_seeds()
