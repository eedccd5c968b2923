"""lensrender.render against the CLI's EXR, its errors, progress, Ctrl-C and the GIL (issue 24)."""
import os
import signal
import threading
import time

import numpy as np
import pytest

import lensrender
from support import cli_error, read_exr, run_cli

SCENE = "scenes/dof.gltf"
SMALL = dict(spp=4, resolution=(64, 40), seed=7, quiet=True)


def cli_render(tmp_path, *args):
    base = tmp_path / "cli"
    run_cli(SCENE, "--spp", "4", "--resolution", "64x40", "--seed", "7", "--quiet", "-o", base, *args)
    return read_exr(str(base) + ".exr", tmp_path)


def test_render_is_the_clis_exr_bit_for_bit(tmp_path):
    image, aovs, info = lensrender.render(SCENE, fstop=4, focus_m=3, **SMALL)
    exr = cli_render(tmp_path, "--fstop", "4", "--focus", "3")
    assert image.shape == (40, 64, 3) and image.dtype == np.float32 and image.flags.c_contiguous
    assert aovs == {}
    for c, name in enumerate("RGB"):
        assert np.array_equal(image[:, :, c], exr[name]), name
    assert image.mean() > 0
    md = info["metadata"]
    assert md["lensrender:seed"] == "7" and md["lensrender:spp"] == 4
    assert md["lensrender:f_number"] == pytest.approx(4, rel=1e-6)
    assert info["stats"]["camera_samples"] == 64 * 40 * 4 and info["stats"]["per_image"][0]["file"] is None


def test_aovs_are_the_clis_exr_channels_bit_for_bit(tmp_path):
    image, aovs, _ = lensrender.render(SCENE, aov="Z,N,coc,spp", aov_camera="pinhole", **SMALL)
    exr = cli_render(tmp_path, "--aov", "Z,N,coc,spp", "--aov-camera", "pinhole")
    assert sorted(aovs) == sorted(set(exr) - set("RGB"))
    for name, plane in aovs.items():
        assert plane.shape == (40, 64) and np.array_equal(plane, exr[name]), name
    assert np.array_equal(image[:, :, 1], exr["G"])


def test_options_with_underscores_lists_and_paths(tmp_path):
    # A pinhole placed by look_from/look_at: the same image as the CLI's with the same options.
    options = dict(camera_model="pinhole", look_from=(0, 1.2, 6), look_at=[0, 1, 0], film_diag=30)
    image, _, info = lensrender.render(SCENE, **options, **SMALL)
    exr = cli_render(tmp_path, "--camera-model", "pinhole", "--look-from", "0,1.2,6", "--look-at", "0,1,0",
                     "--film-diag", "30")
    assert np.array_equal(image[:, :, 0], exr["R"])
    assert info["metadata"]["lensrender:camera_model"] == "pinhole"
    # output= writes the CLI's files (and only then); a path-like scene and output work.
    from pathlib import Path
    _, _, info = lensrender.render(Path(SCENE), output=tmp_path / "py", **SMALL)
    assert np.array_equal(read_exr(tmp_path / "py.exr", tmp_path)["B"], lensrender.render(SCENE, **SMALL)[0][:, :, 2])
    assert (tmp_path / "py.png").exists()


def test_a_series_returns_one_result_per_image():
    results = lensrender.render(SCENE, fstop="2.5,10", **SMALL)
    assert len(results) == 2
    (bright, _, a), (dark, _, b) = results
    assert a["metadata"]["lensrender:f_number"] == pytest.approx(2.5, rel=1e-6)
    assert b["metadata"]["lensrender:f_number"] == pytest.approx(10, rel=1e-6)
    assert dark.mean() < bright.mean() / 8  # (10/2.5)^2 = 16 times less light, within noise


def test_progress_is_reported_up_to_one():
    fractions = []
    lensrender.render(SCENE, spp=64, resolution=(96, 64), quiet=True, progress=fractions.append)
    assert fractions[-1] == 1.0 and fractions == sorted(fractions) and all(0 <= f <= 1 for f in fractions)
    with pytest.raises(ZeroDivisionError):  # the callback's error stops the render and comes out
        lensrender.render(SCENE, spp=256, resolution=(160, 100), quiet=True, progress=lambda f: 1 / 0)


# Every class of input error: the CLI's message, as ValueError.
@pytest.mark.parametrize("kwargs, cli_args", [
    (dict(spp=0), ["--spp=0"]),                                           # a CLI11 validator
    (dict(no_such_option=1), ["--no-such-option=1"]),                     # an unknown option
    (dict(film_mm=36, focus_m=3), ["--film=36", "--focus=3"]),            # options that exclude each other
    (dict(fstop=0.1), ["--fstop=0.1"]),                                   # the plan's checks
    (dict(aperture="1:2:0"), ["--aperture=1:2:0"]),                       # a series
    (dict(env="no/such/env.exr"), ["--env=no/such/env.exr"]),             # an input file
    (dict(resolution=(0, 10)), ["--resolution=0x10"]),
])
def test_option_errors_are_the_clis(kwargs, cli_args):
    with pytest.raises(ValueError) as error:
        lensrender.render(SCENE, quiet=True, **kwargs)
    assert str(error.value) == cli_error(SCENE, "--quiet", *cli_args)


def test_file_errors_carry_the_clis_location(tmp_path):
    obj = tmp_path / "bad.obj"
    obj.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n")
    lens = tmp_path / "bad.dat"
    lens.write_text("# three columns\n50.0 3.0 1.5\n")
    for scene, kwargs, where in [(obj, {}, f"{obj}:4:7: "), (SCENE, dict(lens=lens), f"{lens}:2:1: "),
                                 (tmp_path / "none.gltf", {}, f"{tmp_path / 'none.gltf'}: no such file")]:
        with pytest.raises(ValueError) as error:
            lensrender.render(scene, output=tmp_path / "out", **kwargs)
        assert str(error.value).startswith(where)
        args = [f"--lens={kwargs['lens']}"] if kwargs else []
        assert str(error.value) == cli_error(scene, "-o", tmp_path / "out", *args)
    assert not list(tmp_path.glob("out*"))  # nothing written


@pytest.mark.parametrize("value", [object(), {"a": 1}, 1j])
def test_values_without_a_command_line_spelling_are_refused(value):
    with pytest.raises(ValueError, match="^seed: cannot be given as"):
        lensrender.render(SCENE, seed=value)


def test_ctrl_c_stops_the_render_and_raises_keyboard_interrupt():
    # About a minute of rendering uninterrupted; SIGINT after 0.5 s must end it within seconds.
    timer = threading.Timer(0.5, lambda: os.kill(os.getpid(), signal.SIGINT))
    start = time.monotonic()
    timer.start()
    with pytest.raises(KeyboardInterrupt):
        lensrender.render(SCENE, spp=4096, resolution=(320, 200), quiet=True)
    assert time.monotonic() - start < 5
    timer.join()
    # The module renders normally afterwards.
    assert lensrender.render(SCENE, **SMALL)[0].shape == (40, 64, 3)


def test_the_gil_is_released_while_rendering():
    ticks = []
    done = threading.Event()

    def count():
        while not done.is_set():
            ticks.append(time.monotonic())
            time.sleep(0.001)

    thread = threading.Thread(target=count)
    thread.start()
    start = time.monotonic()
    lensrender.render(SCENE, spp=64, resolution=(160, 100), quiet=True)
    end = time.monotonic()
    done.set()
    thread.join()
    during = [t for t in ticks if start < t < end]
    # The other thread ran all along: ticks at least every 50 ms (it sleeps 1 ms each).
    assert end - start > 0.2 and len(during) > (end - start) / 0.05
