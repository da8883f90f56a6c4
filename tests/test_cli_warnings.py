"""Runs that succeed print no warnings: the main commands on the built-in robots and the
examples, with every warning shown (``simplefilter('always')``), leave stderr free of
``Warning`` lines; a workspace store opens in xarray without a warning (its metadata is
consolidated on finish)."""

from __future__ import annotations

import warnings

import pytest

from cablekit.cli import main
from cablekit.model.io import builtin_names
from conftest import EXAMPLES

ROBOTS = [*builtin_names(), *sorted(str(p) for p in (EXAMPLES / "robots").glob("*.yaml"))]


def _run_clean(capsys, *argv):
    """Run the CLI; return stdout, after checking exit 0 and no warning of any kind."""
    capsys.readouterr()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    assert code == 0, f"{argv}: exit {code}: {err}"
    shown = [f"{w.category.__name__}: {w.message} ({w.filename}:{w.lineno})" for w in caught]
    assert not shown, f"{argv} warned:\n" + "\n".join(shown)
    assert "Warning" not in err, f"{argv}: {err}"
    return out


def _home(robot: str) -> list[str]:
    from cablekit import load_robot

    return [str(x) for x in load_robot(robot).home_position]


@pytest.mark.slow
@pytest.mark.parametrize("robot", ROBOTS)
def test_core_commands_do_not_warn(capsys, robot):
    from cablekit import inverse_kinematics, load_robot

    r = load_robot(robot)
    _run_clean(capsys, "validate", robot)
    _run_clean(capsys, "ik", robot, "--position", *_home(robot))
    _run_clean(capsys, "ik", robot, "--position", *_home(robot), "--json")
    _run_clean(capsys, "statics", robot, "--position", *_home(robot))
    _run_clean(capsys, "statics", robot, "--position", *_home(robot), "--json")
    th = inverse_kinematics(r, r.home_position).motor_angles + 0.01
    _run_clean(capsys, "fk", robot, "--motor-angles", *[str(v) for v in th])


@pytest.mark.slow
@pytest.mark.parametrize("robot", ROBOTS)
def test_workspace_does_not_warn(capsys, tmp_path, robot):
    from cablekit import load_robot

    pytest.importorskip("matplotlib")
    _run_clean(capsys, "workspace", robot, "--step", "0.3", "--figures", tmp_path / "fig")
    assert sorted(p.name for p in (tmp_path / "fig").iterdir())
    # Interference bit masks hold at most 64 branch pairs (not the 120 of 16 cables); the
    # check tests straight segments, so a robot whose file says sag is asked for straight
    # cables there (the grid above ran under the file's model).
    r = load_robot(robot)
    check = ["--interference"] if r.n_cables <= 11 else []
    if check and r.cable_model == "catenary":
        check += ["--cable-model", "straight"]
    _run_clean(capsys, "workspace", robot, "--step", "0.3", "--json", *check)


@pytest.mark.slow
def test_compare_trajectory_simulate_view_do_not_warn(capsys, tmp_path):
    pytest.importorskip("matplotlib")
    _run_clean(
        capsys, "workspace", "compare", "cdsmg-a", "cdsmg-b", "--step", "0.3",
        "--figures", tmp_path / "cmp",
    )  # fmt: skip
    _run_clean(capsys, "trajectory", "cdsmg-b", "--reference", "--rate", "20")
    _run_clean(
        capsys, "trajectory", "cdsmg-b", "--reference", "--rate", "20", "--out", tmp_path / "tr"
    )
    log = next((tmp_path / "tr").glob("trajectory.*"))
    _run_clean(capsys, "reconstruct", "cdsmg-b", log, "--json")
    _run_clean(capsys, "simulate", "cdsmg-b", "--reference", "--duration", "0.05")
    _run_clean(capsys, "view", "cdsmg-b", "--reference", "--out", tmp_path / "view.html")


def test_workspace_store_opens_in_xarray_without_warning(capsys, tmp_path):
    from cablekit import load_robot

    xr = pytest.importorskip("xarray")
    pytest.importorskip("zarr")
    store = tmp_path / "ws.zarr"
    _run_clean(capsys, "workspace", "cdsmg-b", "--step", "0.3", "--out", store)
    # And a result saved from Python.
    from cablekit.workspace import evaluate_workspace

    saved = evaluate_workspace(load_robot("cdsmg-a"), step=0.4).save(tmp_path / "a.zarr")
    for path in (store, saved):
        _opens_quietly(xr, path)


def _opens_quietly(xr, store):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        ds = xr.open_zarr(store)
        assert "mask" in ds
        ds.close()
    assert not [str(w.message) for w in caught]
