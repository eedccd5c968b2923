#!/usr/bin/env python3
"""Runs `lens draw` / `lens plot` (through PROGRAM, which takes lensrender's command line:
`PROGRAM lens draw LENS -o X.svg ...`) and checks the results with a real XML parser
(xml.etree) and the CSV module: well-formed SVG, the expected elements (one path per glass
element, one polyline per ray, axis labels, legend), sane chart values; bad options fail
with a message naming the option and leave no file behind.

Usage: check_lens_svgs.py PROGRAM OUTDIR
"""
import csv
import math
import os
import shutil
import subprocess
import sys
import xml.etree.ElementTree as ET

SVG = "{http://www.w3.org/2000/svg}"
failures = []


def check(condition, message):
    if not condition:
        failures.append(message)
    return condition


def run(program, args, expect_rc=0):
    result = subprocess.run([program] + args, capture_output=True, text=True, timeout=120)
    check(result.returncode == expect_rc, "%s: exit %d, expected %d; stderr: %s" %
          (" ".join(args), result.returncode, expect_rc, result.stderr.strip()))
    return result


def parse_svg(path):
    try:
        root = ET.parse(path).getroot()
    except (ET.ParseError, OSError) as e:
        check(False, "%s: not well-formed XML: %s" % (path, e))
        return None
    check(root.tag == SVG + "svg", "%s: root is %s, not svg" % (path, root.tag))
    check(root.find(SVG + "title") is not None and root.find(SVG + "title").text, "%s: no <title>" % path)
    return root


def with_class(root, tag, cls):
    return [e for e in root.iter(SVG + tag) if cls in e.get("class", "").split()]


def texts(root):
    return ["".join(e.itertext()) for e in root.iter(SVG + "text")]


def main(program, out):
    shutil.rmtree(out, ignore_errors=True)
    os.makedirs(out)

    # Cross-section of the double Gauss: 6 glass elements (MLD p.312), 3 fans of 7 rays.
    path = os.path.join(out, "dgauss.svg")
    run(program, ["lens", "draw", "dgauss.50mm", "--film", "36.36", "--rays", "7", "-o", path])
    root = parse_svg(path)
    if root is not None:
        check(len(with_class(root, "path", "element")) == 6, "dgauss: %d element paths, expected 6"
              % len(with_class(root, "path", "element")))
        rays = with_class(root, "polyline", "ray")
        check(len(rays) == 21, "dgauss: %d ray polylines, expected 3 fans x 7" % len(rays))
        for r in rays:
            pts = r.get("points").split()
            check(len(pts) >= 2, "dgauss: a ray polyline with %d points" % len(pts))
        check(len(with_class(root, "line", "stop")) == 2, "dgauss: the stop should be two bars around a gap")
        check(len(with_class(root, "line", "film")) == 1, "dgauss: no film line")
        check(len(with_class(root, "line", "axis")) == 1, "dgauss: no optical axis")
        check(len(with_class(root, "g", "legend")) == 1, "dgauss: no legend")
        check(any("10 mm" in t for t in texts(root)), "dgauss: no scale bar label")
        # Fully open, some off-axis rays are vignetted: dead ends are marked.
        check(len(with_class(root, "path", "dead-end")) > 0, "dgauss: no dead-end markers")
        for e in with_class(root, "path", "element"):
            check(e.get("d", "").rstrip().endswith("Z"), "dgauss: element outline not closed")

    # Telephoto and fisheye cross-sections; the 3D view.
    for lens, elements in (("telephoto.250mm", 4), ("fisheye.10mm", None)):
        path = os.path.join(out, lens + ".svg")
        run(program, ["lens", "draw", lens, "-o", path])
        root = parse_svg(path)
        if root is not None:
            n = len(with_class(root, "path", "element"))
            check(n >= 1 and (elements is None or n == elements), "%s: %d element paths" % (lens, n))
            check(len(with_class(root, "polyline", "ray")) == 33, "%s: expected 3 x 11 rays" % lens)
    path = os.path.join(out, "dgauss_3d.svg")
    run(program, ["lens", "draw", "dgauss.50mm", "--view", "3d", "--rays", "64", "-o", path])
    root = parse_svg(path)
    if root is not None:
        check(len(with_class(root, "polyline", "rim")) == 11, "dgauss 3d: expected 11 surface rims")
        check(len(with_class(root, "circle", "hit")) > 64, "dgauss 3d: too few hit points")

    # Charts: axes with labels and units, legend, and the CSV next to the SVG.
    charts = {}
    for what in ("vignetting", "distortion", "focus"):
        path = os.path.join(out, "dgauss_%s.svg" % what)
        run(program, ["lens", "plot", "dgauss.50mm", "--film", "36.36", "--what", what, "-o", path])
        root = parse_svg(path)
        if root is not None:
            labels = [("".join(e.itertext())) for e in with_class(root, "text", "axis-label")]
            check(len(labels) == 2 and all("(" in l and ")" in l for l in labels),
                  "%s chart: axis labels with units expected, found %r" % (what, labels))
            check(len(with_class(root, "text", "tick-label")) >= 6, "%s chart: too few tick labels" % what)
            check(len(with_class(root, "polyline", "series")) == 2, "%s chart: expected 2 series" % what)
            check(len(with_class(root, "text", "legend-label")) == 2, "%s chart: expected 2 legend entries" % what)
            check(len(with_class(root, "text", "title")) == 1, "%s chart: no title" % what)
        csv_path = path[:-4] + ".csv"
        if check(os.path.exists(csv_path), "%s: no CSV written" % what):
            with open(csv_path) as f:
                rows = list(csv.DictReader(f))
            check(len(rows) > 5, "%s CSV: only %d rows" % (what, len(rows)))
            for row in rows:
                check(all(math.isfinite(float(v)) for v in row.values()), "%s CSV: non-finite value" % what)
            charts[what] = rows

    vig = charts.get("vignetting", [])
    if vig:
        rel = [float(r["relative_illumination"]) for r in vig]
        check(rel[0] == 1.0, "vignetting: centre value %r, expected 1" % rel[0])
        check(all(b <= a + 1e-3 for a, b in zip(rel, rel[1:])), "vignetting: not non-increasing for dgauss")
        check(all(0 <= v <= 1 + 1e-9 for v in rel), "vignetting: values outside [0, 1]")
        radius = [float(r["film_radius_mm"]) for r in vig]
        check(abs(radius[-1] - 0.5 * 43.27) < 1e-9,
              "vignetting: last film position %r, expected 21.635 (default 43.27 mm diagonal)" % radius[-1])
    dist = charts.get("distortion", [])
    if dist:
        for r in dist:
            angle, par, real = (float(r[k]) for k in ("field_angle_deg", "paraxial_height_mm", "real_height_mm"))
            # Paraxial height = EFL tan(angle), EFL 50.358 mm (independent trace, README).
            check(abs(par - 50.358 * math.tan(math.radians(angle))) < 1e-3 * max(1, par),
                  "distortion: paraxial height %r at %r deg" % (par, angle))
            if 0 < angle <= 2:
                check(abs(real - par) < 2e-3 * par, "distortion: real %r vs paraxial %r at %r deg" % (real, par, angle))
    foc = charts.get("focus", [])
    if foc:
        film = [float(r["film_distance_mm"]) for r in foc]
        dist_m = [float(r["focus_distance_m"]) for r in foc]
        check(all(b > a for a, b in zip(film, film[1:])), "focus: film distances not increasing")
        check(all(b < a for a, b in zip(dist_m, dist_m[1:])), "focus: focus distances not decreasing")
        check(film[0] > 36.106 - 1e-3, "focus: starts before the infinity film distance 36.106 mm")

    # Colour (issue 9): a patent lens with Vd per glass. F, d and C fans in three colours.
    patent = "patents/1953-angenieux-double-gauss-us2701982"
    path = os.path.join(out, "fdc.svg")
    run(program, ["lens", "draw", patent, "--chromatic", "--field", "0,1", "--rays", "5", "-o", path])
    root = parse_svg(path)
    if root is not None:
        fans = with_class(root, "g", "fan")
        check(len(fans) == 6, "--chromatic: expected 2 fields x 3 wavelengths = 6 fans, found %d" % len(fans))
        check(len({f.get("stroke") for f in fans}) == 3, "--chromatic: expected 3 fan colours")
        for label in ("rays at 486.1 nm", "rays at 587.6 nm", "rays at 656.3 nm"):
            check(label in texts(root), "--chromatic: legend lacks %r" % label)
    path = os.path.join(out, "chromatic.svg")
    run(program, ["lens", "plot", patent, "--what", "chromatic", "-o", path])
    root = parse_svg(path)
    if root is not None:
        check(len(with_class(root, "polyline", "series")) == 2, "chromatic chart: expected 2 series")
    csv_path = path[:-4] + ".csv"
    if check(os.path.exists(csv_path), "chromatic: no CSV written"):
        with open(csv_path) as f:
            rows = list(csv.DictReader(f))
        nm = [float(r["wavelength_nm"]) for r in rows]
        check(nm == [400.0 + 10 * i for i in range(31)], "chromatic: wavelengths not 400..700 step 10")
        shift = {float(r["wavelength_nm"]): float(r["paraxial_shift_mm"]) for r in rows}
        span = max(shift.values()) - min(shift.values())
        # The shift is 0 at the d line (587.6 nm), between the 580 and 590 rows.
        check(span > 0 and abs(shift[590.0]) < 0.2 * span and abs(shift[580.0]) < 0.2 * span,
              "chromatic: the d-line shift is not near 0 (%r)" % shift.get(590.0))
    bad = os.path.join(out, "bad.svg")
    r = run(program, ["lens", "draw", "dgauss.50mm", "--chromatic", "-o", bad], expect_rc=2)
    check("--chromatic" in r.stderr, "--chromatic without glass data: message does not name the option: %r" % r.stderr)
    r = run(program, ["lens", "plot", "dgauss.50mm", "--what", "chromatic", "-o", bad], expect_rc=2)
    check("--what" in r.stderr, "chromatic chart without glass data: message does not name the option: %r" % r.stderr)

    # Ghosts (issue 26): the film image of a point light at infinity, ghosts only (PNG, EXR,
    # CSV) and the SVG cross-section with the three brightest ghost paths.
    path = os.path.join(out, "ghosts.svg")
    run(program, ["lens", "plot", "dgauss.50mm", "--what", "ghosts", "--field-deg", "8", "--rays", "60", "-o", path])
    root = parse_svg(path)
    if root is not None:
        fans = with_class(root, "g", "ghost-fan")
        check(len(fans) == 3, "ghosts: %d ghost fans, expected the 3 brightest" % len(fans))
        for f in fans:
            rays = [e for e in f.iter(SVG + "polyline") if e.get("class") == "ray" or e.get("class") == "ghost-ray"]
            check(len(rays) >= 1, "ghosts: a ghost fan without rays")
        check(not with_class(root, "g", "fan"), "ghosts: film fans drawn beside the ghost paths")
        check(any(t.startswith("ghost ") for t in texts(root)), "ghosts: no ghost label in the legend")
    with open(path[:-4] + ".png", "rb") as f:
        check(f.read(8) == b"\x89PNG\r\n\x1a\n", "ghosts: the .png is not a PNG")
    check(os.path.exists(path[:-4] + ".exr"), "ghosts: no EXR written")
    with open(path[:-4] + ".csv") as f:
        rows = list(csv.DictReader(f))
    # The double Gauss has 10 surfaces with an index change: 45 pairs, brightest first.
    check(len(rows) == 45, "ghosts: %d CSV rows, expected 45 pairs" % len(rows))
    energies = [float(r["relative_energy"]) for r in rows]
    check(energies == sorted(energies, reverse=True) and energies[0] > 0, "ghosts: rows not brightest first")
    check(all(int(r["first"]) < int(r["second"]) for r in rows), "ghosts: a pair with first >= second")
    # On axis at f/11 each bright ghost matches its paraxial prediction (the disk of radius
    # rho has the RMS radius rho / sqrt 2; 10% + 0.2 mm, energy 15%), as in tests/lens.
    path = os.path.join(out, "ghosts_axis.svg")
    run(program, ["lens", "plot", "dgauss.50mm", "--what", "ghosts", "--aperture", "4", "--rays", "120", "-o", path])
    with open(path[:-4] + ".csv") as f:
        rows = [r for r in csv.DictReader(f) if float(r["paraxial_radius_mm"]) < 21.6]
    check(len(rows) >= 5, "ghosts on axis: %d ghosts on the film, expected at least 5" % len(rows))
    for r in rows[:5]:
        rho, rms = float(r["paraxial_radius_mm"]), float(r["rms_radius_mm"])
        e, pe = float(r["relative_energy"]), float(r["paraxial_relative_energy"])
        pair = r["first"] + "," + r["second"]
        check(abs(rms - rho / math.sqrt(2)) < 0.1 * rho / math.sqrt(2) + 0.2,
              "ghost %s: RMS radius %g, paraxial %g / sqrt 2" % (pair, rms, rho))
        check(abs(e - pe) < 0.15 * pe, "ghost %s: energy %g, paraxial %g" % (pair, e, pe))
        check(abs(float(r["centroid_x_mm"])) < 0.05 and abs(float(r["centroid_y_mm"])) < 0.05,
              "ghost %s: centroid off the axis" % pair)
    # `lens draw --ghost I,J`: that path alone, --rays of it.
    path = os.path.join(out, "ghost_path.svg")
    run(program, ["lens", "draw", "dgauss.50mm", "--ghost", "6,8", "--field-deg", "5", "--rays", "9", "-o", path])
    root = parse_svg(path)
    if root is not None:
        fans = with_class(root, "g", "ghost-fan")
        check(len(fans) == 1, "draw --ghost: %d ghost fans, expected 1" % len(fans))
        check(len(with_class(root, "polyline", "ghost-ray")) == 9, "draw --ghost: expected 9 ghost rays")
        check(not with_class(root, "g", "fan"), "draw --ghost: film fans drawn too")

    # Bad input: a message naming the option, exit 2, nothing written.
    bad = os.path.join(out, "bad.svg")
    r = run(program, ["lens", "draw", "dgauss.50mm", "--rays", "-3", "-o", bad], expect_rc=2)
    check("--rays" in r.stderr, "--rays -3: message does not name the option: %r" % r.stderr)
    r = run(program, ["lens", "draw", "dgauss.50mm", "-o", os.path.join(out, "bad.png")], expect_rc=2)
    check("--output" in r.stderr, "-o bad.png: message does not name the option: %r" % r.stderr)
    r = run(program, ["lens", "draw", "dgauss.50mm", "--aperture", "99", "-o", bad], expect_rc=2)
    check("--aperture" in r.stderr, "--aperture 99: message does not name the option: %r" % r.stderr)
    r = subprocess.run([program, "lens", "plot", "dgauss.50mm", "--what", "sharpness", "-o", bad],
                       capture_output=True, text=True, timeout=60)
    check(r.returncode != 0 and "--what" in (r.stderr + r.stdout), "--what sharpness: accepted or unnamed")
    for args, option in ((["plot", "dgauss.50mm", "--what", "ghosts", "--field-deg", "95"], "--field-deg"),
                         (["plot", "dgauss.50mm", "--what", "ghosts", "--rays", "0"], "--rays"),
                         (["plot", "dgauss.50mm", "--what", "ghosts", "--width", "1"], "--width"),
                         (["plot", "dgauss.50mm", "--what", "ghosts", "--coating", "no-such-coating"], "--coating"),
                         (["plot", "dgauss.50mm", "--what", "ghosts", "--sensor-reflectance", "2"], "--sensor-reflectance"),
                         (["draw", "dgauss.50mm", "--ghost", "3,3"], "--ghost"),
                         (["draw", "dgauss.50mm", "--ghost", "5,8"], "--ghost"),  # 5: the stop, in air
                         (["draw", "dgauss.50mm", "--ghost", "6,8", "--view", "3d"], "--ghost")):
        r = run(program, ["lens"] + args + ["-o", bad], expect_rc=2)
        check(option in r.stderr, "%s: message does not name %s: %r" % (" ".join(args), option, r.stderr))
    leftovers = [f for f in os.listdir(out) if f.startswith("bad") or f.startswith(".bad")]
    check(not leftovers, "bad input left files behind: %r" % leftovers)

    for f in failures:
        print("FAIL: " + f, file=sys.stderr)
    print("check_lens_svgs: %d failure(s)" % len(failures))
    return 1 if failures else 0


if __name__ == "__main__":
    if len(sys.argv) != 3:
        print(__doc__, file=sys.stderr)
        sys.exit(2)
    sys.exit(main(sys.argv[1], sys.argv[2]))
