"""Interrupted writes: nothing half-written looks whole, and the next run cleans up.

Interruptions are made at known steps, never by timing: an exception raised from inside a
write, and a child process that kills itself (SIGKILL) in the middle of writing a file.
"""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest
import scipy.io

from cablekit import OutputPathError
from cablekit.fileio import (
    MANIFEST,
    atomic_path,
    atomic_write,
    output_folder,
    read_manifest,
    remove_stale_temps,
    temp_name,
)
from cablekit.trajectory.export import write_mat

SRC = Path(__file__).resolve().parents[1] / "src"

# A child that writes a reproduction folder with one figure stage; with KILL=1 a second
# stage kills the process while its figure's temporary file is half-written.
REPRODUCE = textwrap.dedent(
    """
    import os, signal, sys
    from pathlib import Path
    from cablekit.fileio import atomic_path
    from cablekit.report import reproduce
    from cablekit.report.figures import new_figure, save_figure
    from cablekit.report.runner import Stage, StageOutput

    def one(ctx):
        fig, ax = new_figure(size=(2, 2))
        ax[0, 0].plot([0, 1])
        return StageOutput(figures=[(save_figure(fig, ctx.out, "one.png"), "One.")])

    def killed(ctx):
        with atomic_path(ctx.out / "figures" / "two.png", suffix=".png") as tmp:
            tmp.write_bytes(b"\\x89PNG half a figure")
            os.kill(os.getpid(), signal.SIGKILL)

    stages = [Stage("one", "One", one)]
    if os.environ.get("KILL"):
        stages.append(Stage("two", "Two", killed))
    reproduce(sys.argv[1], force="--force" in sys.argv, progress=False, stages=tuple(stages))
    """
)

# A child that writes a MAT table; with KILL=1 it dies half-way through savemat.
MAT = textwrap.dedent(
    """
    import os, signal, sys
    from pathlib import Path
    import numpy as np
    import scipy.io
    from cablekit.trajectory.export import write_mat

    if os.environ.get("KILL"):
        def dying(f, *args, **kwargs):
            Path(f).write_bytes(b"MATLAB 5.0 MAT-file" + bytes(4096))
            os.kill(os.getpid(), signal.SIGKILL)
        scipy.io.savemat = dying
    write_mat(sys.argv[1], {"t": np.arange(3.0), "motor_A": np.ones(3)}, force=True)
    """
)


def _child(script: str, *args, kill: bool = False) -> int:
    env = dict(os.environ, PYTHONPATH=str(SRC) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    env.pop("KILL", None)
    if kill:
        env["KILL"] = "1"
    return subprocess.run(
        [sys.executable, "-c", script, *map(str, args)], env=env, timeout=600
    ).returncode


def _temps(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.rglob(".*cablekit-tmp-*"))


def test_reproduce_force_killed_midway_leaves_a_marked_folder_that_force_cleans(tmp_path):
    out = tmp_path / "rep"
    assert _child(REPRODUCE, out) == 0
    assert read_manifest(out)["complete"] is True
    assert {"report.html", "results.json", "figures/one.png"} <= set(read_manifest(out)["files"])
    (out / "notes.txt").write_text("mine\n")
    old_report = (out / "report.html").read_bytes()

    # Killed while writing the second figure of a --force run.
    assert _child(REPRODUCE, out, "--force", kill=True) == -signal.SIGKILL
    man = read_manifest(out)
    assert man["complete"] is False
    # The old report and results went before anything new was written: never a mixture.
    assert not (out / "report.html").exists() and not (out / "results.json").exists()
    assert (out / "figures" / "one.png").is_file()
    assert not (out / "figures" / "two.png").exists()
    (half,) = _temps(out)
    assert half.startswith(".two.png.cablekit-tmp-") and half.endswith(".png")
    assert "figures/two.png" in man["files"]
    assert (out / "notes.txt").read_text() == "mine\n"

    # Without --force the interrupted folder is refused, and says so.
    from cablekit.report import reproduce

    with pytest.raises(OutputPathError, match=r"incomplete: an interrupted run.*--force"):
        reproduce(out, stages=(), progress=False)
    # --force on the incomplete folder cleans it and writes a whole one.
    assert _child(REPRODUCE, out, "--force") == 0
    man = read_manifest(out)
    assert man["complete"] is True and "figures/two.png" not in man["files"]
    assert _temps(out) == [] and not (out / "figures" / "two.png").exists()
    assert (out / "report.html").read_bytes() != b"" and old_report != b""
    assert (out / "notes.txt").read_text() == "mine\n"


def test_mat_export_killed_midway_keeps_the_old_table_and_the_next_write_cleans(tmp_path):
    path = tmp_path / "trajectory.mat"
    assert _child(MAT, path) == 0
    before = path.read_bytes()
    assert _child(MAT, path, kill=True) == -signal.SIGKILL
    # The old table is whole; the half-written one is a hidden temporary file beside it.
    assert path.read_bytes() == before
    (half,) = _temps(tmp_path)
    assert half.startswith(".trajectory.mat.cablekit-tmp-") and half.endswith(".part")
    assert (tmp_path / half).stat().st_size > 4096
    # The next write of the same table removes it.
    write_mat(path, {"t": np.arange(2.0), "motor_A": np.zeros(2)}, force=True)
    assert _temps(tmp_path) == []
    assert scipy.io.loadmat(path, simplify_cells=True)["trajectory"]["t"].shape == (2,)


def test_exception_mid_write_leaves_no_temporary_file(tmp_path):
    from cablekit.trajectory.export import write_csv

    new = tmp_path / "new.json"
    with pytest.raises(RuntimeError), atomic_path(new) as tmp:
        tmp.write_text('{"half": ')
        raise RuntimeError("disk on fire")
    assert not new.exists() and _temps(tmp_path) == []
    # Over an earlier table: the old one stays whole.
    path = write_csv(
        tmp_path / "a.csv", {"t": np.arange(2.0), "motor_A": np.ones(2), "rho_1": np.ones(2)}
    )
    before = path.read_bytes()
    with pytest.raises(RuntimeError), atomic_path(path, kind="trajectory-csv", force=True) as tmp:
        tmp.write_text("t,motor_A\n0,")
        raise RuntimeError("disk on fire")
    assert path.read_bytes() == before and _temps(tmp_path) == []


def test_netcdf_write_failing_midway_keeps_the_old_file(tmp_path, monkeypatch, cdsmg_b):
    import xarray as xr

    from cablekit.workspace import evaluate_workspace

    res = evaluate_workspace(cdsmg_b, step=0.5, progress=False)
    path = tmp_path / "ws.nc"
    res.save(path)
    before = path.read_bytes()

    def failing(self, target, *args, **kwargs):
        Path(target).write_bytes(before[: len(before) // 2])
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(xr.Dataset, "to_netcdf", failing)
    with pytest.raises(OSError, match="No space"):
        res.save(path, force=True)
    assert path.read_bytes() == before and _temps(tmp_path) == []


def test_exception_inside_an_output_folder_marks_it_incomplete(tmp_path):
    out = tmp_path / "sim"
    with pytest.raises(KeyboardInterrupt), output_folder(out, "simulation") as fo:
        atomic_write(out / "timeseries.csv", "t\n0\n")
        assert read_manifest(out)["files"] == ["timeseries.csv"]
        raise KeyboardInterrupt
    assert fo.path == out
    man = read_manifest(out)
    assert man["complete"] is False and man["files"] == ["timeseries.csv"]
    with pytest.raises(OutputPathError, match="incomplete"):
        with output_folder(out, "simulation"):
            pass
    (out / "mine.txt").write_text("x")
    with output_folder(out, "simulation", force=True):
        assert not (out / "timeseries.csv").exists()  # cleaned: it was cablekit's
        atomic_write(out / "summary.json", "{}")
    man = read_manifest(out)
    assert man["complete"] is True and man["files"] == ["summary.json"]
    assert (out / "mine.txt").read_text() == "x"


def test_manifest_is_written_first_and_last(tmp_path):
    out = tmp_path / "o"
    with output_folder(out, "figures", meta={"robot": "cdsmg-b"}):
        man = read_manifest(out)
        assert man["complete"] is False and man["files"] == [] and man["robot"] == "cdsmg-b"
        atomic_write(out / "sub" / "a.png", b"png")
        assert read_manifest(out)["files"] == ["sub/", "sub/a.png"]
    man = read_manifest(out)
    assert man["complete"] is True and man["cablekit_output"] == "figures"
    assert sorted(os.listdir(out)) == [MANIFEST, "sub"]


def _dead_pid() -> int:
    p = subprocess.Popen([sys.executable, "-c", "pass"])
    p.wait()
    return p.pid


def test_stale_temporary_files_follow_one_scheme(tmp_path):
    name = temp_name("trajectory.mat")
    assert name.startswith(".trajectory.mat.cablekit-tmp-") and name.endswith(".part")
    assert f"-{os.getpid()}-" in name
    assert len(temp_name("x" * 300).encode()) < 255
    # One of a process that is gone goes; one of a live process (this one) stays.
    dead = name.replace(f"-{os.getpid()}-", f"-{_dead_pid()}-")
    (tmp_path / dead).write_bytes(b"half")
    (tmp_path / name).write_bytes(b"in progress")
    (tmp_path / ".trajectory.mat.notours.part").write_bytes(b"someone else's")
    assert remove_stale_temps(tmp_path, "trajectory.mat") == [tmp_path / dead]
    assert sorted(os.listdir(tmp_path)) == sorted([name, ".trajectory.mat.notours.part"])


def test_temporary_files_of_another_machine_go_after_a_day(tmp_path):
    import hashlib

    other = hashlib.sha256((socket.gethostname() + "-other").encode()).hexdigest()[:8]
    young = tmp_path / f".a.csv.cablekit-tmp-{other}-1-abcd1234.part"
    old = tmp_path / f".b.csv.cablekit-tmp-{other}-1-abcd1234.part"
    young.write_bytes(b"")
    old.write_bytes(b"")
    day_ago = time.time() - 86400 - 60
    os.utime(old, (day_ago, day_ago))
    assert remove_stale_temps(tmp_path) == [old]
    assert young.exists()


def test_a_killed_writer_in_a_subfolder_is_cleaned_by_force(tmp_path):
    # The temporary file of a killed figure write lies in figures/; --force finds it there.
    out = tmp_path / "t"
    with pytest.raises(RuntimeError), output_folder(out, "trajectory"):
        atomic_write(out / "summary.json", "{}")
        (out / "figures").mkdir()
        dead = temp_name("path3d.png", ".png").replace(f"-{os.getpid()}-", f"-{_dead_pid()}-")
        (out / "figures" / dead).write_bytes(b"half")
        raise RuntimeError
    with output_folder(out, "trajectory", force=True):
        pass
    assert _temps(out) == []
    assert json.loads((out / MANIFEST).read_text())["complete"] is True
