#!/usr/bin/env python3
"""Distributed-render numbers for scripts/bench (issue 13; docs/distributed.md):

  overhead LENSRENDER DIR   the bench scene (scenes/dof.gltf, dgauss fully open, depth 5;
                            BENCH_RES, BENCH_SPP as scripts/bench) rendered unsharded and as
                            N = 1, 2, 8 shards plus their merge, one thread per process, the
                            configurations interleaved BENCH_REPEAT times (default 3); prints
                            the median total CPU time (user + sys of every process, getrusage)
                            of each and its ratio to the unsharded render.
  merge LENSRENDER DIR      64 shards of a 3840x2160 render: shard 1 of `--spp 64 --shard 1/64`
                            (1 spp) rendered by lensrender through the double Gauss, depth 1;
                            shards 2..64 written from it by copy_shard (tests/tools: lensrender's
                            own shard writer, shard 1's sums under shard k's header), so no
                            63 more renders are needed. Then `lensrender merge` of all 64
                            (EXR + PNG out), BENCH_REPEAT times: median wall time, CPU time and
                            peak resident memory of the merge. BENCH_MERGE_SHARDS changes 64.

Each prints its table and, as the last line, one JSON object for scripts/bench.
"""
import glob
import json
import os
import subprocess
import sys


def run(cmd):
    """Runs cmd (failing the benchmark if it fails); wall s, CPU s (user + sys), peak MB."""
    import time
    start = time.monotonic()
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL)
    _, status, usage = os.wait4(proc.pid, 0)
    wall = time.monotonic() - start
    if os.waitstatus_to_exitcode(status) != 0:
        sys.exit(f"bench_distributed: failed: {' '.join(cmd)}")
    return {"wall_s": wall, "cpu_s": usage.ru_utime + usage.ru_stime, "peak_mb": usage.ru_maxrss / 1024.0}


def median(values):
    return sorted(values)[len(values) // 2]


def overhead(binary, tmp, repeat):
    res = os.environ.get("BENCH_RES", "512x512")
    spp = os.environ.get("BENCH_SPP", "16")
    scene = ["scenes/dof.gltf", "--lens", "dgauss", "--film", "36.36", "--resolution", res, "--spp", spp,
             "--max-depth", "5", "--env", "0.3,0.35,0.45", "--seed", "1", "--camera-model", "realistic",
             "--lens-sampling", "pupil", "--threads", "1", "-q"]
    configs = {"unsharded": 0, "1 shard": 1, "2 shards": 2, "8 shards": 8}
    cpu = {name: [] for name in configs}
    merge_cpu = {name: [] for name in configs}
    # Rounds interleaved: a slow spell of the shared machine hits every configuration alike.
    for _ in range(repeat):
        for name, n in configs.items():
            base = os.path.join(tmp, f"ov{n}")
            for f in glob.glob(base + "*"):
                os.remove(f)
            if n == 0:
                cpu[name].append(run([binary] + scene + ["-o", base])["cpu_s"])
                merge_cpu[name].append(0.0)
                continue
            total = sum(run([binary] + scene + ["--shard", f"{k}/{n}", "-o", base])["cpu_s"] for k in range(1, n + 1))
            m = run([binary, "merge", "-q", "-o", base] + sorted(glob.glob(base + ".shard-*.exr")))["cpu_s"]
            cpu[name].append(total + m)
            merge_cpu[name].append(m)
    ref = median(cpu["unsharded"])
    print(f"sharding overhead: scenes/dof.gltf {res}, {spp} spp, depth 5, dgauss pupil, 1 thread per process; "
          f"total CPU time (user + sys, all processes incl. the merge), median of {repeat} interleaved rounds")
    print(f"{'':<10} {'CPU s':>7} {'merge s':>8} {'vs unsharded':>12}  range")
    out = {}
    for name in configs:
        c = median(cpu[name])
        out[name] = {"cpu_s": c, "merge_cpu_s": median(merge_cpu[name]), "ratio": c / ref}
        print(f"{name:<10} {c:>7.2f} {median(merge_cpu[name]):>8.2f} {c / ref:>11.3f}x  "
              f"{min(cpu[name]):.2f}-{max(cpu[name]):.2f}")
    return out


def merge(binary, tmp, repeat):
    shards = int(os.environ.get("BENCH_MERGE_SHARDS", "64"))
    base = os.path.join(tmp, "m4k")
    render = [binary, "scenes/dof.gltf", "--lens", "dgauss", "--film", "36.36", "--resolution", "3840x2160",
              "--spp", str(shards), "--max-depth", "1", "--env", "0.3,0.35,0.45", "--seed", "1", "-q"]
    copy_shard = os.path.join(os.path.dirname(binary), "..", "..", "tests", "tools", "copy_shard")
    gen_cpu = run(render + ["--shard", f"1/{shards}", "-o", base])["cpu_s"]
    gen_cpu += run([copy_shard, f"{base}.shard-1-of-{shards}.exr", base])["cpu_s"]
    files = sorted(glob.glob(base + ".shard-*.exr"))
    if len(files) != shards:
        sys.exit(f"bench_distributed: {len(files)} shard files, not {shards}")
    size_mb = sum(os.path.getsize(f) for f in files) / 2**20
    runs = []
    for _ in range(repeat):
        for f in glob.glob(os.path.join(tmp, "merged*")):
            os.remove(f)
        runs.append(run([binary, "merge", "-q", "-o", os.path.join(tmp, "merged")] + files))
    m = sorted(runs, key=lambda r: r["wall_s"])[len(runs) // 2]
    print(f"merge of {shards} shards of 3840x2160 (1 spp each, dgauss, depth 1; shard 1 rendered, 2..{shards} "
          f"copied by copy_shard; {size_mb:.0f} MB of shard files, made in {gen_cpu:.0f} CPU-s): wall {m['wall_s']:.2f} s, CPU {m['cpu_s']:.2f} s, peak memory "
          f"{m['peak_mb']:.0f} MB (median of {repeat}; wall range {min(r['wall_s'] for r in runs):.2f}-"
          f"{max(r['wall_s'] for r in runs):.2f} s)")
    return {"shards": shards, "shard_files_mb": size_mb, **m}


if __name__ == "__main__":
    what, binary, tmp = sys.argv[1], sys.argv[2], sys.argv[3]
    repeat = max(1, int(os.environ.get("BENCH_REPEAT", "3")))
    result = {"overhead": overhead, "merge": merge}[what](binary, tmp, repeat)
    print(json.dumps(result))
