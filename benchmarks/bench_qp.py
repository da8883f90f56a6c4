"""Tension distributions: the exact QP and the LP distributions, per pose, printed as a table.

Run:  python benchmarks/bench_qp.py [--quick] [--baseline REV]
      python benchmarks/bench_qp.py --src OLD/src [--src ...]   # compare source trees

With ``--src`` (repeatable), the script compares this tree and each other ``src/`` tree in
one run instead: each tree in a fresh process on an empty Numba cache, one after another,
for spatial-8, spatial-12 and spatial-16 (6 x 8, 6 x 12, 6 x 16): the first QP solve's CPU
time less the second's (the compilation), then ``solve_tensions(method="qp")`` per pose
(wall and CPU, best of the repeats), and the KKT certificate of its tensions
(:func:`cablekit.distributions.kkt_residual`, the multipliers recovered from the tensions
alone by least squares on the free cables, the largest over the poses solved OK).

Rows (without ``--src``):

- ``solve_tensions(method=...)`` end to end (wrench matrix, singularity test, solve, status)
  for spatial-8 (6 x 8, redundancy 2) and spatial-16 (6 x 16, redundancy 10), with this
  tree's code and, with ``--baseline REV``, with the code of git revision REV (extracted
  by ``git archive`` and run in a subprocess of this run, on the same machine, right after);
- the compiled one-pose solvers batched over the same poses with the wrench matrices
  precomputed (``cablekit.kernels.qp.min_norm_batch``, ``cablekit.kernels.lp.lp_batch``),
  cold and, for the QP, warm-started from the previous pose along a path.

Each figure is the best of several repeats after a warm-up call (compilation); the load
average is printed with the table: on a shared machine, compare rows of one run only.
Poses: uniform in the robot's workspace box, roll/pitch/yaw uniform in +-0.2 rad (seeded).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tarfile
import tempfile
from functools import partial
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
ROBOTS = {
    "spatial-8": "examples/robots/spatial-8.yaml",
    "spatial-16": "examples/robots/spatial-16.yaml",
}
TREE_ROBOTS = {
    "spatial-8": "examples/robots/spatial-8.yaml",
    "spatial-12": "examples/robots/spatial-12.yaml",
    "spatial-16": "examples/robots/spatial-16.yaml",
}

# Run in a fresh process per source tree (--src): compile time, speed and KKT certificate.
TREE = r"""
import json, sys, time
import numpy as np
import cablekit as ck
from cablekit.distributions import kkt_residual
from cablekit.spatial import rotation_from_rpy
from cablekit.statics import external_wrench

robots, N, repeat, root = json.loads(sys.argv[1])

def certificate(W, w, lo, hi, tau):
    # Multipliers from the tensions alone: a cable at a limit (to 1e-9 of the scale) is
    # active; tau_free = W_free^T lam by least squares, mu = tau - W^T lam.
    scale = max(np.abs(tau).max(), np.abs(lo).max(), np.abs(hi[np.isfinite(hi)]).max())
    act = (tau - lo <= 1e-9 * scale) | (hi - tau <= 1e-9 * scale)
    lam = np.linalg.lstsq(W[:, ~act].T, tau[~act], rcond=None)[0]
    return kkt_residual(W, w, lo, hi, tau, lam, tau - W.T @ lam)["max"]

out = {}
for k, (name, path) in enumerate(robots.items()):
    robot = ck.load_robot(f"{root}/{path}")
    rng = np.random.default_rng(2026)
    b = robot.workspace_bounds
    p = rng.uniform(b[:, 0], b[:, 1], (N, 3))
    rpy = rng.uniform(-0.2, 0.2, (N, 3))
    solve = lambda q, r: ck.solve_tensions(robot, q, rpy=r, method="qp", backend="numba")
    c0 = time.process_time()
    solve(p[:2], rpy[:2])
    c1 = time.process_time()
    solve(p[:2], rpy[:2])
    c2 = time.process_time()
    row = {"compile": (c1 - c0) - (c2 - c1) if k == 0 else None}
    walls, cpus = [], []
    for _ in range(repeat):
        c0, t0 = time.process_time(), time.perf_counter()
        res = solve(p, rpy)
        walls.append(time.perf_counter() - t0)
        cpus.append(time.process_time() - c0)
    j = int(np.argmin(walls))
    ok = np.flatnonzero(np.asarray(res.feasible))
    R = rotation_from_rpy(rpy[ok])
    W = ck.wrench_matrix(robot, p[ok], R)
    w = np.broadcast_to(external_wrench(robot, R), W.shape[:2])
    lo, hi = robot.tension_limits[:, 0], robot.tension_limits[:, 1]
    tau = np.asarray(res.tensions)[ok]
    kkt = max((certificate(W[i], w[i], lo, hi, tau[i]) for i in range(len(ok))), default=0.0)
    row.update(N=N, wall=walls[j], cpu=cpus[j], ok=len(ok) / N, kkt=kkt, m=robot.n_cables)
    out[name] = row
print(json.dumps(out))
"""

# One script, run both in this process and (for the baseline) by another cablekit.
TIMER = r"""
import json, sys, time
import numpy as np
import cablekit as ck

def best(fn, repeat):
    fn()
    times, cpu = [], []
    for _ in range(repeat):
        c0 = time.process_time()
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
    k = int(np.argmin(times))
    return times[k], cpu[k]

def run(robots, sizes, methods, repeat, root):
    out = {}
    for name, path in robots.items():
        robot = ck.load_robot(f"{root}/{path}")
        rng = np.random.default_rng(2026)
        b = robot.workspace_bounds
        for method in methods:
            N = sizes[name][method]
            if N == 0:
                continue
            p = rng.uniform(b[:, 0], b[:, 1], (N, 3))
            rpy = rng.uniform(-0.2, 0.2, (N, 3))
            try:
                res = ck.solve_tensions(robot, p[:2], rpy=rpy[:2], method=method, backend="numba")
            except Exception as exc:  # the baseline may not have this method
                out[f"{name}/{method}"] = {"error": str(exc).splitlines()[0]}
                continue
            fn = lambda: ck.solve_tensions(robot, p, rpy=rpy, method=method, backend="numba")
            wall, cpu = best(fn, repeat)
            feas = float(ck.solve_tensions(robot, p, rpy=rpy, method=method).feasible.mean())
            out[f"{name}/{method}"] = {"N": N, "wall": wall, "cpu": cpu, "feasible": feas}
    return out
"""


def _trees(trees, N, repeat):
    """The TREE run on each source tree, one after another, each on an empty Numba cache."""
    out = {}
    arg = json.dumps([TREE_ROBOTS, N, repeat, str(ROOT)])
    for tree in trees:
        with tempfile.TemporaryDirectory() as cache:
            env = dict(os.environ, PYTHONPATH=str(tree), NUMBA_CACHE_DIR=cache)
            res = subprocess.run(
                [sys.executable, "-c", TREE, arg],
                env=env,
                capture_output=True,
                text=True,
                check=True,
            )
        out[str(tree)] = json.loads(res.stdout.strip().splitlines()[-1])
    return out


def _tree_table(trees, N, repeat) -> None:
    import numba

    load0 = os.getloadavg()
    res = _trees(trees, N, repeat)
    load1 = os.getloadavg()
    print(
        f"{platform.processor() or platform.machine()}, {os.cpu_count()} CPUs, Numba "
        f"{numba.__version__}, numba threads {numba.get_num_threads()}, best of {repeat}"
    )
    print(
        f"load average (1, 5, 15 min): before {load0[0]:.2f} {load0[1]:.2f} {load0[2]:.2f}, "
        f"after {load1[0]:.2f} {load1[1]:.2f} {load1[2]:.2f}"
    )
    print()
    print(
        "| tree | robot | poses | us/pose (wall) | us/pose (CPU) | OK | KKT max "
        "| first compile (CPU s) |"
    )
    print("|---|---|---|---|---|---|---|---|")
    for tree, rows in res.items():
        for name, r in rows.items():
            comp = "" if r["compile"] is None else f"{r['compile']:.1f}"
            print(
                f"| {tree} | {name} (m = {r['m']}) | {r['N']} | {r['wall'] / r['N'] * 1e6:.2f} "
                f"| {r['cpu'] / r['N'] * 1e6:.2f} | {r['ok']:.3f} | {r['kkt']:.1e} | {comp} |"
            )


def _namespace():
    ns: dict = {}
    exec(TIMER, ns)  # noqa: S102 - the timing code shared with the baseline subprocess
    return ns


def _baseline(rev, robots, sizes, methods, repeat):
    """The TIMER run on the code of git revision rev, in a subprocess."""
    with tempfile.TemporaryDirectory() as tmp:
        arch = Path(tmp) / "src.tar"
        subprocess.run(["git", "-C", str(ROOT), "archive", "-o", str(arch), rev, "src"], check=True)
        with tarfile.open(arch) as tf:
            tf.extractall(tmp, filter="data")
        call = f"run({robots!r}, {sizes!r}, {methods!r}, {repeat}, {str(ROOT)!r})"
        code = TIMER + f"\nprint(json.dumps({call}))"
        env = dict(os.environ, PYTHONPATH=str(Path(tmp) / "src"))
        res = subprocess.run(
            [sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True
        )
        return json.loads(res.stdout.strip().splitlines()[-1])


def _qp_run(W, w, lo, hi, act, chain, chunk, tau, lam, mu, st):
    from cablekit.kernels.qp import min_norm_batch

    act[:] = 0
    min_norm_batch(W, w, lo, hi, act, chain, chunk, tau, lam, mu, st)


def _kernel_rows(robots, N, repeat, quick):
    import cablekit as ck
    from cablekit.kernels.lp import KIND_CODES, lp_batch
    from cablekit.spatial import rotation_from_rpy
    from cablekit.statics import external_wrench

    ns = _namespace()
    rows = []
    for name, path in robots.items():
        robot = ck.load_robot(ROOT / path)
        rng = np.random.default_rng(7)
        b = robot.workspace_bounds
        p = rng.uniform(b[:, 0], b[:, 1], (N, 3))
        rpy = rng.uniform(-0.2, 0.2, (N, 3))
        # A path for the warm start: a slow sweep through the box.
        s = np.linspace(0, 1, N)[:, None]
        path_p = b[:, 0] + (b[:, 1] - b[:, 0]) * (0.5 + 0.4 * np.sin(2 * np.pi * s * [1, 2, 3]))
        for label, pp, rr in (
            ("random", p, rpy),
            ("path", path_p, 0.1 * np.sin(6 * s) * [1, 1, 1]),
        ):
            R = rotation_from_rpy(rr)
            W = np.ascontiguousarray(ck.wrench_matrix(robot, pp, R))
            w = np.ascontiguousarray(np.broadcast_to(external_wrench(robot, R), W.shape[:2]))
            lo = robot.tension_limits[:, 0].copy()
            hi = robot.tension_limits[:, 1].copy()
            n, m = W.shape[1:]
            tau, lam, mu = np.empty((N, m)), np.empty((N, n)), np.empty((N, m))
            st = np.empty(N, dtype=np.int8)
            act = np.zeros((N, m), dtype=np.int8)
            chunk = max(1, min(1024, N // 16))
            for chain in (False, True):
                if label == "random" and chain:
                    continue
                fn = partial(_qp_run, W, w, lo, hi, act, chain, chunk, tau, lam, mu, st)
                wall, cpu = ns["best"](fn, repeat)
                tag = "warm-started along the path" if chain else f"cold, {label} poses"
                rows.append((f"{name} qp kernel, {tag}", N, wall, cpu, float((st == 0).mean())))
            if label == "path":
                continue
            for kind, code in KIND_CODES.items():
                Nk = N if not quick else N // 2
                fn = partial(lp_batch, code, W[:Nk], w[:Nk], lo, hi, chunk, tau[:Nk], st[:Nk])
                wall, cpu = ns["best"](fn, repeat)
                rows.append((f"{name} {kind} kernel", Nk, wall, cpu, float((st[:Nk] == 0).mean())))
    return rows


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="small batches, one repeat")
    ap.add_argument("--baseline", metavar="REV", help="also time the code of git revision REV")
    ap.add_argument(
        "--src",
        action="append",
        type=Path,
        default=[],
        help="another src/ tree: compare the trees (module docstring)",
    )
    args = ap.parse_args(argv)
    if args.src:
        repeat = 1 if args.quick else 3
        _tree_table([ROOT / "src", *args.src], 2_000 if args.quick else 20_000, repeat)
        return 0
    import numba

    import cablekit as ck

    repeat = 1 if args.quick else 3
    big = 2_000 if args.quick else 20_000
    methods = ["qp", "closed-form"]
    sizes = {
        "spatial-8": {"qp": big, "closed-form": big},
        "spatial-16": {"qp": big, "closed-form": big},
    }
    methods_new = methods + ["min-1-norm", "min-inf-norm", "max-margin"]
    sizes_new = {k: dict(v, **{m: big for m in methods_new[2:]}) for k, v in sizes.items()}
    load0 = os.getloadavg()
    ns = _namespace()
    try:
        current = ns["run"](ROBOTS, sizes_new, methods_new, repeat, str(ROOT))
    except Exception as exc:  # noqa: BLE001 - a tree without the new methods
        current = {"error": str(exc)}
    base = {}
    if args.baseline:
        # The old QP falls back to SLSQP (~5 ms per pose) beyond 20,000 active sets.
        bsizes = {
            "spatial-8": {"qp": big, "closed-form": big},
            "spatial-16": {"qp": 200 if not args.quick else 50, "closed-form": big},
        }
        base = _baseline(args.baseline, ROBOTS, bsizes, methods, repeat)
    kernels = _kernel_rows(ROBOTS, big, repeat, args.quick)
    load1 = os.getloadavg()
    print(
        f"cablekit {ck.__version__}, {platform.processor() or platform.machine()}, "
        f"{os.cpu_count()} CPUs, numba threads {numba.get_num_threads()}, best of {repeat}"
    )
    print(f"load average before {load0[0]:.2f} {load0[1]:.2f}, after {load1[0]:.2f} {load1[1]:.2f}")
    print(
        f"{'solve_tensions (end to end)':<52} {'code':>9} {'poses':>7} {'us/pose':>9} "
        f"{'poses/s':>10} {'cpu us':>8} {'feasible':>8}"
    )
    print("-" * 110)

    def line(label, code, r):
        if "error" in r:
            print(f"{label:<52} {code:>9}   ({r['error'][:40]})")
            return
        us = r["wall"] / r["N"] * 1e6
        print(
            f"{label:<52} {code:>9} {r['N']:>7} {us:>9.2f} {r['N'] / r['wall']:>10.4g} "
            f"{r['cpu'] / r['N'] * 1e6:>8.2f} {r['feasible']:>8.3f}"
        )

    for key in [f"{r}/{m}" for r in ROBOTS for m in methods_new]:
        if key in base:
            line(key, args.baseline[:9], base[key])
        if key in current:
            line(key, "this tree", current[key])
    print()
    print(
        f"{'compiled kernels (W precomputed)':<62} {'poses':>7} {'us/pose':>9} "
        f"{'poses/s':>10} {'cpu us':>8} {'ok':>6}"
    )
    print("-" * 110)
    for label, N, wall, cpu, ok in kernels:
        print(
            f"{label:<62} {N:>7} {wall / N * 1e6:>9.2f} {N / wall:>10.4g} "
            f"{cpu / N * 1e6:>8.2f} {ok:>6.3f}"
        )
    for r in ROBOTS:
        k = f"{r}/qp"
        if k in base and k in current and "wall" in base[k] and "wall" in current[k]:
            ratio = (base[k]["wall"] / base[k]["N"]) / (current[k]["wall"] / current[k]["N"])
            print(f"{r}: qp end to end {ratio:.1f}x faster than {args.baseline}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
