"""Which kernels a CLI command compiles on its first run, and for how long.

Runs one ``cablekit`` command in this process with ``NUMBA_CACHE_DIR`` set to an empty
folder and Numba's event API listening to ``numba:compile``: each compiled dispatcher is
listed with its number of specialisations (signatures), its inclusive compile time (its
callees' compiles included) and its own time (without the compiles of other dispatchers
nested in it), largest own time first; with ``--sigs`` also each signature.

    python benchmarks/profile_compile.py workspace examples/robots/ipanema-8-pulleys.yaml --quiet
    python benchmarks/profile_compile.py --top 15 --sigs trajectory cdsmg-b --reference --json

Prints the machine's load before and after: the times are CPU-bound and single-threaded,
so they stretch with the load.
"""

from __future__ import annotations

import os
import sys
import tempfile
import time
from collections import defaultdict


def main() -> None:
    argv = sys.argv[1:]
    top, sigs = 25, False
    while argv and argv[0].startswith("--"):
        if argv[0] == "--top":
            top = int(argv[1])
            argv = argv[2:]
        elif argv[0] == "--sigs":
            sigs = True
            argv = argv[1:]
        else:
            break
    cache = tempfile.mkdtemp(prefix="numba-cache-")
    os.environ["NUMBA_CACHE_DIR"] = cache
    from numba.core import event

    stack: list[list] = []
    own: dict[str, float] = defaultdict(float)
    incl: dict[str, float] = defaultdict(float)
    signatures: dict[str, list] = defaultdict(list)

    def name_of(ev) -> str:
        d = ev.data["dispatcher"]
        return f"{d.py_func.__module__}.{d.py_func.__qualname__}"

    class Listener(event.Listener):
        def on_start(self, ev):
            stack.append([name_of(ev), time.process_time(), 0.0])

        def on_end(self, ev):
            name, t0, nested = stack.pop()
            dt = time.process_time() - t0
            incl[name] += dt
            own[name] += dt - nested
            if stack:
                stack[-1][2] += dt
            signatures[name].append(str(ev.data.get("args")))

    load0 = os.getloadavg()
    event.register("numba:compile", Listener())
    from cablekit.cli import main as cli

    c0 = time.process_time()
    cli(argv)
    total = time.process_time() - c0
    load1 = os.getloadavg()
    compiled = sum(own.values())
    print(f"command: cablekit {' '.join(argv)}", file=sys.stderr)
    print(
        f"load average (1 min): before {load0[0]:.2f}, after {load1[0]:.2f}; CPU {total:.1f} s, "
        f"of which compiling {compiled:.1f} s in {len(own)} dispatchers",
        file=sys.stderr,
    )
    print("| dispatcher | signatures | own CPU (s) | inclusive (s) |", file=sys.stderr)
    print("|---|---|---|---|", file=sys.stderr)
    for name in sorted(own, key=own.get, reverse=True)[:top]:
        print(
            f"| {name} | {len(signatures[name])} | {own[name]:.2f} | {incl[name]:.2f} |",
            file=sys.stderr,
        )
        if sigs:
            for s in signatures[name]:
                print(f"|   {s[:300]} | | | |", file=sys.stderr)


if __name__ == "__main__":
    main()
