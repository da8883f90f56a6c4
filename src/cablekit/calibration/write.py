"""Files of a calibration: the corrected robot file and logs in the documented CSV format."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ..design.optimize import _base_yaml
from ..errors import CablekitError
from ..fileio import atomic_path, atomic_write, output_folder, to_jsonable
from ..interop.files import robot_yaml, write_robot_file
from ..model.compile import parallelogram_residual
from ..model.io import parse_spec, spec_to_yaml, yaml_load
from ..model.robot import Robot
from ..model.spec import DrumSpec
from ..simulation.dynamics import quaternion_from_rotation
from ..spatial import rpy_from_rotation
from .identify import CalibrationResult
from .logs import RobotLog

__all__ = [
    "calibrated_robot_spec",
    "calibrated_robot_yaml",
    "write_calibrated_robot",
    "write_log",
    "write_report",
]


def _base_text(robot: Robot) -> str:

    return _base_yaml(robot)[0]


def calibrated_robot_spec(base: Robot, result: CalibrationResult):
    """The description (``RobotSpec``) of the calibrated robot: ``base``'s file with the
    identified exit points, anchors and drum radii.

    The encoder offsets (``initial_length``) and the IMU mounting are properties of the
    sensors, not of the robot file; they are in the result. Declared parallelograms whose
    identified residual exceeds the file's tolerance get the tolerance raised to cover it
    (the actual robot is what it is), and the description says so.

    Parameters
    ----------
    base : Robot
        The nominal robot, loaded from a file or a built-in name.
    result : CalibrationResult

    Returns
    -------
    RobotSpec

    Raises
    ------
    CablekitError
        The fit failed (no file from a failed fit), or the file would not reload to the
        same robot.
    """

    if not result.ok:
        raise CablekitError(f"calibration failed ({result.status}): {result.message}")
    spec = parse_spec(yaml_load(_base_text(base)), "base")
    cal = result.robot
    cables = [
        c.model_copy(
            update={
                "exit": [float(round(v, 9)) for v in cal.exit_points[i]],
                "anchor": [float(round(v, 9)) for v in cal.anchors[i]],
            }
        )
        for i, c in enumerate(spec.cables)
    ]
    update: dict = {"cables": cables}
    radius = {n: float(round(v, 12)) for n, v in zip(cal.drum_names, cal.drum_radius, strict=True)}
    if spec.drums:
        update["drums"] = [d.model_copy(update={"radius": radius[d.name]}) for d in spec.drums]
    elif len(set(radius.values())) == 1:
        defaults = spec.cable_defaults.model_copy(
            update={"drum_radius": next(iter(radius.values()))}
        )
        update["cable_defaults"] = defaults
    else:
        update["drums"] = [DrumSpec(name=n, radius=v) for n, v in radius.items()]
    note = "Calibrated from logs."
    worst = 0.0
    for pg in cal.parallelograms:
        worst = max(
            worst, parallelogram_residual(cal.exit_points, cal.anchors, pg.side_a, pg.side_b)
        )
    if worst > spec.parallelogram_tolerance:
        tol = float(np.ceil(worst * 1.5e4) / 1e4)
        update["parallelogram_tolerance"] = tol
        note += (
            f" Parallelogram residual {1e3 * worst:.3g} mm: tolerance raised to {1e3 * tol:g} mm."
        )
    update["description"] = (spec.description + " " if spec.description else "") + note
    spec = spec.model_copy(update=update)
    text = spec_to_yaml(spec)
    again = parse_spec(yaml_load(text), "calibrated")
    if again != spec:
        raise CablekitError(
            "calibrate: the calibrated robot file does not reload to the same robot"
        )
    Robot.from_spec(again, source="calibrated")
    return spec


def write_log(log: RobotLog, robot: Robot, path, *, orientation: str = "rpy"):
    """Write ``log`` as a CSV log (see :mod:`cablekit.calibration.logs`), atomically.

    Parameters
    ----------
    log : RobotLog
    robot : Robot
    path : path-like
    orientation : {'rpy', 'quaternion'}
        How the IMU channels are written.

    Returns
    -------
    pathlib.Path
    """

    cols = {"t": log.t}
    for j, n in enumerate(robot.motor_names):
        cols[f"motor_{n}"] = log.motor_angles[:, j]
    if log.imu_rotation is not None:
        if orientation == "rpy":
            v, names = rpy_from_rotation(log.imu_rotation), ("roll", "pitch", "yaw")
        else:
            v, names = quaternion_from_rotation(log.imu_rotation), ("qw", "qx", "qy", "qz")
        cols.update({n: v[:, k] for k, n in enumerate(names)})
    if log.position is not None:
        cols.update({n: log.position[:, k] for k, n in enumerate("xyz")})
    if log.position_sigma is not None:
        cols.update({f"sigma_{n}": log.position_sigma[:, k] for k, n in enumerate("xyz")})
    if log.tensions is not None:
        cols.update({f"tension_{n}": log.tensions[:, k] for k, n in enumerate(robot.cable_names)})
    lines = [",".join(cols)]
    data = np.column_stack(list(cols.values()))
    lines += [",".join(repr(float(v)) for v in row) for row in data]
    return atomic_write(path, "\n".join(lines) + "\n")


def calibrated_robot_yaml(base: Robot, result: CalibrationResult, *, origin: str = "") -> str:
    """The calibrated robot file's text (see :func:`calibrated_robot_spec`), with the mark
    of a robot file cablekit wrote.

    Parameters
    ----------
    base : Robot
    result : CalibrationResult
    origin : str
        A header comment (one line): what it was calibrated from.
    """

    spec = calibrated_robot_spec(base, result)
    return robot_yaml(spec, origin or f"calibrated {spec.name}")


def write_calibrated_robot(
    base: Robot, result: CalibrationResult, path, *, origin: str = "", force: bool = False
):
    """Write the calibrated robot file atomically (output kind ``robot-file``).

    Parameters
    ----------
    base : Robot
    result : CalibrationResult
        A fit that converged; a failed one writes nothing (CablekitError).
    path : path-like
        A new file, or a robot file cablekit wrote (with ``force``).
    origin : str
        A header comment (one line).
    force : bool
        Replace a robot file cablekit wrote earlier.

    Returns
    -------
    pathlib.Path
    """

    spec = calibrated_robot_spec(base, result)
    return write_robot_file(spec, path, origin=origin or f"calibrated {spec.name}", force=force)


def write_report(
    result: CalibrationResult, folder, *, tilt: dict | None = None, force: bool = False
) -> list:
    """Write a calibration report folder: ``result.json`` (every number), ``parameters.csv``
    (estimate and sigma per free parameter), ``report.md`` (tables) and ``residuals.png``
    (with matplotlib).

    The folder is an output folder of kind ``calibration-report``
    (:func:`cablekit.fileio.output_folder`): a new path or an empty folder, or a report
    written earlier with ``force``; anything else is refused and left as it is.

    Parameters
    ----------
    result : CalibrationResult
    folder : path-like
    tilt : dict, optional
        :func:`cablekit.calibration.tilt.tilt_prediction`, for a table of the tilt
        predicted before and after (also written to ``tilt.json``).
    force : bool
        Replace a calibration report written earlier.

    Returns
    -------
    list of pathlib.Path
    """
    with output_folder(folder, "calibration-report", force=force, label="folder"):
        return _write_report(result, Path(folder), tilt)


def _write_report(result: CalibrationResult, folder: Path, tilt: dict | None) -> list:
    out = [result.save(folder) / "result.json"]
    rows = ["name,estimate,sigma"] + [
        f"{r['name']},{r['estimate']!r},{r['sigma']!r}" for r in result.table()
    ]
    out.append(atomic_write(folder / "parameters.csv", "\n".join(rows) + "\n"))

    unit, factor = result.unit

    def mm(v):
        return "-" if v is None else f"{factor * v:.4g}"

    lines = [
        f"# Calibration of {result.robot.name}",
        "",
        result.message,
        "",
        f"| residual (RMS {result.quantity} mismatch, {unit}) | nominal | calibrated |",
        "|---|---|---|",
        f"| fitted samples | {mm(result.rms_before)} | {mm(result.rms_after)} |",
        f"| held-out samples | {mm(result.heldout_rms_before)} | {mm(result.heldout_rms_after)} |",
        "",
        f"Reduced chi-square {result.reduced_chi2:.3g}.",
        "",
        "| parameter | estimate | sigma |",
        "|---|---|---|",
    ]
    lines += [f"| {r['name']} | {r['estimate']:.4g} | {r['sigma']:.2g} |" for r in result.table()]
    if result.unobservable:
        lines += ["", "Not observable from this log (kept at the nominal values):", ""]
        for u in result.unobservable:
            combo = " ".join(f"{c:+.3g} {n}" for n, c in u["combination"].items())
            hint = f" ({u['hint']})" if u.get("hint") else ""
            lines.append(f"- singular value {u['singular_value']:.2g}: {combo}{hint}")
    if tilt is not None:
        lines += [
            "",
            "| tilt error vs the IMU (deg) | nominal | calibrated |",
            "|---|---|---|",
            f"| max | {tilt['max_error_nominal']:.3g} | {tilt['max_error_calibrated']:.3g} |",
            f"| RMS | {tilt['rms_error_nominal']:.3g} | {tilt['rms_error_calibrated']:.3g} |",
        ]
        text = json.dumps(to_jsonable(tilt), indent=2, allow_nan=False) + "\n"
        out.append(atomic_write(folder / "tilt.json", text))
    out.append(atomic_write(folder / "report.md", "\n".join(lines) + "\n"))
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return out
    ax = result.plot()
    with atomic_path(folder / "residuals.png", suffix=".png") as tmp:
        ax.figure.savefig(tmp, dpi=100, format="png")
    plt.close(ax.figure)
    out.append(folder / "residuals.png")
    return out
