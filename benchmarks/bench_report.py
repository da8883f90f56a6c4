"""Time of the 3-D view and of `cablekit reproduce`, printed as tables.

Run:  python benchmarks/bench_report.py [--quick]

Targets: `reproduce` under 300 s with default settings and well under 60 s with --quick on a
2-core machine; a 300-frame view of the 70-s reference trajectory in a few seconds. Each
view row is the best of several repeats after a warm-up (the machine may be shared). With
--quick only the quick study runs.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import cablekit as ck
from cablekit.report import reproduce
from cablekit.trajectory import reference_trajectory
from cablekit.viewer import build_scene, scene_html, trajectory_samples

VIEW_TARGET_S = 5.0
TARGETS_S = {"quick": 60.0, "default": 300.0}


def best(fn, repeats):
    fn()
    t = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        t = min(t, time.perf_counter() - t0)
    return t, out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="only the quick study, one repeat")
    args = ap.parse_args(argv)
    repeats = 1 if args.quick else 3
    print(f"{'view (300 frames, reference trajectory)':<44} {'time s':>8} {'target':>8} {'MB':>7}")
    for name in ("cdsmg-b", "cdsmg-a"):
        robot = ck.load_robot(name)
        t, p, a = trajectory_samples(reference_trajectory(), max_frames=300)
        ts, scene = best(
            lambda r=robot, t=t, p=p, a=a: build_scene(r, p, alpha=a, times=t), repeats
        )
        th, html = best(lambda s=scene: scene_html(s), repeats)
        print(f"{name + ': scene model':<44} {ts:8.3f} {'':>8} {'':>7}")
        print(
            f"{name + ': scene + HTML':<44} {ts + th:8.3f} {VIEW_TARGET_S:8.1f} "
            f"{len(html) / 1e6:7.2f}"
        )
    modes = ("quick",) if args.quick else ("quick", "default")
    for mode in modes:
        with tempfile.TemporaryDirectory() as tmp:
            t0 = time.perf_counter()
            res = reproduce(Path(tmp) / "out", quick=mode == "quick", progress=False)
            total = time.perf_counter() - t0
        print(f"\nreproduce ({mode})")
        print(f"{'stage':<48} {'status':>7} {'time s':>8}")
        for s in res.stages:
            print(f"{s.title:<48} {s.status:>7} {s.seconds:8.2f}")
            if s.error:
                print(f"    {s.error}")
        verdict = "ok" if total < TARGETS_S[mode] else "SLOW"
        print(
            f"{'total (target ' + str(int(TARGETS_S[mode])) + ' s)':<48} {verdict:>7} {total:8.2f}"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
