"""The CLI's human output: tables with cable and motor names and units, never a NumPy repr;
no ``nan vs limit nan``; flags shown as flags in the help; ``cablekit`` alone prints the help;
``workspace ROBOT --figures DIR``; figures that span the data, not the limits."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest

from cablekit.cli import _command, main
from conftest import EXAMPLES

PLANAR3 = str(EXAMPLES / "robots" / "planar-point-3.yaml")
NUMPY_REPR = re.compile(r"array\(|\[\s*-?\d+\.\d*(e[+-]?\d+)?\s+-?\d")


def run(capsys, *argv):
    capsys.readouterr()
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def test_bare_cablekit_prints_the_help_and_succeeds(capsys):
    code, out, _ = run(capsys)
    assert code == 0
    assert "Usage: cablekit" in out and "workspace" in out and "statics" in out


def _commands(cmd, prefix=()):
    yield prefix
    for name, sub in getattr(cmd, "commands", {}).items():
        yield from _commands(sub, (*prefix, name))


@pytest.mark.parametrize("path", list(_commands(_command())), ids=" ".join)
def test_flags_are_shown_as_typed(capsys, path):
    code, out, _ = run(capsys, *path, "--help")
    assert code == 0
    assert "<bool>" not in out
    if "--json" in out:
        # `--json` alone on its line, as it is typed: no value after it.
        line = next(ln for ln in out.splitlines() if "--json" in ln)
        assert re.search(r"--json\s{2,}\S", line), line


def test_ik_table_names_cables_drums_motors_with_units(capsys):
    code, out, _ = run(capsys, "ik", PLANAR3, "--position", "0.1", "0.2", "0")
    assert code == 0
    for word in ("left", "right", "bottom", "branch length (m)", "paid-out length (m)"):
        assert word in out
    assert "angle (rad)" in out and "reachability residual" in out and " m" in out
    assert not NUMPY_REPR.search(out), out
    # The numbers are the geometry's: |A_i - P| for the cable named `left`.
    left = next(ln for ln in out.splitlines() if ln.startswith("left"))
    expected = np.hypot(-1.0 - 0.1, 1.0 - 0.2)
    assert float(left.split()[2]) == pytest.approx(expected, rel=1e-5)


def test_fk_prints_the_pose_with_units(capsys):
    code, out, _ = run(capsys, "fk", "cdsmg-b", "--motor-angles", "1", "-2", "3", "-4")
    assert code == 0
    assert re.search(r"^x\s+-?\d.* m\s*$", out, re.M)
    assert re.search(r"^alpha\s+-?\d.* rad\s*$", out, re.M)
    assert "residual" in out and "status" in out
    assert not NUMPY_REPR.search(out)


def test_statics_table_with_limits_and_violations_in_words(capsys, cdsmg_b):
    code, out, _ = run(capsys, "statics", "cdsmg-b", "--position", "1.8", "1.5", "0.4")
    assert code == 0
    assert "tension (N)" in out and "min (N)" in out and "torque (N m)" in out
    for name in cdsmg_b.cable_names + cdsmg_b.motor_names:
        assert re.search(rf"^{re.escape(name)}\s", out, re.M), name
    viol = [ln for ln in out.splitlines() if ln.startswith("violated:")]
    assert viol and all(re.search(r"-?\d[\d.e+-]* N vs limit \d", ln) for ln in viol)
    # The same violations as the JSON output, one line each.
    _, js, _ = run(capsys, "statics", "cdsmg-b", "--position", "1.8", "1.5", "0.4", "--json")
    assert len(json.loads(js)["violations"]) == len(viol)
    assert not NUMPY_REPR.search(out) and "nan" not in out


def test_statics_of_an_overflowing_load_prints_no_nan(capsys):
    code, out, _ = run(
        capsys, "statics", "cdsmg-b", "--position", "0", "0", "1.2", "--gamma", "1e308"
    )
    assert code == 0
    assert "non-finite" in out
    assert "nan" not in out.lower().replace("n/a", "") and "inf" not in out.lower()


def test_trajectory_violation_without_numbers_prints_none():
    from cablekit.cli.trajectory import violation_text

    eq = {"quantity": "equilibrium", "name": "", "first_time": 2.5, "count": 4,
          "value": float("nan"), "limit": float("nan")}  # fmt: skip
    assert violation_text(eq) == "equilibrium from t = 2.5 s (4 samples)"
    speed = {"quantity": "cable_speed", "name": "3", "first_time": 1.0, "count": 2,
             "value": 6.1, "limit": 5.9}  # fmt: skip
    assert violation_text(speed).endswith("worst 6.1 m/s vs limit 5.9 m/s")


def test_workspace_figures_for_one_robot(capsys, tmp_path):
    pytest.importorskip("matplotlib")
    pytest.importorskip("skimage")
    fig = tmp_path / "fig"
    code, out, _ = run(capsys, "workspace", "cdsmg-b", "--step", "0.3", "--figures", fig, "--json")
    assert code == 0
    data = json.loads(out)
    names = sorted(p.name for p in fig.iterdir())
    assert names == ["cablekit-output.json", "wfw-3d-full.png", "wfw-slices-full.png"]
    manifest = json.loads((fig / "cablekit-output.json").read_text())
    assert manifest["cablekit_output"] == "workspace-figures" and manifest["complete"] is True
    assert sorted(data["figures"]) == sorted(str(fig / n) for n in names[1:])
    assert data["volume_m3"] > 0 and data["message"].startswith("cdsmg-b:")


def test_workspace_figures_go_through_the_output_check(capsys, tmp_path):
    pytest.importorskip("matplotlib")
    pytest.importorskip("skimage")
    notes = tmp_path / "notes"
    notes.mkdir()
    (notes / "mine.txt").write_text("my notes")
    # A folder cablekit did not write is refused before anything is computed.
    code, out, err = run(capsys, "workspace", "cdsmg-b", "--figures", notes, "--force")
    assert code == 1 and out == ""
    assert err.startswith("error: --figures:") and len(err.strip().splitlines()) == 1
    assert sorted(p.name for p in notes.iterdir()) == ["mine.txt"]
    # Figures written earlier are replaced only with --force.
    fig = tmp_path / "fig"
    assert run(capsys, "workspace", "cdsmg-b", "--step", "0.3", "--figures", fig)[0] == 0
    code, _, err = run(capsys, "workspace", "cdsmg-b", "--step", "0.3", "--figures", fig)
    assert code == 1 and "written earlier" in err and "--force" in err
    assert run(capsys, "workspace", "cdsmg-b", "--step", "0.3", "--figures", fig, "--force")[0] == 0
    # The same --force replaces a NetCDF file written earlier (no store is involved).
    nc = tmp_path / "w.nc"
    assert run(capsys, "workspace", "cdsmg-b", "--step", "0.3", "--out", nc)[0] == 0
    assert run(capsys, "workspace", "cdsmg-b", "--step", "0.3", "--out", nc)[0] == 1
    assert run(capsys, "workspace", "cdsmg-b", "--step", "0.3", "--out", nc, "--force")[0] == 0


def test_boundary_figure_spans_the_workspace_not_the_grid(cdsmg_b):
    pytest.importorskip("matplotlib")
    pytest.importorskip("skimage")
    from cablekit.workspace import evaluate_workspace
    from cablekit.workspace.compare import boundary_figure

    # A grid box twice as wide as the workspace in x.
    res = evaluate_workspace(cdsmg_b, bounds=[[-2, 2], [-1.5, 1.5], [0.3, 2.6]], step=0.2)
    bb = res.bounding_box
    ax = boundary_figure({("cdsmg-b", res.model): res}, ["cdsmg-b"], res.model).axes[0]
    for lim, (lo, hi) in zip((ax.get_xlim(), ax.get_ylim(), ax.get_zlim()), bb, strict=True):
        assert lim[0] == pytest.approx(lo - 0.2) and lim[1] == pytest.approx(hi + 0.2)
    assert bb[0][1] - bb[0][0] < 2.0  # narrower than the 4 m grid


def test_trajectory_tension_axis_spans_the_tensions(cdsmg_b):
    pytest.importorskip("matplotlib")
    from cablekit.trajectory import joint_space_profile, reference_trajectory
    from cablekit.trajectory.plot import plot_profile

    prof = joint_space_profile(cdsmg_b, reference_trajectory(), rate=20.0)
    ax = plot_profile(prof)["tensions"].axes[0]
    lo, hi = ax.get_ylim()
    t = prof.tensions
    assert lo <= t.min() and hi >= t.max()
    # The 150 N upper limit is far above the tensions: the axis does not stretch to it.
    assert hi < 150.0 and t.max() < 100.0
