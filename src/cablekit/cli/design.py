"""``cablekit design optimize|report|space|evaluate``: cable-arrangement design studies."""

from __future__ import annotations

import json
import logging
import sys
from pathlib import Path

import typer

from ..errors import InputError
from ._common import ROBOT_HELP, emit_json, load

HELP = (
    "Design optimisation of the cable arrangement: where to put the exit points and "
    "anchors (persistent, resumable, parallel Optuna studies)."
)

Box6 = tuple[float, float, float, float, float, float]


# Options of the design problem, shared by `optimize` and `evaluate`.
TASK_STEP_OPTION = typer.Option(0.1, "--task-step", help="Task-box grid step (m).")
STEP_OPTION = typer.Option(0.1, "--step", help="WFW grid step (m).")
BOUNDS_OPTION = typer.Option(
    None,
    "--bounds",
    metavar="XMIN XMAX YMIN YMAX ZMIN ZMAX",
    help="WFW grid box (m); default the robot's workspace box.",
)
GAMMA_OPTION = typer.Option(
    None,
    "--gamma",
    metavar="GMIN GMAX",
    help="Pulley moment interval (N m); default -0.5 0.5 (the paper's).",
)
MODEL_OPTION = typer.Option(None, "--model", metavar="full|translational", help="Static model.")


def _objectives(values: list[str]) -> tuple[str, ...]:
    out = []
    for v in values:
        out += [p.strip() for p in v.split(",") if p.strip()]
    if not out:
        raise InputError("--objective: give volume, margin or lock (repeat it for several)")
    return tuple(out)


def _fmt(v) -> str:
    return "-" if v is None else f"{v:.6g}"


class _StderrHandler(logging.Handler):
    """``warning: ...`` lines on the current ``sys.stderr`` (looked up at each record, so
    that a test's captured stream gets them)."""

    def emit(self, record: logging.LogRecord) -> None:
        try:
            sys.stderr.write(f"{record.levelname.lower()}: {record.getMessage()}\n")
        except Exception:  # noqa: BLE001 - logging must not stop the command
            self.handleError(record)


def _configure_logging() -> None:
    """The command line's logging: cablekit's warnings on stderr, one line each; Optuna
    only for errors (a failed trial is recorded with its reason in the study, and the
    console shows no tracebacks). Worker processes take the same settings."""
    import optuna

    optuna.logging.set_verbosity(optuna.logging.ERROR)
    root = logging.getLogger("cablekit")
    if not any(isinstance(h, _StderrHandler) for h in root.handlers):
        root.addHandler(_StderrHandler())
    if root.level == logging.NOTSET:
        root.setLevel(logging.WARNING)


def _space(robot, space: Path | None):
    from ..design.space import compile_space, default_space, load_space

    if space is None:
        return default_space(robot)
    return compile_space(robot, load_space(space))


def register(app: typer.Typer) -> None:
    design = typer.Typer(
        name="design",
        help=HELP,
        no_args_is_help=True,
        add_completion=False,
        pretty_exceptions_enable=False,
    )
    app.add_typer(design, name="design")

    @design.command("optimize", help="Optimise the exit points and anchors of BASE_ROBOT.")
    def optimize_cmd(
        base: str = typer.Argument(..., metavar="BASE_ROBOT", help=ROBOT_HELP),
        out: Path = typer.Option(..., "--out", metavar="DIR", help="Output folder (resumable)."),
        space: Path | None = typer.Option(
            None,
            "--space",
            metavar="SPACE.yaml",
            help="Design space; default: exits on their frame face, anchors on their "
            "platform face, mirror symmetry when the base is symmetric.",
        ),
        objective: list[str] = typer.Option(
            ["volume"],
            "--objective",
            metavar="volume|margin|lock",
            help="Objective to maximise; repeat (or comma-separate) for a Pareto front.",
        ),
        task_box: Box6 | None = typer.Option(
            None,
            "--task-box",
            metavar="XMIN XMAX YMIN YMAX ZMIN ZMAX",
            help="Region that must be wholly feasible (m); default: the home position.",
        ),
        task_step: float = TASK_STEP_OPTION,
        trials: int = typer.Option(
            100,
            "--trials",
            metavar="N",
            help="Size of the study: a rerun with the same --out continues it up to N trials.",
        ),
        workers: int = typer.Option(1, "--workers", metavar="K", help="Worker processes."),
        storage: str | None = typer.Option(
            None,
            "--storage",
            metavar="URL",
            help="Study storage (default journal:///DIR/study.journal, or DIR/study.db made "
            "by an earlier version; postgresql+psycopg://... to share a study between "
            "machines).",
        ),
        study: str | None = typer.Option(
            None, "--study", metavar="NAME", help="Study name (default BASE-OBJECTIVES)."
        ),
        sampler: str | None = typer.Option(
            None,
            "--sampler",
            metavar="cmaes|tpe|nsga2|random",
            help="Default cmaes (one objective), tpe (several).",
        ),
        seed: int = typer.Option(0, "--seed", help="Sampler seed (worker w: seed + 7919 w)."),
        step: float = STEP_OPTION,
        bounds: Box6 | None = BOUNDS_OPTION,
        gamma: tuple[float, float] | None = GAMMA_OPTION,
        model: str | None = MODEL_OPTION,
        lock_measure: str = typer.Option(
            "stiffness",
            "--lock-measure",
            metavar="stiffness|rank",
            help="Lock strength: rotational stiffness (N m/rad) or lock-matrix singular value (m).",
        ),
        no_interference: bool = typer.Option(
            False, "--no-interference", help="Do not require an interference-free task region."
        ),
        length: float = typer.Option(
            1.0, "--length", help="Characteristic length of the capacity margin (m)."
        ),
        scheduler: str | None = typer.Option(
            None,
            "--scheduler",
            metavar="local:N|tcp://HOST:PORT",
            help="Dask cluster for each trial's workspace grid (large grids).",
        ),
        as_json: bool = typer.Option(False, "--json", help="Print the result as JSON."),
    ) -> None:
        from ..design import optimize_design

        _configure_logging()
        robot = load(base)
        options = dict(
            out=out,
            space=_space(robot, space),
            objectives=_objectives(objective),
            trials=trials,
            workers=workers,
            storage=storage,
            study=study,
            sampler=sampler,
            seed=seed,
            task_box=task_box,
            task_step=task_step,
            bounds=bounds,
            step=step,
            gamma=gamma,
            model=model,
            lock_measure=lock_measure,
            interference=not no_interference,
            characteristic_length=length,
            scheduler=scheduler,
            progress=sys.stderr.isatty() and not as_json,
        )
        try:
            result = optimize_design(robot, **options)
        except KeyboardInterrupt:
            print(
                f"interrupted: the finished trials are in the study; run the same command "
                f"again to continue ({out})",
                file=sys.stderr,
            )
            raise
        s = result.summary()
        if as_json:
            emit_json(s)
            return
        c = s["counts"]
        print(f"study {s['study']} in {s['storage']}")
        print(
            f"trials: {s['trials']} finished ({c['complete']} complete, {c['feasible']} "
            f"feasible, {c['failed']} failed)"
        )
        if c.get("running"):
            # Trials of a worker of another machine that died: counted until their
            # heartbeat is stale (a worker of this machine is noticed at once).
            print(
                f"{c['running']} trial(s) still marked running by a worker elsewhere: if it "
                "stopped, the next run retries them once their heartbeat is stale"
            )
        for o in s["objectives"]:
            base_v = s["base_values"].get(o)
            best_v = s["best_values"].get(o)
            print(f"{o}: base {_fmt(base_v)}  best {_fmt(best_v)}")
        if s["best_robot"]:
            print(f"best design (trial {s['best_trial']}): {s['best_robot']}")
        else:
            print("no feasible design yet")
        if s["pareto"]:
            print(f"Pareto front: {len(s['pareto'])} designs in {Path(out) / 'pareto'}")

    @design.command("report", help="Figures of a study folder: history, Pareto, workspaces.")
    def report_cmd(
        out: Path = typer.Argument(..., metavar="DIR", help="A `design optimize` output folder."),
        as_json: bool = typer.Option(False, "--json", help="Print the result as JSON."),
    ) -> None:
        from ..design.report import design_report

        _configure_logging()
        s = design_report(out)
        if as_json:
            emit_json(s)
            return
        for name, path in s["figures"].items():
            print(f"{name}: {path}")
        print(f"report: {s['report']}")

    @design.command("space", help="The design space of a robot: parts, parameters, regions.")
    def space_cmd(
        robot_name: str = typer.Argument(..., metavar="ROBOT", help=ROBOT_HELP),
        space: Path | None = typer.Option(
            None, "--space", metavar="SPACE.yaml", help="Design space; default the robot's."
        ),
        yaml_out: bool = typer.Option(
            False, "--yaml", help="Print the space as a design-space file to start from."
        ),
        as_json: bool = typer.Option(False, "--json", help="Print as JSON."),
    ) -> None:
        from ..design.space import space_to_yaml

        robot = load(robot_name)
        sp = _space(robot, space)
        if yaml_out:
            text = space_to_yaml(sp.spec)
            # The regions this space gives each branch (defaults and symmetry applied). A
            # name that is not printable text (a line break would end the comment) is
            # written as a JSON string.
            ex, an = sp.exit_regions, sp.anchor_regions
            lines = ["# regions (branch: exit box F0 | anchor box F1, m):"]
            for i, n in enumerate(robot.cable_names):
                shown = n if n.isprintable() else json.dumps(n)
                lines.append(f"#   {shown}: {ex[i].tolist()} | {an[i].tolist()}")
            text = "\n".join(lines) + "\n" + text
            sys.stdout.write(text)
            return
        data = {
            "robot": robot.name,
            "dimension": sp.dimension,
            "parameters": list(sp.names),
            "parts": sp.describe(),
            "symmetry": None if sp.plane is None else sp.plane,
            "exit_regions": {
                n: sp.exit_regions[i].tolist() for i, n in enumerate(robot.cable_names)
            },
            "anchor_regions": {
                n: sp.anchor_regions[i].tolist() for i, n in enumerate(robot.cable_names)
            },
        }
        if as_json:
            emit_json(data)
            return
        print(f"{robot.name}: {sp.dimension} parameters")
        for row in data["parts"]:
            print(
                f"  {row['unit']:>8} {row['kind']:<7} branches {','.join(row['branches'])}"
                f"  {len(row['parameters'])} parameters"
            )

    @design.command("evaluate", help="Score a robot's arrangement (volume, margin, lock...).")
    def evaluate_cmd(
        robot_name: str = typer.Argument(..., metavar="ROBOT", help=ROBOT_HELP),
        task_box: Box6 | None = typer.Option(
            None,
            "--task-box",
            metavar="XMIN XMAX YMIN YMAX ZMIN ZMAX",
            help="Region that must be wholly feasible (m); adds its capacity margin.",
        ),
        task_step: float = TASK_STEP_OPTION,
        step: float = STEP_OPTION,
        bounds: Box6 | None = BOUNDS_OPTION,
        gamma: tuple[float, float] | None = GAMMA_OPTION,
        model: str | None = MODEL_OPTION,
        no_interference: bool = typer.Option(
            False, "--no-interference", help="Do not check cable interference."
        ),
        as_json: bool = typer.Option(False, "--json", help="Print as JSON."),
    ) -> None:
        from ..design.objectives import evaluate_design, make_problem
        from ..design.space import compile_space

        robot = load(robot_name)
        # Scoring needs no free parameters: an all-default space over the robot itself.
        problem = make_problem(
            compile_space(robot, {"exits": "fixed", "anchors": "fixed"}),
            ("volume",) + (("margin",) if task_box is not None else ()),
            bounds=bounds,
            step=step,
            task_box=task_box,
            task_step=task_step,
            gamma=gamma,
            model=model,
            interference=not no_interference,
        )
        ev = evaluate_design(problem, robot=robot)
        data = {
            "robot": robot.name,
            "feasible": ev.feasible,
            "constraints": ev.constraints,
            **{k: v for k, v in ev.metrics.items() if k != "seconds"},
        }
        if as_json:
            emit_json(data)
            return
        for k, v in data.items():
            print(f"{k}: {v}")
