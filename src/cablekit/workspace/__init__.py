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
from ..progress import ProgressBar
from .backends import (
    ChunkJob,
    _parse_scheduler,
    evaluate_job,
    evaluate_positions,
    open_client,
    run_chunks,
)
from .conditions import CONDITIONS, WorkspaceProblem, build_problem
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
from .result import BIT_FIELDS, FIELDS, OPTIONAL_FIELDS, WorkspaceResult, field_dtype

__all__ = [
    "CONDITIONS",
    "REASONS",
    "Grid",
    "InterferenceResult",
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
    from ..spatial import rotation_from_rpy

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
    step: float = DEFAULT_STEP,
    grid: Grid | None = None,
    condition: str = "feasible",
    model: str | None = None,
    gamma=None,
    wrench_box=None,
    wrench_vertices=None,
    rotation=None,
    rotations=None,
    rpy=None,
    pulley_load: str | None = None,
    characteristic_length: float = 1.0,
    margins: bool = True,
    condition_number: bool = False,
    check_interference: bool = False,
    exclude_interference: bool = False,
    lock_rank: bool = False,
    store=None,
    resume: bool = False,
    force: bool = False,
    scheduler: str | None = None,
    client=None,
    progress: bool | None = None,
    keep: bool = True,
    chunk_points: int = DEFAULT_CHUNK_POINTS,
    budget: _budget.Budget | None = None,
) -> WorkspaceResult:
    """Evaluate a workspace condition on a regular grid of positions.

    Parameters
    ----------
    robot : Robot
    bounds : array_like, shape (6,) or (3, 2), optional
        ``[xmin, xmax, ymin, ymax, zmin, zmax]`` (m); default ``robot.workspace_bounds``
        (design section 8 for the CDSMG).
    step : float
        Grid step (m), default 0.1. Points at ``min + k * step``.
    grid : Grid, optional
        A prepared grid (instead of bounds and step; not both).
    condition : {'feasible', 'static', 'closure'}
    model : {'full', 'translational'}, optional
        Static model (default the robot's).
    gamma : array_like, shape (2,), optional
        Pulley moment interval (N m); default the paper's [-0.5, 0.5] with a loop, 0
        without. ``gamma``, ``wrench_box`` and ``wrench_vertices`` apply to the
        ``feasible`` condition only (an error with the others).
    wrench_box : array_like, shape (2, 6), optional
        Bounds of an added wrench [fx, fy, fz, mx, my, mz] in F0 (N, N m).
    wrench_vertices : array_like, shape (K, 6), optional
        Vertices of an added wrench polytope.
    rotation : array_like, shape (3, 3), optional
        Fixed orientation (robots without an orientation lock).
    rotations : array_like, shape (r, 3, 3), optional
        A set of orientations: a position is inside when it is inside for all of them.
    rpy : array_like, shape (3,) or (r, 3), optional
        The same, as roll-pitch-yaw angles (rad).
    pulley_load : {'platform', 'environment'}, optional
    characteristic_length : float
        L (m) of the capacity margin (default 1 m).
    margins : bool
        Compute the capacity margins (the tension margin is always computed).
    condition_number : bool
        Also compute the condition number of W.
    check_interference : bool
        Also check cable-cable and cable-platform interference.
    exclude_interference : bool
        Remove interfering positions from the mask (reason 4); implies the check.
    lock_rank : bool
        Also compute the orientation-lock rank of the parallelograms (design section 4).
    store : path-like, optional
        Write a Zarr store chunk by chunk (see :mod:`cablekit.workspace.store`).
    resume : bool
        Continue a partial store.
    force : bool
        Replace a store written earlier by cablekit for other settings (anything else at
        ``store`` is refused before computing).
    scheduler : str, optional
        ``'local:N'`` or ``'tcp://HOST:PORT'`` to compute on Dask.
    client : dask.distributed.Client, optional
        An existing client (instead of ``scheduler``; not both).
    progress : bool, optional
        Show a progress bar on stderr (default: when stderr is a terminal).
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

    Returns
    -------
    WorkspaceResult

    Raises
    ------
    InputError, ShapeError
        Bad bounds, step, wrench set, orientation or options (the message names the
        argument). Singular poses are not errors: they are outside with reason 1.
    BudgetError
        A grid with more points or more memory than the budget allows.
    """
    if not isinstance(robot, Robot):
        raise InputError(f"robot: expected a Robot (see cablekit.load_robot), got {robot!r}")
    if grid is not None and bounds is not None:
        raise InputError("give bounds (and step) or grid, not both")
    if grid is not None and not isinstance(grid, Grid):
        raise InputError(f"grid: expected a Grid (see make_grid), got {grid!r}")
    chunk_points = check_chunk_points(chunk_points)
    if grid is None:
        b, step, shape = grid_shape(_default_bounds(robot) if bounds is None else bounds, step)
        points, request = math.prod(shape), grid_request(b, step)
        if bounds is None:
            box = ", ".join(f"{v:g}" for v in b.ravel())
            request = f"{_budget.given(step=step)} over {robot.name}'s workspace box [{box}]"
    else:
        points, request = grid.size, _budget.given(grid=f"of {grid.size} points")
    if client is not None and scheduler is not None:
        raise InputError("give scheduler or client, not both")
    _parse_scheduler(scheduler)  # its form, before any work
    Rs = _rotations(robot, rotation, rotations, rpy)
    kw = dict(
        condition=condition,
        model=model,
        gamma=gamma,
        wrench_box=wrench_box,
        wrench_vertices=wrench_vertices,
        pulley_load=pulley_load,
        characteristic_length=characteristic_length,
    )
    problems = tuple(build_problem(robot, rotation=R, **kw) for R in (Rs or [None]))
    exclude_interference = bool(exclude_interference)
    job = ChunkJob(
        problems=problems,
        margins=bool(margins),
        condition_number=bool(condition_number),
        robot=robot,
        rotations=None if Rs is None else tuple(Rs),
        interference=bool(check_interference or exclude_interference),
        exclude_interference=exclude_interference,
        lock_rank=bool(lock_rank),
    )
    if lock_rank and not robot.parallelograms:
        raise InputError(f"lock_rank: {robot.name} declares no parallelograms")
    per_point = _point_bytes(job.fields, keep)
    _budget.check(
        points,
        what="points",
        given=request,
        bytes_each=per_point,
        fixed_bytes=min(points, chunk_points) * _point_bytes(job.fields, True, scratch=True),
        budget=budget,
    )
    if grid is None:
        grid = make_grid(b, step, chunk_points=chunk_points, budget=budget)
    model_name = model or robot.static_model
    settings = {
        "gamma": None if condition != "feasible" else _gamma_setting(robot, gamma),
        "wrench_box": None if wrench_box is None else np.asarray(wrench_box).tolist(),
        "wrench_vertices": None
        if wrench_vertices is None
        else np.asarray(wrench_vertices).tolist(),
        "rotations": None if Rs is None else [R.tolist() for R in Rs],
        "pulley_load": pulley_load or robot.pulley_load,
        "characteristic_length": float(characteristic_length),
        "tension_limits": robot.tension_limits.tolist(),
        "motor_torque_limit": robot.motor_torque_limit.tolist(),
        "exclude_interference": exclude_interference,
    }
    if job.interference:
        from .interference import interference as _itf

        settings["pair_index"] = _itf(robot, robot.home_position[None]).pair_index.tolist()
        settings["cable_names"] = list(robot.cable_names)
    meta = {
        "robot": robot.name,
        "condition": condition,
        "model": model_name,
        "method": problems[0].method,
        "bounds": grid.bounds.tolist(),
        "step": grid.step,
        "settings": settings,
        "home_position": np.asarray(robot.home_position).tolist(),
        # The stored fields are part of the fingerprint: resuming with other fields would
        # leave the chunks of one run without the other run's fields.
        "fields": list(job.fields),
    }
    fields = job.fields
    arrays = {"reason": np.empty(grid.shape, dtype=np.int8)}
    if keep:
        for f in fields:
            arrays[f] = np.empty(grid.shape, dtype=field_dtype(f))

    def put(k, a):
        sl = grid.chunk_slices(k)
        for name, v in a.items():
            if name in arrays:
                arrays[name][sl] = v

    chunk_store = None
    todo = list(range(grid.n_chunks))
    if store is not None:
        from .store import ChunkStore, fingerprint

        chunk_store = ChunkStore(
            store,
            grid,
            fields,
            meta,
            fingerprint(problems[0], grid, meta),
            resume=resume,
            force=force,
        )
        done = chunk_store.done_chunks()
        for k in sorted(done):
            put(k, chunk_store.read_chunk(k))
        todo = [k for k in todo if k not in done]
    elif resume:
        raise InputError("resume: needs a store (--out) to resume from")

    bar = ProgressBar("workspace", _points_in(todo, grid), unit="points", enabled=progress)

    def on_chunk(k, a):
        if chunk_store is not None:
            chunk_store.write(k, a)
        put(k, a)
        bar.advance(len(a["reason"].reshape(-1)))

    with bar:
        if client is not None:
            run_chunks(job, grid, todo, on_chunk, client=client)
        else:
            with open_client(scheduler) as cl:
                run_chunks(job, grid, todo, on_chunk, client=cl)
    reason = arrays["reason"]
    result = WorkspaceResult(
        robot=robot.name,
        condition=condition,
        model=model_name,
        method=problems[0].method,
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


def _gamma_setting(robot, gamma):
    if gamma is None:
        return [-0.5, 0.5] if robot.has_loop else [0.0, 0.0]
    return np.asarray(gamma, dtype=float).ravel().tolist()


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
