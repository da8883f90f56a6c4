"""First-run times of the CLI commands: kernels compiled into an empty Numba cache.

Each command runs in a fresh process with ``NUMBA_CACHE_DIR`` set to an empty folder (the
first run of a new installation), then again with that cache filled (every later run); the
difference is the compile time. ``--together`` also runs the commands one after another on
one empty cache, as a new user does (later commands reuse the kernels earlier ones compiled).
``--steady N`` times the commands at their documented sizes on a filled cache, best of N
runs (the full reference trajectory at 1 kHz, and its whole 70-s simulation): what every
later run costs.

    python benchmarks/bench_first_run.py                 # this source tree
    python benchmarks/bench_first_run.py --src OLD/src   # and another tree, same run
    python benchmarks/bench_first_run.py --only trajectory --only simulate --together --steady 3
    python benchmarks/bench_first_run.py --only trajectory --only simulate --kernels

``--kernels`` (instead of the first runs' table) runs the commands one after another on one
empty cache under a listener of Numba's ``numba:compile`` events and lists the kernels each
compiles, with the CPU time of each compilation less that of the kernels it compiled inside
it (a kernel's own share).

Prints a table with the machine, its load before and after, and the Numba version. The
machine is often shared: compare trees only within one run of this script. Beside the wall
time, the table gives each run's CPU time (user + system of the child process): compilation
runs on one thread, so on a loaded machine the CPU time is close to the wall time the same
run takes on an idle one.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parents[1]

COMMANDS = {
    "workspace": ["workspace", "cdsmg-b", "--quiet", "--json"],
    # Catenary cables (the robot file's statics.cable_model): the QP and LP batch solvers.
    "workspace-catenary": [
        "workspace",
        str(HERE / "examples" / "robots" / "ipanema-8-pulleys.yaml"),
        "--quiet",
        "--json",
    ],
    "trajectory": ["trajectory", "cdsmg-b", "--reference", "--json"],
    "simulate": ["simulate", "cdsmg-b", "--reference", "--duration", "2", "--json"],
    "reproduce --quick": ["reproduce", "--quick", "--no-progress", "--out", "{tmp}/rep"],
}

STEADY = {
    "trajectory": COMMANDS["trajectory"],
    "simulate, 70 s": ["simulate", "cdsmg-b", "--reference", "--json"],
}
"""Commands at their documented sizes for ``--steady``."""


_PROFILE = """
import json, os, sys, time
from numba.core import event
stack, own = [], {}
class Listener(event.Listener):
    def on_start(self, ev):
        stack.append([time.process_time(), 0.0])
    def on_end(self, ev):
        t0, inner = stack.pop()
        dt = time.process_time() - t0
        if stack:
            stack[-1][1] += dt
        f = ev.data["dispatcher"].py_func
        name = f.__module__ + "." + f.__qualname__
        own[name] = own.get(name, 0.0) + dt - inner
event.register("numba:compile", Listener())
from cablekit.cli import run
sys.argv = ["cablekit", *sys.argv[1:]]
try:
    run()
except SystemExit:
    pass
with open(os.environ["BENCH_KERNELS_OUT"], "w") as fh:
    json.dump(own, fh)
"""
"""A command run with each kernel's own compile CPU time written to $BENCH_KERNELS_OUT."""


def kernels(src: Path, names, top: int = 8) -> list[tuple]:
    """Rows (command, kernel, own compile CPU s) of the commands one after another on one
    empty cache, the ``top`` largest per command."""
    rows = []
    with tempfile.TemporaryDirectory() as d:
        d = Path(d)
        cache = d / "numba-cache"
        cache.mkdir()
        for i, name in enumerate(names):
            out = d / f"k{i}.json"
            env = dict(
                os.environ, NUMBA_CACHE_DIR=str(cache), PYTHONPATH=str(src),
                BENCH_KERNELS_OUT=str(out),
            )  # fmt: skip
            args = [a.replace("{tmp}", str(d / f"o{i}")) for a in COMMANDS[name]]
            subprocess.run(
                [sys.executable, "-c", _PROFILE, *args], env=env,
                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, check=False,
            )  # fmt: skip
            own = json.loads(out.read_text()) if out.exists() else {}
            rows.append((name, "(all)", sum(own.values())))
            for k, v in sorted(own.items(), key=lambda kv: -kv[1])[:top]:
                rows.append((name, k, v))
    return rows


def _machine() -> str:
    model = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return f"{model}, {os.cpu_count()} cores, {platform.system()} {platform.release()}"


def _cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def _run(src: Path, argv, cache: Path, tmp: Path) -> tuple[float, float]:
    """Wall and CPU time (s) of one command in a fresh process."""
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache), PYTHONPATH=str(src))
    args = [a.replace("{tmp}", str(tmp)) for a in argv]
    c0 = _cpu()
    t0 = time.perf_counter()
    r = subprocess.run(
        [sys.executable, "-m", "cablekit", *args],
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )
    dt = time.perf_counter() - t0
    if r.returncode not in (0, 1):
        raise SystemExit(f"{' '.join(args)} failed ({r.returncode}):\n{r.stderr}")
    return dt, _cpu() - c0


def measure(src: Path, names, together: bool) -> list[tuple]:
    """Rows (command, first, cached) with (wall, CPU) seconds each."""
    rows = []
    for name in names:
        with tempfile.TemporaryDirectory() as d:
            d = Path(d)
            cache = d / "numba-cache"
            cache.mkdir()
            first = _run(src, COMMANDS[name], cache, d / "a")
            warm = _run(src, COMMANDS[name], cache, d / "b")
            rows.append((name, first, warm))
    if together:
        with tempfile.TemporaryDirectory() as d:
            d = Path(d)
            cache = d / "numba-cache"
            cache.mkdir()
            firsts = [_run(src, COMMANDS[n], cache, d / f"a{i}") for i, n in enumerate(names)]
            warms = [_run(src, COMMANDS[n], cache, d / f"b{i}") for i, n in enumerate(names)]
            rows.append(("all, one after another", _sum(firsts), _sum(warms)))
    return rows


def steady(src: Path, repeat: int) -> list[tuple]:
    """Rows (command, best wall, its CPU) of :data:`STEADY` on a filled cache."""
    rows = []
    with tempfile.TemporaryDirectory() as d:
        d = Path(d)
        cache = d / "numba-cache"
        cache.mkdir()
        for name, argv in STEADY.items():
            _run(src, argv, cache, d / "fill")  # compiles into the cache
            runs = [_run(src, argv, cache, d / f"r{i}") for i in range(repeat)]
            rows.append((name, min(runs)))
    return rows


def _sum(pairs):
    return sum(p[0] for p in pairs), sum(p[1] for p in pairs)


def _first_table(results) -> None:
    print()
    head = "| tree | command | first run (s) | cached (s) | compile (s) | CPU: first, cached, compile (s) |"  # noqa: E501
    print(head)
    print("|---|---|---|---|---|---|")
    for tree, rows in results.items():
        for name, (fw, fc), (ww, wc) in rows:
            print(
                f"| {tree} | `{name}` | {fw:.1f} | {ww:.1f} | {fw - ww:.1f} "
                f"| {fc:.1f}, {wc:.1f}, {fc - wc:.1f} |"
            )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--src", action="append", type=Path, default=[], help="Another src/ tree.")
    ap.add_argument("--only", action="append", choices=sorted(COMMANDS), help="Some commands.")
    ap.add_argument("--together", action="store_true", help="Also all on one empty cache.")
    ap.add_argument("--steady", type=int, default=0, metavar="N", help="Cached runs, best of N.")
    ap.add_argument("--kernels", action="store_true", help="Each kernel's own compile time.")
    opts = ap.parse_args()
    names = opts.only or list(COMMANDS)
    trees = [HERE / "src", *opts.src]
    import numba

    load0 = os.getloadavg()
    first = not opts.kernels  # --kernels: its table instead of the first runs'
    results = {str(t): measure(t, names, opts.together) for t in trees} if first else {}
    steadies = {str(t): steady(t, opts.steady) for t in trees} if opts.steady > 0 else {}
    per_kernel = {str(t): kernels(t, names) for t in trees} if opts.kernels else {}
    load1 = os.getloadavg()
    print(f"machine: {_machine()}; Python {platform.python_version()}, Numba {numba.__version__}")
    print(f"load average (1, 5, 15 min): before {load0[0]:.2f} {load0[1]:.2f} {load0[2]:.2f}, "
          f"after {load1[0]:.2f} {load1[1]:.2f} {load1[2]:.2f}")  # fmt: skip
    if results:
        _first_table(results)
    if steadies:
        print()
        print(f"| tree | command, filled cache (best of {opts.steady}) | wall (s) | CPU (s) |")
        print("|---|---|---|---|")
        for tree, rows in steadies.items():
            for name, (w, c) in rows:
                print(f"| {tree} | `{name}` | {w:.2f} | {c:.2f} |")

    if per_kernel:
        print()
        print("| tree | command (one after another, one cache) | kernel | own compile CPU (s) |")
        print("|---|---|---|---|")
        for tree, rows in per_kernel.items():
            for name, kernel, c in rows:
                print(f"| {tree} | `{name}` | `{kernel}` | {c:.2f} |")


if __name__ == "__main__":
    main()
