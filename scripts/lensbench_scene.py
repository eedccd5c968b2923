#!/usr/bin/env python3
"""The lensbench scene (issue 22), generated at run time, for scripts/bench-pbrt and
scripts/bench-rays: a closed room of Lambertian surfaces (Kd only, mildly coloured, so that
pbrt-v4's spectral products and lensrender's RGB products agree to well under 1%) with four
spheres, two boxes and one 1.2 m x 1.2 m ceiling lamp facing down; 3,442 triangles with flat
normals (no vertex normals: both renderers shade with the geometric normal).

  lensbench_scene.py DIR   writes DIR/lensbench.obj + .mtl and prints the lensrender
                           options of the view as JSON. write_pbrt() writes the same scene
                           for pbrt-v4's realistic camera (scripts/bench-pbrt calls it).

The view: the film centre 1 m above the floor, looking 0.1 m down over 1 m; the sphere in
focus at 1 m. Metres, +Y up, counter-clockwise front faces (the lamp emits from its front).
"""
import json
import math
import os
import sys

EYE, LOOK_AT, UP = (0.0, 1.0, 0.0), (0.0, 0.9, -1.0), (0.0, 1.0, 0.0)
LAMP_RADIANCE = 8.0

MATERIALS = {  # name: Kd (linear RGB)
    "floor": (0.6, 0.6, 0.6),
    "ceiling": (0.8, 0.8, 0.8),
    "wall": (0.7, 0.7, 0.7),
    "warm": (0.65, 0.55, 0.45),
    "cool": (0.45, 0.55, 0.65),
    "white": (0.75, 0.75, 0.75),
    "grey": (0.4, 0.4, 0.4),
    "lamp": (0.0, 0.0, 0.0),
}


def quad(p0, p1, p2, p3):
    """Two counter-clockwise triangles of the quad p0 p1 p2 p3 (front: right-hand rule)."""
    return [p0, p1, p2, p3], [(0, 1, 2), (0, 2, 3)]


def box(lo, hi):
    """An axis-aligned box standing on the floor: five faces outward, no bottom."""
    (x0, y0, z0), (x1, y1, z1) = lo, hi
    v = [(x0, y0, z0), (x1, y0, z0), (x1, y1, z0), (x0, y1, z0),
         (x0, y0, z1), (x1, y0, z1), (x1, y1, z1), (x0, y1, z1)]
    faces = [(4, 5, 6, 7), (1, 0, 3, 2), (5, 1, 2, 6), (0, 4, 7, 3), (7, 6, 2, 3)]
    tris = []
    for a, b, c, d in faces:
        tris += [(a, b, c), (a, c, d)]
    return v, tris


def sphere(centre, radius, n_lon, n_lat):
    """A UV sphere, faces outward: 2 n_lon (n_lat - 1) triangles."""
    cx, cy, cz = centre
    v = [(cx, cy + radius, cz)]
    for i in range(1, n_lat):
        theta = math.pi * i / n_lat
        for j in range(n_lon):
            phi = 2 * math.pi * j / n_lon
            v.append((cx + radius * math.sin(theta) * math.cos(phi), cy + radius * math.cos(theta),
                      cz - radius * math.sin(theta) * math.sin(phi)))
    v.append((cx, cy - radius, cz))
    ring = lambda i, j: 1 + (i - 1) * n_lon + j % n_lon
    tris = [(0, ring(1, j), ring(1, j + 1)) for j in range(n_lon)]
    for i in range(1, n_lat - 1):
        for j in range(n_lon):
            a, b, c, d = ring(i, j), ring(i + 1, j), ring(i + 1, j + 1), ring(i, j + 1)
            tris += [(a, b, c), (a, c, d)]
    south = len(v) - 1
    tris += [(ring(n_lat - 1, j), south, ring(n_lat - 1, j + 1)) for j in range(n_lon)]
    return v, tris


def objects():
    """(name, material, vertices, triangles) of the whole scene."""
    x0, x1, y0, y1, z0, z1 = -2.5, 2.5, 0.0, 3.0, -6.0, 1.5
    room = [  # inward faces
        ("floor", "floor", *quad((x0, y0, z1), (x1, y0, z1), (x1, y0, z0), (x0, y0, z0))),
        ("ceiling", "ceiling", *quad((x0, y1, z0), (x1, y1, z0), (x1, y1, z1), (x0, y1, z1))),
        ("back", "wall", *quad((x0, y0, z0), (x1, y0, z0), (x1, y1, z0), (x0, y1, z0))),
        ("front", "wall", *quad((x1, y0, z1), (x0, y0, z1), (x0, y1, z1), (x1, y1, z1))),
        ("left", "warm", *quad((x0, y0, z1), (x0, y0, z0), (x0, y1, z0), (x0, y1, z1))),
        ("right", "cool", *quad((x1, y0, z0), (x1, y0, z1), (x1, y1, z1), (x1, y1, z0))),
    ]
    h = y1 - 0.02
    lamp = [("lamp", "lamp", *quad((-0.6, h, -2.6), (0.6, h, -2.6), (0.6, h, -1.4), (-0.6, h, -1.4)))]
    things = [
        ("sphere_focus", "white", *sphere((0.08, 0.86, -1.0), 0.1, 32, 16)),
        ("pedestal", "grey", *box((0.0, 0.0, -1.08), (0.16, 0.76, -0.92))),
        ("sphere_near", "warm", *sphere((-0.08, 0.84, -0.55), 0.04, 24, 12)),
        ("sphere_mid", "cool", *sphere((-0.45, 0.35, -2.2), 0.35, 32, 16)),
        ("sphere_far", "white", *sphere((0.8, 0.6, -4.0), 0.6, 32, 16)),
        ("crate", "warm", *box((-1.3, 0.0, -4.8), (-0.5, 0.8, -4.0))),
    ]
    return room + lamp + things


def write_obj(path):
    mtl = os.path.splitext(os.path.basename(path))[0] + ".mtl"
    lines = ["# lensbench scene (scripts/lensbench_scene.py)", "mtllib " + mtl]
    base = 1
    for name, material, v, tris in objects():
        lines += ["o " + name, "usemtl " + material]
        lines += ["v %.9g %.9g %.9g" % p for p in v]
        lines += ["f %d %d %d" % tuple(base + i for i in t) for t in tris]
        base += len(v)
    with open(path, "w") as f:
        f.write("\n".join(lines) + "\n")
    with open(os.path.join(os.path.dirname(path), mtl), "w") as f:
        for name, kd in MATERIALS.items():
            f.write("newmtl %s\nKd %g %g %g\n" % (name, *kd))
            if name == "lamp":
                f.write("Ke %g %g %g\n" % ((LAMP_RADIANCE,) * 3))
            f.write("\n")


def write_pbrt(path, lens_file, settings):
    """The same scene for pbrt-v4. `Scale -1 1 1` turns pbrt's left-handed camera space into
    the right-handed one of lensrender, so that both images have the same orientation."""
    s = settings
    out = [
        "# lensbench scene for pbrt-v4 (scripts/lensbench_scene.py)",
        "Scale -1 1 1",
        "LookAt %g %g %g  %g %g %g  %g %g %g" % (*EYE, *LOOK_AT, *UP),
        'Camera "realistic" "string lensfile" "%s" "float aperturediameter" %g "float focusdistance" %g'
        % (lens_file, s["aperture_mm"], s["focus_m"]),
        'Sampler "zsobol" "integer pixelsamples" %d' % s["spp"],
        # pbrt's maxdepth counts scattering events; lensrender's --max-depth counts path
        # vertices after the camera, the light's included: pbrt 5 = lensrender 6.
        'Integrator "path" "integer maxdepth" %d' % (s["max_depth"] - 1),
        'Film "rgb" "integer xresolution" %d "integer yresolution" %d "float diagonal" %g "string filename" "%s"'
        % (s["width"], s["height"], s["film_diag_mm"], s["pbrt_output"]),
        "WorldBegin",
    ]
    for name, material, v, tris in objects():
        out.append("AttributeBegin  # " + name)
        if material == "lamp":
            out.append('AreaLightSource "diffuse" "rgb L" [%g %g %g]' % ((LAMP_RADIANCE,) * 3))
        out.append('Material "diffuse" "rgb reflectance" [%g %g %g]' % MATERIALS[material])
        out.append('Shape "trianglemesh" "point3 P" [%s] "integer indices" [%s]'
                   % (" ".join("%.9g %.9g %.9g" % p for p in v), " ".join("%d %d %d" % t for t in tris)))
        out.append("AttributeEnd")
    with open(path, "w") as f:
        f.write("\n".join(out) + "\n")


def lensrender_view():
    csv = lambda p: ",".join("%g" % c for c in p)
    return ["--look-from", csv(EYE), "--look-at", csv(LOOK_AT), "--up", csv(UP)]


def triangle_count():
    return sum(len(t) for _, _, _, t in objects())


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit("usage: lensbench_scene.py DIR")
    out_dir = sys.argv[1]
    write_obj(os.path.join(out_dir, "lensbench.obj"))
    print(json.dumps({"obj": os.path.join(out_dir, "lensbench.obj"), "view": lensrender_view(),
                      "triangles": triangle_count()}))
