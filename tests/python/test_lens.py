"""lensrender.Lens against the CLI's lens tools and the C++ tracers (issue 24)."""
import json
import math
import subprocess

import numpy as np
import pytest

import lensrender
from support import TRACE_REFERENCE, cli_error, run_cli


def cli_json(*args):
    return json.loads(run_cli(*args)[1])


def without_timing(info):
    info.pop("pupil_build_s", None)
    return info


def test_load_gives_the_paraxial_data_of_design_section_4():
    lens = lensrender.Lens.load("dgauss")
    # ../shared/DESIGN.md §4: dgauss.50mm EFL 50.358 mm, BFD 36.106 mm (paraxial), film 36.362 mm at 10 m.
    assert lens.efl_mm == pytest.approx(50.358, abs=5e-4)
    assert lens.bfd_mm == pytest.approx(36.106, abs=5e-4)
    assert lens.film_for_focus(10.0) == pytest.approx(36.362, abs=5e-4)
    assert lens.f_number == pytest.approx(lens.efl_mm / lens.info(field_rays=0)["entrance_pupil_diameter_mm"])


def test_info_is_the_dict_of_lens_info_json():
    assert without_timing(lensrender.Lens.load("dgauss").info(field_rays=2000)) == without_timing(
        cli_json("lens", "info", "dgauss", "--json", "--field-rays", "2000"))


def test_film_and_aperture_are_those_of_the_lens_tools():
    lens = lensrender.Lens.load("dgauss")
    lens.film_mm = lens.film_for_focus(2.0)
    lens.aperture_mm = 8
    film = repr(lens.film_mm)
    expected = cli_json("lens", "info", "dgauss", "--json", "--field-rays", "0", "--film", film, "--aperture", "8")
    assert lens.info(field_rays=0) == expected
    assert expected["focus_distance_m"] == pytest.approx(2.0, rel=1e-6)
    assert lens.surfaces == expected["surfaces"]


def test_from_json_reads_back_what_lens_convert_writes(tmp_path):
    out = tmp_path / "dgauss.json"
    run_cli("lens", "convert", "dgauss", "-o", out)
    loaded, converted = lensrender.Lens.load("dgauss"), lensrender.Lens.from_json(out.read_text())
    assert converted.efl_mm == loaded.efl_mm and converted.bfd_mm == loaded.bfd_mm
    # The same surfaces, read from other lines of another file.
    drop_line = lambda surfaces: [{k: v for k, v in s.items() if k != "line"} for s in surfaces]
    assert drop_line(converted.surfaces) == drop_line(loaded.surfaces)


def random_rays(n, seed, film_radius_mm=20.0):
    rng = np.random.default_rng(seed)
    points = np.zeros((n, 3))
    points[:, :2] = rng.uniform(-film_radius_mm, film_radius_mm, (n, 2))
    directions = rng.normal(size=(n, 3)) * [0.4, 0.4, 1.0]
    directions[:, 2] = np.abs(directions[:, 2])
    directions /= np.linalg.norm(directions, axis=1)[:, None]
    return points, directions


FATES = ["passed", "missed_surface", "blocked_by_rim", "blocked_by_stop", "total_internal_reflection"]


def test_trace_is_the_batch_tracer_bit_for_bit_and_agrees_with_the_scalar_one(tmp_path):
    lens = lensrender.Lens.load("dgauss")
    lens.film_mm, lens.aperture_mm = 37.0, 10.0
    points, directions = random_rays(1000, seed=1)  # not a multiple of 64: a partial batch
    rays = tmp_path / "rays.bin"
    np.hstack([points, directions]).tofile(rays)
    out = tmp_path / "out.bin"
    subprocess.run([TRACE_REFERENCE, "dgauss", "37", "10", rays, out], check=True)
    ref = np.fromfile(out).reshape(-1, 2, 9)
    batch, scalar = ref[:, 0], ref[:, 1]
    t = lens.trace(points, directions)
    passed = batch[:, 6] == 0
    assert np.array_equal(t["passed"], passed)
    assert np.array_equal(t["points_mm"][passed], batch[passed, 0:3])  # bit for bit
    assert np.array_equal(t["directions"][passed], batch[passed, 3:6])
    assert np.isnan(t["points_mm"][~passed]).all()
    assert list(t["fate"]) == [FATES[int(f)] for f in batch[:, 6]]
    assert np.array_equal(t["surface"], batch[:, 7].astype(np.int32))
    assert np.array_equal(t["transmission"], batch[:, 8])
    # Every fate occurs; the scalar tracer gives the same fates and the same rays to rounding.
    assert {"passed", "blocked_by_rim", "blocked_by_stop"} <= set(t["fate"])
    assert np.array_equal(batch[:, 6:8], scalar[:, 6:8])
    assert np.allclose(batch[passed, :6], scalar[passed, :6], rtol=0, atol=1e-9)


def test_trace_of_an_empty_array_is_empty():
    t = lensrender.Lens.load("dgauss").trace(np.zeros((0, 3)), np.zeros((0, 3)))
    assert t["points_mm"].shape == (0, 3) and t["passed"].shape == (0,)


@pytest.mark.parametrize("points, message", [
    (np.zeros((4, 3), dtype=np.float32), "dtype float32"),
    (np.zeros((4, 3), dtype=np.int64), "dtype int64"),
    (np.zeros((4, 2)), "shape (4, 2)"),
    (np.zeros(12), "shape (12,)"),
    (np.zeros((3, 4))[:, :3], "non-contiguous"),
    (np.zeros((3, 8))[:, ::3][:, :3], "non-contiguous"),
    (np.array([[0, 0, math.nan]] * 4), "row 0 is not finite"),
    (np.array([[0, 0, 0]] * 3 + [[math.inf, 0, 0]]), "row 3 is not finite"),
    ([[0.0, 0.0, 0.0]] * 4, "got <class 'list'>"),
    (np.zeros((5, 3)), "5 rows for"),
])
def test_trace_refuses_bad_arrays(points, message):
    lens = lensrender.Lens.load("dgauss")
    directions = np.tile([0.0, 0.0, 1.0], (4, 1))
    with pytest.raises(ValueError) as error:
        lens.trace(points, directions) if message != "5 rows for" else lens.trace(directions, points)
    assert message in str(error.value)


def test_trace_refuses_bad_directions_and_wavelengths():
    lens = lensrender.Lens.load("dgauss")
    points = np.zeros((2, 3))
    with pytest.raises(ValueError, match="row 1 does not have unit length"):
        lens.trace(points, np.array([[0, 0, 1.0], [0, 0, 2.0]]))
    with pytest.raises(ValueError, match="wavelength_nm: must be from 380 to 780"):
        lens.trace(points, np.array([[0, 0, 1.0]] * 2), wavelength_nm=1000)
    with pytest.raises(ValueError, match="film_mm: must be a finite number"):
        lens.film_mm = math.nan


def test_exit_pupil_bounds_hold_every_passing_ray_and_survival_is_lens_infos():
    lens = lensrender.Lens.load("dgauss")
    half = 0.5 * 43.27
    pupil = lens.exit_pupil(0.5 * half, rays=20000)
    # lens info's survey of the same lens at 50% of the half-diagonal (the same seed).
    survey = cli_json("lens", "info", "dgauss", "--json", "--field-rays", "20000")["field_survey"][1]
    assert pupil["survival_pupil"] == survey["survival_pupil"]
    assert pupil["survival_rear"] == survey["survival_rear"]
    # Rays from the film point toward a grid over the rear disk: every one that passes crosses
    # the rear-vertex plane inside the bounds, and most inside pass (the pupil fills its box).
    h, d = pupil["film_radius_mm"], lens.film_mm
    r = pupil["rear_disk_radius_mm"]
    x, y = np.meshgrid(np.linspace(-r, r, 201), np.linspace(-r, r, 201))
    targets = np.stack([x.ravel(), y.ravel(), np.full(x.size, d)], axis=1)
    points = np.tile([h, 0.0, 0.0], (len(targets), 1))
    directions = targets - points
    directions /= np.linalg.norm(directions, axis=1)[:, None]
    passed = lens.trace(points, directions)["passed"]
    (x0, y0), (x1, y1) = pupil["bounds_min_mm"], pupil["bounds_max_mm"]
    inside = (targets[:, 0] >= x0) & (targets[:, 0] <= x1) & (targets[:, 1] >= y0) & (targets[:, 1] <= y1)
    assert passed.sum() > 1000
    assert not (passed & ~inside).any()
    assert passed[inside].mean() > 0.5
    with pytest.raises(ValueError, match="film_radius_mm"):
        lens.exit_pupil(100.0)


def test_lens_errors_are_value_errors_with_the_clis_location(tmp_path):
    bad = tmp_path / "bad.dat"
    bad.write_text("# three columns\n50.0 3.0 1.5\n")
    with pytest.raises(ValueError) as error:
        lensrender.Lens.load(str(bad))
    assert str(error.value) == cli_error("lens", "info", bad)
    assert f"{bad}:2:1: expected 4 numbers" in str(error.value)
    with pytest.raises(ValueError, match=r"^<json>:1:\d+: "):
        lensrender.Lens.from_json('{"format": "lensrender-lens", "surfaces": [1]}')
    with pytest.raises(ValueError, match="^--aperture: "):
        lensrender.Lens.load("dgauss").aperture_mm = 1000
