"""What the Python module's tests share: the CLI and the C++ helpers (paths from CTest's
environment, tests/python/CMakeLists.txt), run as the independent reference."""
import os
import subprocess

import numpy as np

LENSRENDER = os.environ.get("LR_LENSRENDER", "build/src/app/lensrender")
EXR_DUMP = os.environ.get("LR_EXR_DUMP", "build/tests/python/python_test_exr_dump")
TRACE_REFERENCE = os.environ.get("LR_TRACE_REFERENCE", "build/tests/python/python_test_trace")


def run_cli(*args, check=True):
    """Runs lensrender with `args`; returns (exit code, stdout, stderr)."""
    p = subprocess.run([LENSRENDER, *map(str, args)], capture_output=True, text=True)
    if check and p.returncode != 0:
        raise AssertionError(f"lensrender {args} failed ({p.returncode}): {p.stderr}")
    return p.returncode, p.stdout, p.stderr


def cli_error(*args):
    """The CLI's message for bad input (exit 2), without 'lensrender: ' and CLI11's help hint."""
    code, _, err = run_cli(*args, check=False)
    assert code == 2, (code, err)
    first = err.strip().splitlines()[-1] if "Run with --help" not in err else err.strip().splitlines()[-2]
    assert first.startswith("lensrender: "), err
    return first[len("lensrender: "):]


def read_exr(path, tmp_path):
    """{channel name: float32 H x W array} of an image, read by OpenImageIO (the helper)."""
    out = tmp_path / (os.path.basename(path) + ".raw")
    subprocess.run([EXR_DUMP, str(path), str(out)], check=True)
    data = out.read_bytes()
    header, raw = data.split(b"\n", 1)
    fields = header.decode().split()
    width, height, channels = map(int, fields[:3])
    pixels = np.frombuffer(raw, dtype=np.float32).reshape(height, width, channels)
    return {name: pixels[:, :, c] for c, name in enumerate(fields[3:])}
