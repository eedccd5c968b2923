"""Depth-of-field sweep (docs/python.md): the depth-of-field scene through the 50 mm double
Gauss focused at 10 m, at four f-numbers, with the lens's own blur-spot diameter (the coc
AOV, traced through the lens) against the depth of the point seen (the Z AOV).

    PYTHONPATH=build/python python3 docs/python/dof_sweep.py docs/python/dof_sweep.png
"""
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

import lensrender

f_numbers = [2.5, 4, 8, 16]
# One call renders the series (the scene and its BVH are loaded once).
results = lensrender.render("scenes/dof.gltf", lens="dgauss", focus_m=10, fstop=",".join(map(str, f_numbers)),
                            spp=16, resolution=(240, 160), seed=1, aov="Z,coc", aov_camera="pinhole", quiet=True)

fig = plt.figure(figsize=(9, 4.6), dpi=80)
grid = fig.add_gridspec(2, 4, height_ratios=[1, 1.3])
for i, (f, (image, aovs, info)) in enumerate(zip(f_numbers, results)):
    n = info["metadata"]["lensrender:f_number"]
    exposure = 4 * n * n / np.pi  # a white diffuse surface under unit radiance near 1 at every stop
    ax = fig.add_subplot(grid[0, i])
    ax.imshow(np.clip(exposure * image, 0, 1) ** (1 / 2.2))
    ax.set_title(f"f/{f:g}")
    ax.axis("off")
plot = fig.add_subplot(grid[1, :])
for f, (image, aovs, info) in zip(f_numbers, results):
    z, coc = aovs["Z"].ravel(), aovs["coc"].ravel()
    seen = np.isfinite(z)
    plot.plot(z[seen], 1000 * coc[seen], ".", markersize=2, label=f"f/{f:g}")
plot.axvline(10, color="grey", linewidth=0.8)
plot.set_xscale("log")
plot.set_xlabel("depth Z of the point seen [m] (focused at 10 m)")
plot.set_ylabel("blur spot on the film [µm]")
plot.legend(markerscale=6)
fig.tight_layout()
fig.savefig(sys.argv[1] if len(sys.argv) > 1 else "dof_sweep.png")
