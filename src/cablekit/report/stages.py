"""Stages 2-5 of the study: workspace comparison, reference trajectory, tilt experiment, view.

Each stage calls the toolkit's public functions and returns a
:class:`~cablekit.report.runner.StageOutput`; nothing here computes a number the toolkit's
modules do not. Settings per mode are in :data:`SETTINGS`.
"""

from __future__ import annotations

from dataclasses import asdict

import numpy as np

from ..model.io import load_robot
from ..simulation import DEFAULT_ERRORS, monte_carlo, run_tilt_experiment
from ..simulation.experiment import PAPER_MAX_TILT_DEG
from ..trajectory import joint_space_profile, reference_trajectory
from ..viewer import build_scene, write_html, write_view
from ..workspace.compare import MODELS, compare_workspaces
from .checks import run_checks
from .figures import new_figure, save_figure
from .paper import PAPER_CLAIMS
from .runner import Comparison, Context, Stage, StageOutput

ARRANGEMENTS = ("cdsmg-a", "cdsmg-b", "cdsmg-c")
TRAJECTORY_ROBOTS = ("cdsmg-b", "cdsmg-a")

SETTINGS = {
    "default": {
        "workspace_step_m": 0.05,
        "trajectory_rate_hz": 1000.0,
        "trajectory_export_rate_hz": 50.0,
        "simulation_duration_s": None,
        "simulation_output_rate_hz": 200.0,
        "monte_carlo_samples": 16,
        "view_frames": 300,
        "random_poses": 1000,
    },
    "quick": {
        "workspace_step_m": 0.4,
        "trajectory_rate_hz": 20.0,
        "trajectory_export_rate_hz": 20.0,
        "simulation_duration_s": 4.0,
        "simulation_output_rate_hz": 25.0,
        "monte_carlo_samples": 2,
        "view_frames": 40,
        "random_poses": 100,
    },
}
"""What each mode computes. The default grid is twice as fine as the design's (section 8:
0.1 m, 30,888 points per arrangement) for smoother boundaries; the trajectory is checked at
the 1 kHz control rate; the default simulation runs the whole 70-s trajectory, ideal, with
one draw of set-up errors, and as a Monte Carlo over ``monte_carlo_samples`` draws."""


# ---------------------------------------------------------------------------- workspace
def _ws_entry(res) -> dict:
    mask = np.asarray(res.mask, bool)
    margin = None if res.margin is None else np.asarray(res.margin, dtype=float)
    inside = np.array([]) if margin is None else margin[mask & np.isfinite(margin)]
    return {
        "volume_m3": float(res.volume_m3),
        "feasible_points": int(res.feasible_count),
        "grid_points": int(res.total_count),
        "feasible_fraction": float(res.fraction),
        "max_margin": float(inside.max()) if inside.size else None,
        "home_feasible": bool(res.home_feasible),
    }


def run_workspace(ctx: Context) -> StageOutput:

    step = ctx.settings["workspace_step_m"]
    robots = [load_robot(n) for n in ARRANGEMENTS]
    cmp = compare_workspaces(
        robots, models=MODELS, figures_dir=ctx.figures_dir, step=step, progress=False
    )
    numbers: dict = {"grid_step_m": step, "arrangements": {}}
    own = {}  # each arrangement under its own default static model
    rows = []
    for robot in robots:
        name = robot.name
        res = cmp.results[(name, robot.static_model)]
        own[name] = res
        entry = dict(_ws_entry(res), static_model=robot.static_model)
        entry["by_model"] = {
            m: _ws_entry(cmp.results[(name, m)]) if (name, m) in cmp.results else None
            for m in MODELS
        }
        numbers["arrangements"][name] = entry
        by = entry["by_model"]
        rows.append(
            [
                name,
                robot.n_cables,
                "-" if by["full"] is None else f"{by['full']['volume_m3']:.3f}",
                "-" if by["translational"] is None else f"{by['translational']['volume_m3']:.3f}",
                robot.static_model,
                f"{100 * entry['feasible_fraction']:.1f} %",
                "-" if entry["max_margin"] is None else f"{entry['max_margin']:.3g}",
            ]
        )
        ctx.shared[f"workspace:{name}"] = res

    def largest(model=None):
        vols = {
            n: (e["volume_m3"] if model is None else (e["by_model"][model] or {}).get("volume_m3"))
            for n, e in numbers["arrangements"].items()
        }
        vols = {n: v for n, v in vols.items() if v is not None}
        return max(vols, key=vols.get) if vols else None

    paper = PAPER_CLAIMS["largest_wfw"]
    numbers["largest"] = largest()
    numbers["largest_parallelogram_layout"] = largest("full")
    numbers["largest_translational"] = largest("translational")
    tv = {
        n: (e["by_model"]["translational"] or {}).get("volume_m3")
        for n, e in numbers["arrangements"].items()
    }
    enlarge = (
        all(tv[n] > tv["cdsmg-a"] for n in ("cdsmg-b", "cdsmg-c"))
        if all(v is not None for v in tv.values())
        else None
    )
    numbers["parallelograms_enlarge"] = enlarge
    figs = [
        (
            _workspace_figure(ctx, own),
            "Wrench-feasible workspace of the three arrangements, each under its own static "
            "model: slices at the trajectory's height (z = 1.40 m) and through y = 0, coloured "
            "by capacity margin (N) on one scale.",
        )
    ]
    for f in cmp.figures:
        rel = f"figures/{f.name}"
        model = "full" if "full" in f.name else "translational"
        kind = (
            "boundary (3-D)"
            if "3d" in f.name
            else "slices through each robot's home position (the figure above cuts at the "
            "trajectory's height instead)"
        )
        missing = [r.name for r in robots if (r.name, model) not in cmp.results]
        left_out = f" {', '.join(missing)}: no {model} model, left out." if missing else ""
        figs.append((rel, f"Fig. 6 analogue, {model} static model: WFW {kind}.{left_out}"))
    return StageOutput(
        numbers=numbers,
        tables=[
            (
                f"Wrench-feasible workspace volume (m³) on a {step:g} m grid",
                [
                    "arrangement",
                    "branches",
                    "full model",
                    "translational model",
                    "default model",
                    "of the grid (default model)",
                    "max margin (N)",
                ],
                rows,
            )
        ],
        figures=figs,
        comparisons=[
            Comparison(
                "Largest WFW, each arrangement under its own static model (Fig. 6)",
                numbers["largest"],
                paper,
                agrees=numbers["largest"] == paper,
                note="cdsmg-a (4 cables) has only the reduced model, which assumes the "
                "orientation is held: a bound the real 4-cable set-up does not reach",
            ),
            Comparison(
                "Larger WFW of the two parallelogram layouts, full model (Fig. 6b vs 6c)",
                numbers["largest_parallelogram_layout"],
                paper,
                agrees=numbers["largest_parallelogram_layout"] == paper,
            ),
            Comparison(
                "Largest WFW, all three under the translational model",
                numbers["largest_translational"],
                paper,
                agrees=numbers["largest_translational"] == paper,
                note="under this model the pairs act only through their directions, so b and c "
                "differ only in their assumed exit points (within a few per cent); c's bottom "
                "anchors also route branches 5 and 7 through the platform box "
                "(docs/workspace.md)",
            ),
            Comparison(
                "Parallelograms enlarge the WFW (b, c vs a, translational model)",
                None if enlarge is None else ("yes" if enlarge else "no"),
                "yes",
                agrees=enlarge,
            ),
        ],
        notes=[
            f"Wrench set: {PAPER_CLAIMS['wrench_set']}.",
            "The geometry of the three arrangements is the design page's assumed reference "
            "geometry (the paper gives no coordinates), so volumes are not the paper's.",
        ],
    )


def _workspace_figure(ctx, results) -> str:
    names = list(results)
    fig, axes = new_figure(2, len(names), size=(4.2 * len(names), 7.0))
    slices = {}
    for name in names:
        res = results[name]
        x, y, z = (np.asarray(a, dtype=float) for a in (res.x, res.y, res.z))
        m = np.zeros(res.mask.shape) if res.margin is None else np.asarray(res.margin, float)
        margin = np.where(np.asarray(res.mask, bool), m, np.nan)
        k = int(np.argmin(np.abs(z - 1.4)))  # the trajectory's height (design section 9)
        i = int(np.argmin(np.abs(y - 0.0)))
        h = 0.5 * res.grid.step  # pixel edges half a step beyond the grid points
        slices[name] = (
            (
                margin[:, :, k].T,
                (x[0] - h, x[-1] + h, y[0] - h, y[-1] + h),
                "y (m)",
                f"z = {z[k]:.2f} m (trajectory height)",
            ),
            (
                margin[:, i, :].T,
                (x[0] - h, x[-1] + h, z[0] - h, z[-1] + h),
                "z (m)",
                f"y = {y[i]:.2f} m",
            ),
        )
    # One colour scale for every panel, so that arrangements and slices compare at a glance.
    vals = np.concatenate([slices[n][row][0].ravel() for n in names for row in range(2)])
    vals = vals[np.isfinite(vals)]
    vmin, vmax = (float(vals.min()), float(vals.max())) if vals.size else (0.0, 1.0)
    for row in range(2):
        for j, name in enumerate(names):
            img, ext, lab, title = slices[name][row]
            ax = axes[row, j]
            im = ax.imshow(
                img,
                origin="lower",
                extent=ext,
                aspect="equal",
                cmap="viridis",
                vmin=vmin,
                vmax=vmax,
                interpolation="nearest",
            )
            ax.set_title(f"{name}, {title}")
            ax.set_xlabel("x (m)")
            ax.set_ylabel(lab)
    fig.colorbar(im, ax=list(axes.ravel()), shrink=0.6, label="capacity margin (N)")
    return save_figure(fig, ctx.out, "workspace_fig6.png")


# ---------------------------------------------------------------------------- trajectory
def run_trajectory(ctx: Context) -> StageOutput:

    traj = reference_trajectory()
    rate = ctx.settings["trajectory_rate_hz"]
    numbers: dict = {"rate_hz": rate, "duration_s": float(traj.duration), "robots": {}}
    rows, figures, vrows = [], [], []
    for name in TRAJECTORY_ROBOTS:
        robot = load_robot(name)
        prof = joint_space_profile(robot, traj, rate=rate)
        s = prof.summary()
        viol = s.pop("violations")
        s["n_violations"] = len(viol)
        s["cable_speed_limit"] = float(np.min(robot.max_cable_speed))
        s["tension_limits_N"] = [
            float(robot.tension_limits[:, 0].min()),
            float(robot.tension_limits[:, 1].max()),
        ]
        numbers["robots"][name] = s
        rows.append(
            [
                name,
                s["static_model"],
                f"{s['max_cable_speed']:.3f} / {s['cable_speed_limit']:g}",
                f"{s['min_tension']:.2f} - {s['max_tension']:.2f}",
                f"{s['max_motor_torque']:.3f}",
                f"{s['max_motor_speed']:.2f}",
                "yes" if s["feasible"] else f"no ({len(viol)} violations)",
            ]
        )
        for v in viol[:5]:
            vrows.append(
                [name]
                + [str(v.get(k, "")) for k in ("quantity", "name", "first_time", "value", "limit")]
            )
        figures.append(
            (
                _profile_figure(ctx, prof, name),
                f"{name}: joint-space profiles along the reference trajectory.",
            )
        )
        data = ctx.out / "data" / f"trajectory_{name}.csv"
        export_rate = ctx.settings["trajectory_export_rate_hz"]
        # The table for users is written at a lower rate than the limit checks run at.
        exported = (
            prof if export_rate == rate else joint_space_profile(robot, traj, rate=export_rate)
        )
        exported.save(data)
    tables = [
        (
            f"Reference trajectory (design section 9), sampled at {rate:g} Hz, quasi-static",
            [
                "robot",
                "static model",
                "max cable speed / limit (m/s)",
                "tensions (N)",
                "max motor torque (N m)",
                "max motor speed (rad/s)",
                "within all limits",
            ],
            rows,
        )
    ]
    if vrows:
        tables.append(
            (
                "First limit violations",
                ["robot", "quantity", "name", "first time (s)", "value", "limit"],
                vrows,
            )
        )
    b = numbers["robots"]["cdsmg-b"]
    return StageOutput(
        numbers=numbers,
        tables=tables,
        figures=figures,
        comparisons=[
            Comparison(
                "Reference trajectory wrench-feasible on cdsmg-b",
                "yes" if b["feasible"] else "no",
                "yes (run on the prototype)",
                agrees=bool(b["feasible"]),
            )
        ],
        links=[
            (
                f"data/trajectory_{n}.csv",
                f"{n}: joint-space profile (CSV, {ctx.settings['trajectory_export_rate_hz']:g} Hz)",
            )
            for n in TRAJECTORY_ROBOTS
        ],
    )


def _profile_figure(ctx, prof, name) -> str:
    t = prof.t
    robot = prof.robot
    fig, axes = new_figure(2, 2, size=(11, 6.5), sharex=True)
    ax = axes[0, 0]
    for i, c in enumerate("xyz"):
        ax.plot(t, prof.sample.position[:, i], label=c)
    ax2 = ax.twinx()
    ax2.plot(t, np.degrees(prof.sample.alpha), "k--", label="alpha")
    ax2.set_ylabel("alpha (deg)")
    ax.set_ylabel("position (m)")
    ax.legend(loc="upper left", fontsize=8)
    ax.set_title("pose")
    ax = axes[0, 1]
    for j, mname in enumerate(robot.motor_names):
        ax.plot(t, prof.motor_angles[:, j], label=f"motor {mname}")
    ax.set_ylabel("motor angle (rad)")
    ax.legend(fontsize=8)
    ax.set_title("motors")
    ax = axes[1, 0]
    for i, c in enumerate(robot.cable_names):
        ax.plot(t, prof.cable_speeds[:, i], label=c)
    ax.axhline(robot.max_cable_speed.min(), color="r", lw=0.8, ls=":")
    ax.axhline(-robot.max_cable_speed.min(), color="r", lw=0.8, ls=":")
    lim = max(0.2, 1.3 * float(np.abs(prof.cable_speeds).max()))
    ax.set_ylim(-lim, lim)
    ax.set_ylabel("cable speed (m/s)")
    ax.set_title(f"paid-out speed (limit \u00b1{robot.max_cable_speed.min():g} m/s)")
    ax.set_xlabel("t (s)")
    ax.legend(fontsize=7, ncol=4)
    ax = axes[1, 1]
    if prof.tensions is not None:
        for i, c in enumerate(robot.cable_names):
            ax.plot(t, prof.tensions[:, i], label=c)
        ax.axhline(robot.tension_limits[:, 0].min(), color="r", lw=0.8, ls=":")
    ax.set_ylabel("tension (N)")
    ax.set_xlabel("t (s)")
    ax.legend(fontsize=7, ncol=4)
    fig.suptitle(f"{name}: reference trajectory in joint space")
    return save_figure(fig, ctx.out, f"trajectory_{name}.png")


# ---------------------------------------------------------------------------- tilt
def run_tilt(ctx: Context) -> StageOutput:
    traj = reference_trajectory()
    dur = ctx.settings["simulation_duration_s"]  # None: the whole trajectory
    rate = ctx.settings["simulation_output_rate_hz"]
    exp = run_tilt_experiment(
        ("cdsmg-b", "cdsmg-a"), trajectory=traj, duration=dur, output_rate=rate
    )
    for key, res in exp.runs.items():
        ctx.shared["tilt:" + ":".join(key)] = res
    table = exp.table()
    numbers: dict = {
        "simulated_s": float(traj.duration if dur is None else min(dur, traj.duration)),
        # Standard deviations of the set-up errors (m; drum radii: relative).
        "errors": {k: float(v) for k, v in asdict(exp.errors).items()},
        "seed": int(exp.seed),
        "runs": table,
    }
    # The paper bounds the IMU's roll, pitch and yaw (Sec. 6): compare the largest of them.
    tilt, worst, worst_case = {}, {}, {}
    for r in table:
        imu = max(float(r[k]) for k in ("max_roll_deg", "max_pitch_deg", "max_yaw_deg"))
        if r["robot"] not in worst or imu > worst[r["robot"]]:
            worst[r["robot"]], worst_case[r["robot"]] = imu, r["case"]
        tilt[r["robot"]] = max(tilt.get(r["robot"], 0.0), float(r["max_tilt_deg"]))
    numbers["max_imu_angle_deg"] = worst
    numbers["max_tilt_deg"] = tilt
    numbers["all_runs_ok"] = all(r["status"] == "ok" for r in table)

    # One draw of errors is an anecdote; the distribution over many set-ups is the claim.

    n_mc = int(ctx.settings["monte_carlo_samples"])
    mc_numbers, mc_rows = {}, []
    for name in ("cdsmg-b", "cdsmg-a"):
        mc = monte_carlo(
            load_robot(name),
            traj,
            DEFAULT_ERRORS,
            n_mc,
            seed=1,
            duration=dur,
            output_rate=rate,
        )
        summ = mc.summary()
        imu = np.max(
            [mc.values(k) for k in ("max_roll_deg", "max_pitch_deg", "max_yaw_deg")], axis=0
        )
        entry = {
            "samples": summ["samples"],
            "failed": summ["failed"],
            "max_imu_angle_deg": {
                "mean": float(np.nanmean(imu)),
                "p95": float(np.nanpercentile(imu, 95)),
                "max": float(np.nanmax(imu)),
            },
            "max_tilt_deg": summ["max_tilt_deg"],
            "wall_s": float(mc.wall_s),
        }
        mc_numbers[name] = entry
        d = entry["max_imu_angle_deg"]
        mc_rows.append(
            [
                name,
                str(entry["samples"]),
                str(entry["failed"]),
                f"{d['mean']:.3f}",
                f"{d['p95']:.3f}",
                f"{d['max']:.3f}",
            ]
        )
    numbers["monte_carlo"] = mc_numbers
    rows = [
        [
            r["robot"],
            "6" if r["robot"] == "cdsmg-b" else "4",
            r["case"],
            f"{r['max_roll_deg']:.3f}",
            f"{r['max_pitch_deg']:.3f}",
            f"{r['max_yaw_deg']:.3f}",
            f"{r['max_tilt_deg']:.3f}",
            r["status"],
        ]
        for r in table
    ]
    fig = exp.plot()
    try:
        fig_path = save_figure(fig, ctx.out, "tilt_fig12.png")
    finally:
        import matplotlib.pyplot as plt

        plt.close(fig)
    b6, a4 = worst.get("cdsmg-b"), worst.get("cdsmg-a")

    def which(robot: str) -> str:
        # The row of the table above that the number comes from.
        case = worst_case.get(robot)
        return {"ideal": "ideal run", "errors": "run with set-up errors"}.get(case, f"{case} run")

    comparisons = [
        Comparison(
            f"Max IMU angle (|roll|, |pitch|, |yaw|), 6 cables (cdsmg-b), {which('cdsmg-b')}",
            round(b6, 3),
            f"\u2264 {PAPER_MAX_TILT_DEG['cdsmg-b']:g}",
            "deg",
            agrees=b6 <= PAPER_MAX_TILT_DEG["cdsmg-b"],
        ),
        Comparison(
            f"Max IMU angle, 4 cables (cdsmg-a), {which('cdsmg-a')}",
            round(a4, 3),
            f"up to {PAPER_MAX_TILT_DEG['cdsmg-a']:g}",
            "deg",
            agrees=None,
            note="the paper's figure is a measured peak with frequent oscillations on an "
            "unknown geometry; our geometry is assumed, so only the order of magnitude compares",
        ),
        Comparison(
            "4 cables tilt more than 6 cables (max IMU angle)",
            "yes" if a4 > b6 else "no",
            "yes",
            agrees=a4 > b6,
        ),
    ]
    mc_b = mc_numbers["cdsmg-b"]["max_imu_angle_deg"]["p95"]
    comparisons.append(
        Comparison(
            f"Max IMU angle, 6 cables, 95th percentile over {n_mc} set-ups with errors",
            round(mc_b, 3),
            f"\u2264 {PAPER_MAX_TILT_DEG['cdsmg-b']:g}",
            "deg",
            agrees=mc_b <= PAPER_MAX_TILT_DEG["cdsmg-b"],
        )
    )
    if dur is not None:
        for c in (comparisons[0], comparisons[-1]):
            c.note = f"first {dur:g} s of the trajectory only (quick mode)"
    return StageOutput(
        numbers=numbers,
        tables=[
            (
                "Simulated IMU angles along the reference trajectory (max |angle|, deg)",
                ["robot", "cables", "case", "roll", "pitch", "yaw", "tilt", "status"],
                rows,
            ),
            (
                f"Monte Carlo over {n_mc} seeded set-ups with errors: max IMU angle (deg)",
                ["robot", "samples", "failed", "mean", "p95", "max"],
                mc_rows,
            ),
        ],
        figures=[(fig_path, "Fig. 12 analogue: simulated roll, pitch and yaw against time.")],
        comparisons=comparisons,
        notes=[
            "Ideal: the nominal geometry on elastic cables (EA = 1e5 N). Errors: one seeded "
            "draw of set-up errors (exit and anchor points, drum radii, initial cable "
            "lengths) of the size of a careful manual assembly, not fitted to the paper.",
            f"Monte Carlo: {n_mc} further seeded draws of the same errors per robot; the "
            "table gives the distribution of each run's largest IMU angle.",
        ]
        + (
            [f"Quick mode: only the first {dur:g} s of the {traj.duration:g}-s trajectory."]
            if dur is not None
            else []
        ),
    )


# ---------------------------------------------------------------------------- view
TILT_VIEW = ("cdsmg-a", "ideal")
"""The simulated run shown in the second view: the 4-cable platform, which tilts visibly."""


def run_view(ctx: Context) -> StageOutput:

    frames = ctx.settings["view_frames"]
    robot = load_robot("cdsmg-b")
    ws = ctx.shared.get("workspace:cdsmg-b")
    scene = write_view(
        robot,
        ctx.out / "view.html",
        trajectory=reference_trajectory(),
        workspace=ws,
        max_frames=frames,
        title="cdsmg-b, reference trajectory",
    )
    notes = [
        "view.html: cables are coloured by the static tension of each frame (weight only); "
        "the red pointer on the platform shows alpha."
    ]
    links = [("view.html", "Open the interactive 3-D view (cdsmg-b, reference trajectory)")]
    if ws is None:
        notes.append("The workspace stage did not produce a workspace: it is not shown.")
    numbers = {
        "file": "view.html",
        "frames": scene.n_frames,
        "size_bytes": (ctx.out / "view.html").stat().st_size,
        "workspace_shown": ws is not None,
        "tilt_file": None,
    }
    sim = ctx.shared.get("tilt:" + ":".join(TILT_VIEW))
    if sim is not None:
        name = f"view_tilt_{TILT_VIEW[0]}.html"
        tilt_scene = build_scene(
            load_robot(TILT_VIEW[0]),
            sim.position,
            alpha=sim.alpha,
            rotation=sim.rotation,
            times=sim.t,
            tensions=sim.tensions,
            max_frames=frames,
            title=f"{TILT_VIEW[0]} (4 cables), simulated on elastic cables",
        )
        write_html(tilt_scene, ctx.out / name)
        numbers["tilt_file"] = name
        links.append((name, f"Open the simulated 4-cable platform ({TILT_VIEW[0]}) in 3-D"))
        notes.append(
            f"{name}: the tilt experiment's {TILT_VIEW[0]} run, with the simulated pose "
            "(the platform tilts) and the simulated cable tensions."
        )
    else:
        notes.append("The tilt stage did not produce a simulation: its view is not written.")
    return StageOutput(numbers=numbers, links=links, notes=notes)


STAGES = (
    Stage(
        "checks",
        "Transmission and kinematic checks",
        run_checks,
        claims=(("Design self-check tensions (max deviation)", "design \u00a78"),),
    ),
    Stage(
        "workspace",
        "Workspace of the three arrangements (Fig. 6)",
        run_workspace,
        claims=(("Arrangement with the largest WFW (Fig. 6)", PAPER_CLAIMS["largest_wfw"]),),
    ),
    Stage(
        "trajectory",
        "Reference trajectory in joint space",
        run_trajectory,
        claims=(("Reference trajectory wrench-feasible on cdsmg-b", "yes"),),
    ),
    Stage(
        "tilt",
        "Tilt experiment (Fig. 12 analogue)",
        run_tilt,
        claims=(
            ("Max IMU angle, 6 cables (cdsmg-b)", "\u2264 3 deg"),
            ("Max IMU angle, 4 cables (cdsmg-a)", "up to 10 deg"),
        ),
    ),
    Stage("view", "Interactive 3-D view", run_view),
)
"""The study, in order."""
