"""Library calls that start worker processes work from a plain script (no main guard)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

SCRIPT = """
print("top level ran")
import cablekit as ck
from cablekit.simulation import DEFAULT_ERRORS, monte_carlo
from cablekit.trajectory import reference_trajectory

robot = ck.load_robot("cdsmg-b")
mc = monte_carlo(robot, reference_trajectory(segment_duration=0.2), DEFAULT_ERRORS, 2,
                 seed=0, workers=2, duration=0.2)
print("samples", len(mc.summaries))
"""


DESIGN = """
print("top level ran")
import cablekit as ck
from cablekit.design import optimize_design

res = optimize_design(ck.load_robot("cdsmg-b"), objectives=["volume"], trials=2, workers=2,
                      out="study", step=0.4)
print("design", res.status)
"""

DASK = """
print("top level ran")
import cablekit as ck
from cablekit.workspace import DaskExecutor, evaluate_workspace

ws = evaluate_workspace(ck.load_robot("cdsmg-b"), step=0.4, progress=False,
                        executor=DaskExecutor(scheduler="local:2"))
print("points", ws.mask.size)
"""


@pytest.mark.slow
@pytest.mark.parametrize(
    ("script", "printed"),
    [
        (SCRIPT, "samples 2"),
        pytest.param(
            DESIGN,
            "design ok",
            marks=pytest.mark.xfail(
                strict=True,
                reason="the design workers still run a plain script again and stop at once",
            ),
        ),
        (DASK, "points "),
    ],
    ids=["monte-carlo", "design-workers", "dask-local-cluster"],
)
def test_worker_processes_from_a_plain_script(tmp_path, script, printed):
    if script is DASK:
        pytest.importorskip("dask.distributed")
    if script is DESIGN:
        pytest.importorskip("optuna")
    path = tmp_path / "plain.py"
    path.write_text(script, encoding="utf-8")
    env = dict(
        os.environ,
        PYTHONPATH=os.pathsep.join([str(ROOT / "src"), os.environ.get("PYTHONPATH", "")]),
    )
    res = subprocess.run(
        [sys.executable, str(path)],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert res.returncode == 0, res.stderr[-2000:]
    # The workers did not run the script again.
    assert res.stdout.count("top level ran") == 1, res.stdout
    assert printed in res.stdout, res.stdout + res.stderr[-2000:]
    assert "Traceback" not in res.stderr, res.stderr[-2000:]
