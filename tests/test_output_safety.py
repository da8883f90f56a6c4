"""No writer deletes or replaces what cablekit did not create.

Every writer (the library's ``save``/``write`` functions and the CLI commands that write) is
pointed at each kind of thing a user may already have at the output path: a regular file, a
folder of their own, a symbolic link to a file, to a folder or to nothing, a FIFO, a device
(a private copy of /dev/null, made where the tests run as root), a path under a folder that
cannot be written and a path under a file. Each is refused with a message saying what is
there, even with ``force``, and is left exactly as it was. Outputs cablekit wrote are
refused without ``force`` and replaced with it; files someone else put into an output folder
stay.
"""

from __future__ import annotations

import os
import stat
import types
from pathlib import Path

import numpy as np
import pytest

from cablekit import OutputPathError
from cablekit.cli import main
from cablekit.fileio import (
    KINDS,
    MANIFEST,
    atomic_write,
    check_output,
    describe_path,
    output_folder,
    read_manifest,
)

# ------------------------------------------------------------------------------ the cases
CASES = (
    "file",
    "folder",
    "link-file",
    "link-folder",
    "link-dangling",
    "fifo",
    "device",
    "link-device",
    "parent-unwritable",
    "parent-file",
)

# What the refusal says is there, per case.
SAYS = {
    "file": ("a regular file",),
    "folder": ("a folder",),
    "link-file": ("is a link", "a regular file"),
    "link-folder": ("is a link", "a folder"),
    "link-dangling": ("a symbolic link", "does not exist"),
    "fifo": ("a FIFO",),
    "device": ("a character device",),
    "link-device": ("is a link", "a character device"),
    "parent-unwritable": ("not writable",),
    "parent-file": ("a regular file", "not a folder"),
}


def _device(path: Path) -> None:
    # A private node of the null device: the test never points a writer at the system's.
    if os.geteuid() != 0:
        pytest.skip("making a device node needs root")
    try:
        os.mknod(path, stat.S_IFCHR | 0o666, os.makedev(1, 3))
    except OSError as exc:
        pytest.skip(f"cannot make a device node here: {exc.strerror}")


def make_case(case: str, tmp_path: Path, ext: str) -> tuple[Path, list[Path]]:
    """Put ``case`` at an output path; return the path and everything to watch."""
    p = tmp_path / f"target{ext}"
    if case == "file":
        p.write_bytes(b"user data\n")
        return p, [p]
    if case == "folder":
        p.mkdir()
        (p / "keep.txt").write_text("mine\n")
        return p, [p]
    if case in ("link-file", "link-folder", "link-device"):
        real = tmp_path / "real"
        if case == "link-file":
            real.write_bytes(b"user data\n")
        elif case == "link-folder":
            real.mkdir()
            (real / "keep.txt").write_text("mine\n")
        else:
            _device(real)
        p.symlink_to(real)
        return p, [p, real]
    if case == "link-dangling":
        p.symlink_to(tmp_path / "missing")
        return p, [p, tmp_path / "missing"]
    if case == "fifo":
        os.mkfifo(p)
        return p, [p]
    if case == "device":
        _device(p)
        return p, [p]
    if case == "parent-unwritable":
        if os.geteuid() == 0:
            # Root writes through any mode bits; /proc/sys refuses new entries even to root.
            parent = Path("/proc/sys")
            if os.access(parent, os.W_OK):
                pytest.skip("no folder that root cannot write to")
            return parent / "cablekit-test" / f"target{ext}", [parent / "cablekit-test"]
        parent = tmp_path / "ro"
        parent.mkdir()
        parent.chmod(0o500)
        return parent / f"target{ext}", [parent]
    if case == "parent-file":
        parent = tmp_path / "afile"
        parent.write_bytes(b"user data\n")
        return parent / f"target{ext}", [parent]
    raise AssertionError(case)


def snapshot(paths) -> dict:
    """Type, content or link target of every path (and of every entry below a folder)."""
    out = {}
    for p in paths:
        todo = [Path(p)]
        while todo:
            q = todo.pop()
            try:
                st = os.lstat(q)
            except FileNotFoundError:
                out[str(q)] = None
                continue
            kind = stat.S_IFMT(st.st_mode)
            if stat.S_ISLNK(st.st_mode):
                out[str(q)] = (kind, os.readlink(q))
            elif stat.S_ISREG(st.st_mode):
                out[str(q)] = (kind, q.read_bytes())
            elif stat.S_ISDIR(st.st_mode):
                names = sorted(os.listdir(q))
                out[str(q)] = (kind, names)
                todo += [q / n for n in names]
            else:
                out[str(q)] = (kind, st.st_rdev)
    return out


# ------------------------------------------------------------------------------ writers
COLS = {
    "t": np.array([0.0, 0.5, 1.0]),
    "motor_A": np.array([0.0, 0.1, 0.2]),
    "rho_1": np.array([1.0, 1.1, 1.2]),
}
RECON = {
    "t": np.array([0.0, 1.0]),
    "x": np.array([0.0, 0.1]),
    "y": np.zeros(2),
    "z": np.ones(2),
    "success": np.ones(2),
    "residual": np.zeros(2),
}


def _fake_simulation():
    # SimulationResult.save needs only the table and the summary of a run.
    from cablekit.simulation.result import SimulationResult

    ns = types.SimpleNamespace(
        to_columns=lambda: {"t": np.array([0.0, 0.1]), "x": np.array([0.0, 1e-3])},
        summary=lambda: {"status": "ok", "max_imu_angle_deg": 0.5},
    )
    ns.save = lambda path, force=False: SimulationResult.save(ns, path, force=force)
    return ns


def _fake_tilt():
    from cablekit.simulation.experiment import TiltExperiment

    def plot():
        from matplotlib.figure import Figure

        fig = Figure(figsize=(2, 2))
        fig.subplots().plot([0, 1])
        return fig

    ns = types.SimpleNamespace(
        runs={("cdsmg-b", "ideal"): _fake_simulation()},
        table=lambda: [{"robot": "cdsmg-b", "case": "ideal", "max_deg": 0.5}],
        plot=plot,
    )
    return ns, lambda path, force=False: TiltExperiment.save(ns, path, force=force)


def _figure_stage(ctx):
    from cablekit.report.figures import new_figure, save_figure
    from cablekit.report.runner import StageOutput

    fig, ax = new_figure(size=(2, 2))
    ax[0, 0].plot([0, 1])
    return StageOutput(figures=[(save_figure(fig, ctx.out, "one.png"), "A line.")])


def _reproduce(path, force=False):
    from cablekit.report import reproduce
    from cablekit.report.runner import Stage

    return reproduce(
        path, force=force, progress=False, stages=(Stage("one", "One", _figure_stage),)
    )


@pytest.fixture(scope="module")
def objects(cdsmg_b):
    """Small results of the expensive kinds, made once for the module."""
    from cablekit.kinematics import inverse_kinematics
    from cablekit.trajectory import joint_space_profile, reference_trajectory
    from cablekit.viewer.scene import build_scene
    from cablekit.workspace import evaluate_workspace

    return {
        "workspace": evaluate_workspace(cdsmg_b, step=0.4, margins=True, progress=False),
        "profile": joint_space_profile(cdsmg_b, reference_trajectory(), rate=1.0),
        "scene": build_scene(cdsmg_b),
        "robot": cdsmg_b,
        "ik": inverse_kinematics(cdsmg_b, np.array([0.0, 0.0, 1.0])),
    }


def _writers(objects) -> dict:
    """name -> (extension, kind, write(path, force))."""
    from cablekit.calibration import write_report
    from cablekit.design.report import design_report
    from cablekit.trajectory.export import write_csv, write_json, write_mat
    from cablekit.trajectory.plot import plot_profile
    from cablekit.viewer import write_html
    from cablekit.workspace.compare import compare_workspaces
    from cablekit.workspace.store import save_result

    ws, prof, scene = objects["workspace"], objects["profile"], objects["scene"]
    tilt_write = _fake_tilt()[1]
    return {
        "trajectory-csv": (".csv", "trajectory-csv", lambda p, f: write_csv(p, COLS, force=f)),
        "trajectory-mat": (".mat", "trajectory-mat", lambda p, f: write_mat(p, COLS, force=f)),
        "trajectory-json": (".json", "trajectory-json", lambda p, f: write_json(p, COLS, force=f)),
        "profile-save": (".csv", "trajectory-csv", lambda p, f: prof.save(p, force=f)),
        "reconstruction-csv": (
            ".csv",
            "reconstruction-csv",
            lambda p, f: write_csv(p, RECON, kind="reconstruction-csv", force=f),
        ),
        "view-html": (".html", "view-html", lambda p, f: write_html(scene, p, force=f)),
        "workspace-netcdf": (".nc", "workspace-netcdf", lambda p, f: save_result(ws, p, force=f)),
        "workspace-store": (".zarr", "workspace-store", lambda p, f: ws.save(p, force=f)),
        "figures": ("", "figures", lambda p, f: plot_profile(prof, directory=p, force=f)),
        "simulation": ("", "simulation", lambda p, f: _fake_simulation().save(p, force=f)),
        "tilt-experiment": ("", "tilt-experiment", tilt_write),
        "reproduction": ("", "reproduction", _reproduce),
        # The default save of a result: result.json in a result folder.
        "result-save": ("", "result", lambda p, f: objects["ik"].save(p, force=f)),
        # Refused before the result is read (any object stands in for the fit).
        "calibration-report": (
            "",
            "calibration-report",
            lambda p, f: write_report(objects["ik"], p, force=f),
        ),
        # Refused before anything is read or computed (no study, no evaluation needed).
        "design-report": (
            "",
            "design-report",
            lambda p, f: design_report(p.parent / "no-study", report_dir=p, force=f),
        ),
        "workspace-figures": (
            "",
            "workspace-figures",
            lambda p, f: compare_workspaces([objects["robot"]], figures_dir=p, force=f),
        ),
    }


OWN_WRITERS = (
    "trajectory-csv",
    "trajectory-mat",
    "trajectory-json",
    "profile-save",
    "reconstruction-csv",
    "view-html",
    "workspace-netcdf",
    "workspace-store",
    "figures",
    "simulation",
    "tilt-experiment",
    "reproduction",
    "result-save",
)
WRITERS = OWN_WRITERS + ("design-report", "workspace-figures", "calibration-report")


@pytest.mark.parametrize("case", CASES)
@pytest.mark.parametrize("writer", WRITERS)
def test_writer_refuses_what_it_did_not_write(tmp_path, objects, writer, case):
    ext, _, write = _writers(objects)[writer]
    path, watched = make_case(case, tmp_path, ext)
    before = snapshot(watched)
    with pytest.raises(OutputPathError) as err:
        write(path, True)  # even with force
    msg = str(err.value)
    for words in SAYS[case]:
        assert words in msg, msg
    assert snapshot(watched) == before
    # Nothing was left beside it either (no temporary file, no partial store).
    if path.parent.is_dir() and path.parent == tmp_path:
        left = sorted(n for n in os.listdir(tmp_path) if n.startswith("."))
        assert left == [], left


@pytest.mark.parametrize("writer", OWN_WRITERS)
def test_writer_replaces_its_own_output_only_with_force(tmp_path, objects, writer):
    ext, kind, write = _writers(objects)[writer]
    path = tmp_path / f"out{ext}"
    write(path, False)
    assert KINDS[kind].owns(path), f"{path} is not marked as {kind}"
    first = snapshot([path])
    with pytest.raises(OutputPathError, match="written earlier"):
        write(path, False)
    assert snapshot([path]) == first
    if KINDS[kind].folder:
        # A file someone put into the output folder survives --force.
        (path / "notes.txt").write_text("mine\n")
    if kind == "workspace-store":
        # A store is replaced as a whole: one holding a user's file is refused.
        with pytest.raises(OutputPathError, match=r"not part of .*notes\.txt"):
            write(path, True)
        assert (path / "notes.txt").read_text() == "mine\n"
        (path / "notes.txt").unlink()
    write(path, True)
    assert KINDS[kind].owns(path)
    if KINDS[kind].folder and kind != "workspace-store":
        assert (path / "notes.txt").read_text() == "mine\n"
        man = read_manifest(path)
        assert man["complete"] is True and man["cablekit_output"] == kind
        assert "notes.txt" not in man["files"]
    assert sorted(n for n in os.listdir(tmp_path) if n.startswith(".")) == []


@pytest.mark.parametrize("writer", ["trajectory-json", "reproduction"])
def test_writer_goes_through_a_link_to_its_own_output(tmp_path, objects, writer):
    # A link to a cablekit output is followed: the target is replaced, the link stays.
    ext, kind, write = _writers(objects)[writer]
    real = tmp_path / f"real{ext}"
    write(real, False)
    link = tmp_path / f"link{ext}"
    link.symlink_to(real)
    with pytest.raises(OutputPathError, match="written earlier"):
        write(link, False)
    write(link, True)
    assert link.is_symlink() and os.readlink(link) == str(real)
    assert KINDS[kind].owns(real)


@pytest.mark.parametrize("writer", ["trajectory-csv", "figures", "reproduction"])
def test_writer_of_one_kind_refuses_an_output_of_another(tmp_path, objects, writer):
    ext, kind, write = _writers(objects)[writer]
    path = tmp_path / f"out{ext}"
    other = {"trajectory-csv": "reconstruction-csv", "figures": "simulation"}.get(
        writer, "trajectory"
    )
    if KINDS[kind].folder:
        with output_folder(path, other):
            atomic_write(path / "summary.json", "{}\n")
    else:
        _writers(objects)["reconstruction-csv"][2](path, False)
    before = snapshot([path])
    with pytest.raises(OutputPathError, match="not .* written by cablekit"):
        write(path, True)
    assert snapshot([path]) == before


def test_user_file_with_a_cablekit_name_inside_an_output_folder_is_kept(tmp_path, objects):
    # The folder is cablekit's but summary.json in it is not in its journal: refused.
    path = tmp_path / "sim"
    _fake_simulation().save(path)
    man = read_manifest(path)
    man["files"].remove("summary.json")
    (path / MANIFEST).write_text(__import__("json").dumps(man))
    (path / "summary.json").write_text("user's\n")
    with pytest.raises(OutputPathError, match="not part of"):
        _fake_simulation().save(path, force=True)
    assert (path / "summary.json").read_text() == "user's\n"


# ------------------------------------------------------------------------------ the CLI
def _log(tmp_path: Path) -> Path:
    p = tmp_path / "log.csv"
    p.write_text("t,motor_A,motor_B,motor_C,motor_D\n0,0,0,0,0\n1,0,0,0,0\n")
    return p


CLI = {
    # name: (extension, argv given the path and the test folder)
    "workspace-zarr": (".zarr", lambda p, d: ["workspace", "cdsmg-b", "--out", p, "--force"]),
    "workspace-txt": (".txt", lambda p, d: ["workspace", "cdsmg-b", "--out", p, "--force"]),
    "workspace-nc": (".nc", lambda p, d: ["workspace", "cdsmg-b", "--out", p, "--force"]),
    "workspace-compare": (
        "",
        lambda p, d: ["workspace", "compare", "cdsmg-b", "--figures", p, "--force"],
    ),
    "trajectory": (
        "",
        lambda p, d: ["trajectory", "cdsmg-b", "--reference", "--out", p, "--force"],
    ),
    "reconstruct": (
        ".csv",
        lambda p, d: ["reconstruct", "cdsmg-b", str(_log(d)), "--out", p, "--force"],
    ),
    "view": (".html", lambda p, d: ["view", "cdsmg-b", "--out", p, "--force"]),
    "simulate": ("", lambda p, d: ["simulate", "cdsmg-b", "--reference", "--out", p, "--force"]),
    "monte-carlo": (
        "",
        lambda p, d: [
            "simulate",
            "cdsmg-b",
            "--reference",
            "--errors",
            "1",
            "--samples",
            "2",
            "--out",
            p,
            "--force",
        ],
    ),  # fmt: skip
    "reproduce": ("", lambda p, d: ["reproduce", "--quick", "--out", p, "--force"]),
    "design": ("", lambda p, d: ["design", "optimize", "cdsmg-b", "--trials", "1", "--out", p]),
}


@pytest.mark.parametrize("case", CASES)
@pytest.mark.parametrize("command", sorted(CLI))
def test_cli_refuses_before_computing(tmp_path, capsys, command, case):
    ext, argv = CLI[command]
    path, watched = make_case(case, tmp_path, ext)
    before = snapshot(watched)
    rc = main(argv(str(path), tmp_path))
    err = capsys.readouterr().err
    assert rc == 1
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), err
    assert str(path) in err or "is a link" in err, err
    for words in SAYS[case]:
        assert words in err, err
    assert snapshot(watched) == before


# ------------------------------------------------------------------------------ the guard
@pytest.mark.parametrize("kind", sorted(KINDS))
@pytest.mark.parametrize("case", CASES)
def test_check_output_refuses_every_case_for_every_kind(tmp_path, kind, case):
    path, watched = make_case(case, tmp_path, ".out")
    before = snapshot(watched)
    with pytest.raises(OutputPathError) as err:
        check_output(path, kind, force=True, resume=True, label="--out")
    assert str(err.value).startswith("--out")
    for words in SAYS[case]:
        assert words in str(err.value)
    assert snapshot(watched) == before


def test_check_output_allows_new_paths_and_empty_folders(tmp_path):
    assert check_output(tmp_path / "a" / "b.csv", "trajectory-csv").state == "new"
    (tmp_path / "empty").mkdir()
    assert check_output(tmp_path / "empty", "reproduction").state == "empty"
    # A link to an empty folder is judged by the folder and written through.
    (tmp_path / "link").symlink_to(tmp_path / "empty")
    t = check_output(tmp_path / "link", "reproduction")
    assert t.state == "empty" and t.path == (tmp_path / "empty")


def test_check_output_says_an_interrupted_folder_is_incomplete(tmp_path):
    path = tmp_path / "run"
    with pytest.raises(RuntimeError), output_folder(path, "trajectory"):
        atomic_write(path / "a.txt", "x")
        raise RuntimeError("stop")
    assert read_manifest(path)["complete"] is False
    with pytest.raises(OutputPathError, match="incomplete"):
        check_output(path, "trajectory")
    assert check_output(path, "trajectory", force=True).complete is False


def test_describe_path(tmp_path):
    assert describe_path(tmp_path / "nothing") == "nothing"
    (tmp_path / "f").write_bytes(b"12345")
    assert describe_path(tmp_path / "f") == "a regular file (5 bytes)"
    (tmp_path / "d").mkdir()
    assert describe_path(tmp_path / "d") == "an empty folder"
    for i in range(5):
        (tmp_path / "d" / f"{i}.txt").touch()
    assert describe_path(tmp_path / "d") == "a folder with 5 entries (0.txt, 1.txt, 2.txt, ...)"
    os.mkfifo(tmp_path / "p")
    assert describe_path(tmp_path / "p") == "a FIFO (named pipe)"
    (tmp_path / "l").symlink_to(tmp_path / "gone")
    assert "does not exist" in describe_path(tmp_path / "l")


def test_atomic_write_without_a_kind_writes_only_new_files(tmp_path):
    p = tmp_path / "x.txt"
    atomic_write(p, "one")
    with pytest.raises(OutputPathError, match="a regular file"):
        atomic_write(p, "two", force=True)
    assert p.read_text() == "one"


def test_bad_path_arguments(tmp_path):
    from cablekit.errors import InputError

    with pytest.raises(InputError, match="expected a path, got int"):
        check_output(3, "trajectory-csv")
    with pytest.raises(InputError, match="empty string"):
        check_output("", "trajectory-csv")
    with pytest.raises(InputError, match="kind: expected one of"):
        check_output(tmp_path / "a", "spreadsheet")
