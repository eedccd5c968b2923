#!/usr/bin/env python3
"""Writes the two aspheric example lenses of lenses/zemax/ (see lenses/zemax/README.md).

Both are a plano-convex singlet of model glass nd = 1.5168, Vd = 64.17 (N-BK7's), 6 mm thick,
flat side (the stop, 24 mm) toward the scene, focal length f = 50 mm:

- plano_hyperbolic_50mm.zmx: the rear surface is the hyperboloid that focuses light
  travelling parallel to the axis inside the glass to one point without spherical aberration
  (a conic of eccentricity e = n, i.e. conic constant k = -n^2, vertex radius R = -(n - 1) f;
  Descartes; e.g. Born & Wolf, Principles of Optics §4.2.3). The flat front leaves an axial
  beam parallel, so the lens is free of spherical aberration on axis: EFL = BFD = f.
- even_asphere_50mm.zmx: the same lens with the rear surface written as a Zemax even asphere
  on the sphere of the same vertex radius (CONI 0): PARM 2..8 (A4..A16) are the least-squares
  fit of the hyperboloid's departure from that sphere over the clear aperture (printed: the
  largest sag error of the fit).

Run from the repository root: python3 scripts/make_aspheric_lenses.py
"""
import math
import os

N = 1.5168
VD = 64.17
F = 50.0
SEMI = 12.0
THICKNESS = 6.0
R = -(N - 1.0) * F
C = 1.0 / R
K = -N * N


def num(x):
    """Shortest decimal that reads back to the same double."""
    return repr(float(x))


def sag_conic(c, k, r):
    return c * r * r / (1.0 + math.sqrt(1.0 - (1.0 + k) * c * c * r * r))


def solve(a, b):
    """Gaussian elimination with partial pivoting (a is n x n, b has n entries)."""
    n = len(b)
    m = [row[:] + [b[i]] for i, row in enumerate(a)]
    for col in range(n):
        piv = max(range(col, n), key=lambda i: abs(m[i][col]))
        m[col], m[piv] = m[piv], m[col]
        for i in range(col + 1, n):
            f = m[i][col] / m[col][col]
            for j in range(col, n + 1):
                m[i][j] -= f * m[col][j]
    x = [0.0] * n
    for i in reversed(range(n)):
        x[i] = (m[i][n] - sum(m[i][j] * x[j] for j in range(i + 1, n))) / m[i][i]
    return x


def fit_departure():
    """A4..A16 (r^4..r^16) minimising the squared sag error over r in [0, SEMI]; the basis is
    (r / SEMI)^(2i) so that the normal equations stay well conditioned."""
    samples = [SEMI * j / 400 for j in range(401)]
    powers = list(range(2, 9))
    rows = [[(r / SEMI) ** (2 * p) for p in powers] for r in samples]
    target = [sag_conic(C, K, r) - sag_conic(C, 0.0, r) for r in samples]
    ata = [[sum(row[i] * row[j] for row in rows) for j in range(len(powers))] for i in range(len(powers))]
    atb = [sum(row[i] * t for row, t in zip(rows, target)) for i in range(len(powers))]
    x = solve(ata, atb)
    coefficients = [x[i] / SEMI ** (2 * p) for i, p in enumerate(powers)]
    worst = max(abs(sum(a * r ** (2 * p) for a, p in zip(coefficients, powers)) - t) for r, t in zip(samples, target))
    return coefficients, worst


def header(name, note):
    return "\n".join([
        "VERS 0",
        "MODE SEQ",
        "NAME " + name,
        "NOTE 0 " + note,
        "UNIT MM X W X CM MR CPMM",
        "ENPD " + num(2 * SEMI),
        "FTYP 0 0 2 1 0 0 0",
        "XFLN 0 0",
        "YFLN 0 5",
        "WAVM 1 0.5875618 1",
        "PWAV 1",
        "SURF 0",
        "  TYPE STANDARD",
        "  CURV 0.0",
        "  DISZ INFINITY",
        "SURF 1",
        "  STOP",
        "  TYPE STANDARD",
        "  CURV 0.0",
        "  DISZ " + num(THICKNESS),
        "  GLAS ___BLANK 1 0 %s %s" % (num(N), num(VD)),
        "  DIAM %s 1 0 0 1 \"\"" % num(SEMI),
    ]) + "\n"


def image(distance):
    return "\n".join([
        "  DISZ " + num(distance),
        "  DIAM %s 1 0 0 1 \"\"" % num(SEMI),
        "SURF 3",
        "  TYPE STANDARD",
        "  CURV 0.0",
        "  DISZ 0",
    ]) + "\n"


def main():
    folder = os.path.join("lenses", "zemax")
    os.makedirs(folder, exist_ok=True)
    with open(os.path.join(folder, "plano_hyperbolic_50mm.zmx"), "w", newline="\r\n") as f:
        f.write(header("Plano-hyperbolic singlet f = 50 mm f/2.1 (lensrender example)",
                       "rear conic k = -n^2: no spherical aberration on axis; scripts/make_aspheric_lenses.py"))
        f.write("SURF 2\n  TYPE STANDARD\n  CURV %s\n  CONI %s\n" % (num(C), num(K)))
        f.write(image(F))
    coefficients, worst = fit_departure()
    with open(os.path.join(folder, "even_asphere_50mm.zmx"), "w", newline="\r\n") as f:
        f.write(header("Even-asphere singlet f = 50 mm f/2.1 (lensrender example)",
                       "the hyperboloid as sphere + A4..A16 (fit error %.1e mm); scripts/make_aspheric_lenses.py" % worst))
        f.write("SURF 2\n  TYPE EVENASPH\n  CURV %s\n  PARM 1 0\n" % num(C))
        for i, a in enumerate(coefficients):
            f.write("  PARM %d %s\n" % (i + 2, num(a)))
        f.write("  CONI 0\n")
        f.write(image(F))
    print("largest sag error of the even-asphere fit: %.3g mm" % worst)


if __name__ == "__main__":
    main()
