"""Library calls that start worker processes work from a plain script (no main guard)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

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


def test_monte_carlo_with_workers_from_a_plain_script(tmp_path):
    script = tmp_path / "plain.py"
    script.write_text(SCRIPT, encoding="utf-8")
    env = dict(
        os.environ,
        PYTHONPATH=os.pathsep.join([str(ROOT / "src"), os.environ.get("PYTHONPATH", "")]),
    )
    res = subprocess.run(
        [sys.executable, str(script)],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert res.returncode == 0, res.stderr[-2000:]
    # The workers did not run the script again.
    assert res.stdout.count("top level ran") == 1, res.stdout
    assert "samples 2" in res.stdout
