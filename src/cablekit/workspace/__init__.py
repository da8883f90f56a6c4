"""Workspace analysis: wrench-feasible, static and wrench-closure workspaces on grids.

The main entry point is :func:`evaluate_workspace`; it returns a
:class:`~cablekit.workspace.result.WorkspaceResult`. The conditions are evaluated by
compiled kernels (:mod:`cablekit.workspace.kernels`) chunk by chunk, in this process or on
a Dask cluster, optionally written to a resumable Zarr store.

Examples
--------
>>> import cablekit as ck
>>> from cablekit.workspace import evaluate_workspace
>>> ws = evaluate_workspace(ck.load_robot("cdsmg-b"), step=0.2)
>>> ws.home_feasible
True
"""

from __future__ import annotations

import math

import numpy as np

from .. import budget as _budget
from ..errors import InputError, ShapeError
from ..model.robot import Robot
from ..spatial import rotation_from_rpy
from .backends import (
    ChunkJob,
    evaluate_job,
    evaluate_positions,
    job_fields,
    open_client,
    run_chunks,
)
from .conditions import CONDITIONS, WorkspaceProblem, build_problem
from .execution import DaskExecutor, InProcess, ZarrStore, executor_for, progress_factory
from .grid import (
    DEFAULT_CHUNK_POINTS,
    DEFAULT_STEP,
    Grid,
    check_chunk_points,
    grid_request,
    grid_shape,
    make_grid,
)
from .hyperplane import facets, hyperplane_margins, lp_feasible, vertex_margins
from .interference import InterferenceResult, interference
from .kernels import REASONS
from .metrics import condition_numbers, orientation_lock_rank
from .options import PAPER_GAMMA, WorkspaceOptions, WrenchSet, default_gamma
from .points import PointsResult, cable_metadata, chunk_job, evaluate_points, read_positions
from .result import BIT_FIELDS, FIELDS, OPTIONAL_FIELDS, WorkspaceResult, field_dtype
from .sag import NOT_UNDER_SAG
from .store import fingerprint

__all__ = [
    "CONDITIONS",
    "DEFAULT_STEP",
    "PAPER_GAMMA",
    "DaskExecutor",
    "InProcess",
    "WorkspaceOptions",
    "WrenchSet",
    "ZarrStore",
    "compute_workspace",
    "default_gamma",
    "REASONS",
    "Grid",
    "InterferenceResult",
    "PointsResult",
    "evaluate_points",
    "read_positions",
    "WorkspaceProblem",
    "WorkspaceResult",
    "build_problem",
    "condition_numbers",
    "ChunkJob",
    "evaluate_job",
    "evaluate_positions",
    "evaluate_workspace",
    "open_client",
    "run_chunks",
    "FIELDS",
    "BIT_FIELDS",
    "facets",
    "hyperplane_margins",
    "interference",
    "lp_feasible",
    "make_grid",
    "orientation_lock_rank",
    "vertex_margins",
]


def _default_bounds(robot: Robot):
    if robot.workspace_bounds is not None:
        return np.asarray(robot.workspace_bounds, dtype=float)
    if robot.frame_bounds is not None:
        return np.asarray(robot.frame_bounds, dtype=float)
    raise InputError(
        f"bounds: {robot.name} declares no workspace or frame box; give bounds explicitly"
    )


def _rotations(robot: Robot, rotation, rotations, rpy):
    given = [a is not None for a in (rotation, rotations, rpy)]
    if sum(given) > 1:
        raise InputError("give one of rotation, rotations or rpy")
    if rpy is not None:
        r = np.asarray(rpy, dtype=float)
        if r.shape[-1:] != (3,) or r.ndim > 2:
            raise InputError(f"rpy: expected shape (3,) or (r, 3), got {r.shape}")
        if not np.all(np.isfinite(r)):
            raise InputError("rpy: expected finite numbers, got NaN or inf")
        rotations = rotation_from_rpy(r.reshape(-1, 3))
    if rotation is not None:
        R = np.asarray(rotation, dtype=float)
        if R.shape != (3, 3):
            raise ShapeError(f"rotation: expected shape (3, 3), got {R.shape}")
        rotations = R[None]
    if rotations is None:
        return None
    R = np.asarray(rotations, dtype=float)
    if R.ndim != 3 or R.shape[1:] != (3, 3) or len(R) < 1:
        raise InputError(f"rotations: expected shape (r, 3, 3), got {R.shape}")
    return list(R)


def evaluate_workspace(
    robot: Robot,
    *,
    bounds=None,
    step=None,
    points=None,
    grid: Grid | None = None,
    wrenches: WrenchSet | None = None,
    options: WorkspaceOptions | None = None,
    executor=None,
    store=None,
    progress=None,
    keep: bool = True,
    chunk_points: int = DEFAULT_CHUNK_POINTS,
    budget: _budget.Budget | None = None,
    rotation=None,
    rotations=None,
    rpy=None,
    condition: str = "feasible",
    model: str | None = None,
    gamma=None,
    wrench_box=None,
    wrench_vertices=None,
    pulley_load: str | None = None,
    gravity: bool = True,
    characteristic_length: float = 1.0,
    margins: bool = True,
    condition_number: bool = False,
    check_interference: bool = False,
    exclude_interference: bool = False,
    lock_rank: bool = False,
    cable_model: str | None = None,
    sag_solve: str | None = None,
    resume: bool = False,
    force: bool = False,
    scheduler: str | None = None,
    client=None,
) -> WorkspaceResult:
    """Evaluate a workspace condition on a regular grid of positions.

    The evaluation takes its settings as option objects (``wrenches``, ``options``) and its
    collaborators as objects (``executor``, ``store``, ``progress``); the keywords after
    ``rpy`` are the same settings one by one (each builds the matching object; giving both
    a keyword and its object is an error).

    Parameters
    ----------
    robot : Robot
    bounds : array_like, shape (6,) or (3, 2), optional
        ``[xmin, xmax, ymin, ymax, zmin, zmax]`` (m); default ``robot.workspace_bounds``
        (design section 8 for the CDSMG).
    step : float or sequence of 3 float, optional
        Grid step (m), one for every axis or one per axis (x, y, z); default 0.1 (unless
        ``points`` is given). Points at ``min + k * step``.
    points : sequence of 3 int, optional
        Points per axis instead of a step: ``numpy.linspace(min, max, n)``, end points
        included (see :mod:`cablekit.workspace.grid`).
    grid : Grid, optional
        A prepared grid (instead of bounds, step, points and chunk_points; not with them).
    wrenches : WrenchSet, optional
        The added wrenches of the ``feasible`` condition (default: the paper's pulley
        moments for a robot with a loop, :data:`~cablekit.workspace.options.PAPER_GAMMA`).
    options : WorkspaceOptions, optional
        The condition, the static model and what is computed per point.
    executor : InProcess or DaskExecutor, optional
        Where the chunks run (default in this process).
    store : path-like or ZarrStore, optional
        Write a Zarr store chunk by chunk (see :mod:`cablekit.workspace.store`); a path is
        ``ZarrStore(path, resume=resume)``.
    progress : bool, callable or None
        A progress bar on stderr (None: when stderr is a terminal), or a factory
        ``total -> bar`` (see :func:`~cablekit.workspace.execution.progress_factory`).
    keep : bool
        Keep the per-point fields in memory. With False the result holds the mask and the
        reason codes only (1 byte per point each, for grids too large for memory; the
        fields still go to the store).
    chunk_points : int
        Target points per chunk.
    budget : Budget, optional
        Limits of the work (:mod:`cablekit.budget`): the points and the memory they need
        (the kept fields, the mask and the reason codes, one chunk's scratch) are checked
        before anything is allocated. Default from the environment.
    rotation : array_like, shape (3, 3), optional
        Fixed orientation (robots without an orientation lock).
    rotations : array_like, shape (r, 3, 3), optional
        A set of orientations: a position is inside when it is inside for all of them.
    rpy : array_like, shape (3,) or (r, 3), optional
        The same, as roll-pitch-yaw angles (rad).
    condition, model, margins, condition_number : optional
        The fields of :class:`WorkspaceOptions`.
    characteristic_length : float, optional
        L (m) of the capacity margin's metric (:class:`WorkspaceOptions`).
    check_interference, exclude_interference, lock_rank : bool, optional
        The fields of :class:`WorkspaceOptions` (``check_interference`` is its
        ``interference``).
    cable_model, sag_solve : str, optional
        The fields of :class:`WorkspaceOptions`. ``cable_model`` defaults to the robot's
        (``statics.cable_model``); with ``catenary`` the positions are tested with sagging
        cables (:mod:`cablekit.workspace.sag`, ``sag_solve`` ``approximate`` or
        ``exact``), chunk by chunk like the straight test, and the result holds the
        reason and the tension margin only (``settings['not_computed']``).
    gamma, wrench_box, wrench_vertices, pulley_load, gravity : optional
        The fields of :class:`WrenchSet` (``gamma``: shape (2,) (N m); ``wrench_box``:
        shape (2, 6); ``wrench_vertices``: shape (K, 6), in F0 (N, N m); ``gravity``:
        include the weight); the ``feasible`` condition only (an error with the others).
        A component outside the robot's static model (a moment on a point mass) is
        refused.
    resume : bool
        Continue a partial store (with a path as ``store``).
    force : bool
        Replace a store written earlier by cablekit for other settings (with a path as
        ``store``; anything else at the path is refused before computing).
    scheduler : str, optional
        ``'local:N'`` or ``'tcp://HOST:PORT'``: a :class:`DaskExecutor` for the run.
    client : dask.distributed.Client, optional
        An existing client: ``DaskExecutor(client)``.

    Returns
    -------
    WorkspaceResult

    Raises
    ------
    InputError, ShapeError
        Bad bounds, step, wrench set, orientation or options, or a keyword that would be
        ignored (the message names the argument). Singular poses are not errors: they are
        outside with reason 1.
    BudgetError
        A grid with more points or more memory than the budget allows.
    """
    if not isinstance(robot, Robot):
        raise InputError(f"robot: expected a Robot (see cablekit.load_robot), got {robot!r}")
    wrenches = _one_source(
        wrenches,
        WrenchSet,
        "wrenches",
        {"gamma": gamma, "box": wrench_box, "vertices": wrench_vertices,
         "pulley_load": pulley_load, "gravity": gravity},
        {"box": "wrench_box", "vertices": "wrench_vertices"},
    )  # fmt: skip
    options = _one_source(
        options,
        WorkspaceOptions,
        "options",
        {"condition": condition, "model": model, "characteristic_length": characteristic_length,
         "margins": margins, "condition_number": condition_number,
         "interference": check_interference, "exclude_interference": exclude_interference,
         "lock_rank": lock_rank, "cable_model": cable_model, "sag_solve": sag_solve},
        {"interference": "check_interference"},
    )  # fmt: skip
    if executor is not None and (scheduler is not None or client is not None):
        raise InputError("give executor, or scheduler / client, not both")
    executor = executor_for(scheduler, client) if executor is None else executor
    if not (hasattr(executor, "run") and hasattr(executor, "__enter__")):
        raise InputError(f"executor: expected InProcess() or DaskExecutor(...), got {executor!r}")
    if isinstance(store, ZarrStore):
        if resume:
            raise InputError("resume: give it to the ZarrStore (ZarrStore(path, resume=True))")
        if force:
            raise InputError("force: give it to the ZarrStore (ZarrStore(path, force=True))")
    elif store is not None:
        store = ZarrStore(store, resume=bool(resume), force=bool(force))
    elif resume:
        raise InputError("resume: needs a store (--out) to resume from")
    elif force:
        raise InputError("force: replaces a store (--out); none was given")
    Rs = _rotations(robot, rotation, rotations, rpy)
    request = None
    if grid is not None:
        if not isinstance(grid, Grid):
            raise InputError(f"grid: expected a Grid (see make_grid), got {grid!r}")
        ignored = [
            name
            for name, given in (
                ("bounds", bounds is not None),
                ("step", step is not None),
                ("points", points is not None),
                ("chunk_points", chunk_points != DEFAULT_CHUNK_POINTS),
            )
            if given
        ]
        if ignored:
            raise InputError(
                f"grid: given with {', '.join(ignored)}, which the grid already fixes; "
                "give one or the other"
            )
    else:
        b, step, shape = grid_shape(
            _default_bounds(robot) if bounds is None else bounds, step, points=points
        )
        if bounds is None:
            box = ", ".join(f"{v:g}" for v in b.ravel())
            how = (
                _budget.given(points=list(shape))
                if points is not None
                else _budget.given(step=step if isinstance(step, float) else list(step))
            )
            request = f"{how} over {robot.name}'s workspace box [{box}]"
        else:
            request = grid_request(b, step, points=None if points is None else shape)
        chunk_points = check_chunk_points(chunk_points)
        # The points and the memory they need, refused before the grid's axes are made.
        fields = job_fields(
            options.margins, options.condition_number, options.interference, options.lock_rank
        )
        count = math.prod(float(n) for n in shape)
        _budget.check(
            count,
            what="points",
            given=request,
            bytes_each=_point_bytes(fields, keep),
            fixed_bytes=min(count, chunk_points) * _point_bytes(fields, True, scratch=True),
            budget=budget,
        )
        grid = make_grid(b, step, points=points, chunk_points=chunk_points, budget=budget)
    return compute_workspace(
        robot,
        grid,
        wrenches=wrenches,
        options=options,
        rotations=Rs,
        executor=executor,
        store=store,
        progress=progress,
        keep=keep,
        budget=budget,
        request=request,
    )


def _one_source(obj, cls, name: str, keywords: dict, spelling: dict):
    """``obj``, or a ``cls`` built from ``keywords``; refuse keywords given with ``obj``."""
    if obj is None:
        return cls(**keywords)
    if not isinstance(obj, cls):
        raise InputError(f"{name}: expected a {cls.__name__}, got {obj!r}")
    defaults = cls()
    given = [
        spelling.get(k, k)
        for k, v in keywords.items()
        if v is not getattr(defaults, k)
        and not (np.ndim(v) == 0 and np.ndim(getattr(defaults, k)) == 0
                 and v == getattr(defaults, k))
    ]  # fmt: skip
    if given:
        raise InputError(
            f"{name}: given together with {', '.join(given)}; set them in the "
            f"{cls.__name__} instead"
        )
    return obj


def compute_workspace(
    robot: Robot,
    grid: Grid,
    *,
    wrenches: WrenchSet | None = None,
    options: WorkspaceOptions | None = None,
    rotations=None,
    executor=None,
    store: ZarrStore | None = None,
    progress=None,
    keep: bool = True,
    budget: _budget.Budget | None = None,
    request: str | None = None,
) -> WorkspaceResult:
    """The workspace of ``robot`` on ``grid`` from option objects and collaborators.

    See :func:`evaluate_workspace` for the arguments; ``rotations`` is a list of (3, 3)
    arrays or None, ``executor`` an :class:`InProcess` or :class:`DaskExecutor` (default in
    this process), ``store`` a :class:`ZarrStore` or None, ``request`` how the grid was
    asked for (for the budget's message).

    Parameters
    ----------
    robot : Robot
    grid : Grid
        The grid of positions (:func:`cablekit.workspace.grid.make_grid`).
    wrenches : WrenchSet, optional
        The added wrenches (:func:`evaluate_workspace`).
    options : WorkspaceOptions, optional
        The condition and what is computed (:func:`evaluate_workspace`).
    rotations : list of ndarray, shape (3, 3), optional
        A set of orientations: a position is inside when it is inside for all of them.
    executor : InProcess or DaskExecutor, optional
        Where the chunks run (default in this process).
    store : ZarrStore, optional
        Write a Zarr store chunk by chunk.
    progress : bool, callable or None
        As :func:`evaluate_workspace`.
    keep : bool
        Keep the per-point fields in memory (:func:`evaluate_workspace`).
    budget : Budget, optional
        Limits of the work (:func:`evaluate_workspace`).
    request : str, optional
        How the grid was asked for, in the budget's message.
    """
    wrenches = WrenchSet() if wrenches is None else wrenches
    options = WorkspaceOptions() if options is None else options
    executor = InProcess() if executor is None else executor
    bar_for = progress_factory(progress)
    o = options
    job = chunk_job(robot, wrenches, o, rotations, budget)
    if o.lock_rank and not robot.parallelograms:
        raise InputError(f"lock_rank: {robot.name} declares no parallelograms")
    points = grid.size
    _budget.check(
        points,
        what="points",
        given=request or grid.request(),
        bytes_each=_point_bytes(job.fields, keep),
        fixed_bytes=min(points, math.prod(grid.chunk_shape))
        * _point_bytes(job.fields, True, scratch=True),
        budget=budget,
    )
    settings = _settings(robot, wrenches, o, rotations)
    if job.interference:
        home = robot.home_position[None]
        settings["pair_index"] = interference(robot, home).pair_index.tolist()
        settings["cable_names"] = list(robot.cable_names)
    model_name = o.model or robot.static_model
    cables = cable_metadata(robot, o, job)
    if job.sag is not None:
        settings.update(_sag_settings(robot))
    meta = {
        "robot": robot.name,
        "condition": o.condition,
        "model": model_name,
        **cables,
        **grid.definition(),
        "settings": settings,
        "home_position": np.asarray(robot.home_position).tolist(),
        # The stored fields are part of the fingerprint: resuming with other fields would
        # leave the chunks of one run without the other run's fields.
        "fields": list(job.fields),
    }
    arrays = {"reason": np.empty(grid.shape, dtype=np.int8)}
    if keep:
        for f in job.fields:
            arrays[f] = np.empty(grid.shape, dtype=field_dtype(f))

    def put(k, a):
        sl = grid.chunk_slices(k)
        for name, v in a.items():
            if name in arrays:
                arrays[name][sl] = v

    chunk_store = None
    todo = list(range(grid.n_chunks))
    if store is not None:
        chunk_store = store.open(grid, job.fields, meta, fingerprint(job.problems[0], grid, meta))
        done = chunk_store.done_chunks()
        for k in sorted(done):
            put(k, chunk_store.read_chunk(k))
        todo = [k for k in todo if k not in done]

    bar = bar_for(_points_in(todo, grid))

    def on_chunk(k, a):
        if chunk_store is not None:
            chunk_store.write(k, a)
        put(k, a)
        bar.advance(len(a["reason"].reshape(-1)))

    with bar, executor as ex:
        ex.run(job, grid, todo, on_chunk)
    reason = arrays["reason"]
    result = WorkspaceResult(
        robot=robot.name,
        condition=o.condition,
        model=model_name,
        **cables,
        grid=grid,
        mask=reason == 0,
        reason=reason,
        settings=settings,
        home_position=np.asarray(robot.home_position, dtype=float),
        **{f: arrays.get(f) for f in OPTIONAL_FIELDS},
    )
    if chunk_store is not None:
        chunk_store.finish(result.summary())
    return result


def _settings(robot, wrenches: WrenchSet, o: WorkspaceOptions, rotations) -> dict:
    """The settings a result and a store record (part of a store's fingerprint)."""
    return {
        "gamma": None if o.condition != "feasible" else wrenches.gamma_interval(robot),
        "wrench_box": None if wrenches.box is None else wrenches.box.tolist(),
        "wrench_vertices": None if wrenches.vertices is None else wrenches.vertices.tolist(),
        "rotations": None if rotations is None else [R.tolist() for R in rotations],
        "pulley_load": wrenches.pulley_load or robot.pulley_load,
        **({} if wrenches.gravity else {"gravity": False}),
        "characteristic_length": float(o.characteristic_length),
        "tension_limits": robot.tension_limits.tolist(),
        "motor_torque_limit": robot.motor_torque_limit.tolist(),
        "exclude_interference": o.exclude_interference,
    }


def _sag_settings(robot) -> dict:
    """What the test with sag leaves out (docs/cable-models.md): the fields it does not
    define, and the motor-torque limits where the robot declares them."""

    out = {"not_computed": list(NOT_UNDER_SAG)}
    if np.isfinite(np.asarray(robot.motor_torque_limit, dtype=float)).any():
        out["not_checked"] = ["motor_torque"]
    return out


def _point_bytes(fields, keep: bool, *, scratch: bool = False) -> int:
    """Memory per grid point: the reason code and the mask, plus the kept fields; a chunk's
    scratch adds the positions (3 float64) and the kernels' per-point work arrays."""
    n = 2 + (sum(np.dtype(field_dtype(f)).itemsize for f in fields) if keep else 0)
    if scratch:
        n += 3 * 8 + 8 * 8
    return n


def _points_in(chunks, grid: Grid) -> int:
    total = 0
    for k in chunks:
        sx, sy, _ = grid.chunk_slices(k)
        total += (sx.stop - sx.start) * (sy.stop - sy.start) * len(grid.z)
    return total
