"""Evaluation of positions and of grid chunks: in-process, or on a Dask cluster.

:func:`evaluate_positions` runs the compiled kernel of a :class:`WorkspaceProblem` on an
array of positions. :func:`run_chunks` evaluates the chunks of a grid and hands each result
to a callback as soon as it is ready (the store writes it, the result object assembles it);
with a Dask client the chunks run on the workers, at most ``2 x workers`` in flight so that
memory stays bounded, and come back to the calling process, which alone writes.

Scheduler strings: ``None`` or ``"local"`` (in this process, parallel over the cores by
Numba), ``"local:N"`` (a ``dask.distributed.LocalCluster`` of N worker processes, one thread
each, started and closed here), ``"tcp://HOST:PORT"`` (a running scheduler).
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from urllib.parse import urlsplit

import numpy as np

from ..budget import check_workers, label
from ..errors import InputError, ShapeError, require
from ..kernels.batch import run_threads
from ..kernels.reference import coordinate_extent
from ..kernels.routing import routed_units
from ..kernels.status import Status
from ..kernels.tolerances import CLOSURE_TOLERANCE
from ..processes import main_not_reimported
from .conditions import WorkspaceProblem, reference_wrench_matrix
from .grid import Grid
from .hyperplane import lp_feasible
from .interference import interference
from .kernels import LANES, complements, hyperplane_kernel, square_kernel
from .metrics import condition_numbers, orientation_lock_rank
from .result import field_dtype
from .sag import evaluate_sag_job

__all__ = [
    "evaluate_positions",
    "evaluate_job",
    "ChunkJob",
    "run_chunks",
    "open_client",
    "MARGIN_NAMES",
    "INTERFERENCE",
]

MARGIN_NAMES = ("margin", "force_margin", "moment_margin", "tension_margin")
INTERFERENCE = int(Status.INTERFERENCE)  # reason code when interfering poses are excluded


def evaluate_positions(problem: WorkspaceProblem, positions, *, margins: bool = True) -> dict:
    """Evaluate a condition at positions.

    Parameters
    ----------
    problem : WorkspaceProblem
    positions : array_like, shape (N, 3) (m)
    margins : bool
        Compute the capacity margins. The tension margin is always given; with False, where
        the verdict was settled early it is a bound with the verdict's sign: a lower bound
        inside (a redundant robot's pose proved inside by a certificate of
        :mod:`cablekit.workspace.certificate`), an upper bound outside (the first facet
        every pose of a block violates).

    Returns
    -------
    dict
        ``reason`` (N,) int8 (0 inside; a :class:`~cablekit.kernels.status.Status` code,
        see :data:`cablekit.workspace.kernels.REASONS`),
        ``mask`` (N,) bool, and ``margin``, ``force_margin``, ``moment_margin`` (when
        ``margins``) and ``tension_margin``, each (N,) float64.

    Raises
    ------
    ShapeError, InputError
        ``positions`` not of shape (N, 3), or not finite.
    """
    P = np.ascontiguousarray(positions, dtype=float)
    if not P.flags.writeable:
        # Numba types a read-only array apart: a frozen result's positions would compile
        # the whole kernel a second time (seconds), where the copy costs 24 bytes a pose.
        P = P.copy()
    if P.ndim != 2 or P.shape[1] != 3:
        raise ShapeError(f"positions: expected shape (N, 3) (m), got {P.shape}")
    # A finite sum has finite terms (inf - inf and NaN give NaN): one pass in most cases.
    if not np.isfinite(P.sum()) and not np.isfinite(P).all():
        raise InputError("positions: expected finite numbers (m), got NaN or inf")
    N = P.shape[0]
    reason = np.empty(N, dtype=np.int8)
    out = np.empty((N, 4))
    pr = problem
    extent = coordinate_extent(pr.exit_points, pr.anchors)
    U, F, wrap_out = _routed(pr, P, extent)
    if pr.square:
        kernel = square_kernel
        args = (
            pr.exit_points,
            pr.anchors,
            pr.loop_term,
            pr.rows,
            pr.moment_rows,
            pr.lo,
            pr.hi,
            pr.required,
            pr.torque_matrix,
            pr.torque_limit,
            pr.length,
            extent,
        )
    else:
        kernel = hyperplane_kernel
        args = (
            pr.exit_points,
            pr.anchors,
            pr.loop_term,
            pr.rows,
            pr.moment_rows,
            pr.lo,
            pr.hi,
            pr.required,
            pr.is_box,
            pr.box_center,
            pr.box_radius,
            pr.combos,
            complements(pr.combos, pr.n_cables),
            pr.length,
            extent,
        )

    routed = U is not None

    def run(a, b):
        u, f = (U[a:b], F[a:b]) if routed else (U, F)
        kernel(P[a:b], *args, u, f, margins, reason[a:b], out[a:b])

    # The kernels are sequential and release the GIL: blocks of whole lane groups run on
    # threads, which compiles in half the time of parallel=True (bench_first_run.py); eight
    # blocks per thread, taken by whichever thread is free, keep both cores busy when
    # other work slows one of them.
    run_threads(run, N, align=LANES, min_items=4 * LANES, pieces=8)
    if not pr.square and pr.torque_limited:
        _torque_check_lp(pr, P, reason)
    if wrap_out is not None:
        # A wrap beyond a pulley's range: the cable cannot take that path (a kinematic
        # limit, as in inverse kinematics), so the position is not in the workspace.
        reason[(reason == 0) & wrap_out] = Status.UNREACHABLE
    if pr.condition == "closure":
        # Closure needs a strictly positive margin of the unit tension box; a pose that
        # fails it has no limits to break (the box is [0, 1]): its reason is no-closure.
        fail = ((reason == 0) & (out[:, 3] <= CLOSURE_TOLERANCE)) | (
            reason == Status.TENSION_LIMITS
        )
        reason[fail] = Status.NO_CLOSURE
    res = {"reason": reason, "mask": reason == 0}
    names = MARGIN_NAMES if margins else MARGIN_NAMES[3:]
    for name in names:
        res[name] = out[:, MARGIN_NAMES.index(name)]
    return res


def _routed(pr: WorkspaceProblem, P, extent):
    """Free directions (N, m, 3), pose flags (N,) and wraps beyond the range (N,) over the
    exit pulleys (:mod:`cablekit.kernels.routing`); None without them (the kernels then
    compile and run the straight-branch code only)."""
    if pr.exit_pulleys is None:
        return None, None, None
    return routed_units(P, pr.anchors, pr.exit_points, pr.exit_pulleys, extent)


def _torque_check_lp(pr: WorkspaceProblem, P, reason) -> None:
    """Motor-torque limits for redundant W: an LP per pose that passed the tension test."""
    idx = np.flatnonzero(reason == 0)
    for s in range(0, len(idx), 4096):
        sel = idx[s : s + 4096]
        Ws = reference_wrench_matrix(pr, P[sel])
        for k, W in zip(sel, Ws, strict=True):
            if not lp_feasible(
                W,
                pr.lo,
                pr.hi,
                pr.required,
                torque_matrix=pr.torque_matrix,
                torque_limit=pr.torque_limit,
            ):
                reason[k] = Status.MOTOR_TORQUE


@dataclass(frozen=True, eq=False)
class ChunkJob:
    """What to compute on every chunk (picklable: it travels to Dask workers).

    Attributes
    ----------
    problems : tuple of WorkspaceProblem
        One per platform orientation; a position is inside when it is inside for all.
    margins : bool
    condition_number : bool
    robot : Robot or None
        Needed for the interference check.
    rotations : tuple of ndarray (3, 3) or None
    interference : bool
    exclude_interference : bool
        Interfering positions leave the workspace (reason 4).
    lock_rank : bool
        Compute the orientation-lock rank (needs ``robot``).
    sag : SagJob or None
        Catenary cables: the test with sag (:mod:`cablekit.workspace.sag`) instead of the
        compiled straight one; it gives the reason and the tension margin (``margins``
        and ``condition_number`` are then False). None: straight cables.
    """

    problems: tuple
    margins: bool = True
    condition_number: bool = False
    robot: object = None
    rotations: tuple | None = None
    interference: bool = False
    exclude_interference: bool = False
    lock_rank: bool = False
    sag: object = None

    @property
    def fields(self) -> tuple[str, ...]:
        return job_fields(self.margins, self.condition_number, self.interference, self.lock_rank)


def job_fields(
    margins: bool, condition_number: bool, interference: bool, lock_rank: bool
) -> tuple[str, ...]:
    """The per-point fields an evaluation with these options computes, in store order.

    Parameters
    ----------
    margins, condition_number, interference, lock_rank : bool
        The options of :class:`~cablekit.workspace.options.WorkspaceOptions`.
    """
    out = MARGIN_NAMES if margins else MARGIN_NAMES[3:]
    if condition_number:
        out = out + ("condition_number",)
    if interference:
        out = out + ("cable_pairs", "platform_branches")
    if lock_rank:
        out = out + ("lock_rank",)
    return out


def evaluate_job(job: ChunkJob, positions) -> dict:
    """Evaluate a :class:`ChunkJob` at positions (N, 3): reason (N,) int8 and the fields.

    Parameters
    ----------
    job : ChunkJob
        The problems, the sag test and the fields to compute.
    positions : array_like, shape (N, 3)
        Positions P (m).

    Returns
    -------
    dict of str -> ndarray, shape (N,)
        ``reason`` and the job's fields.
    """
    res = None
    if job.sag is not None:
        res = evaluate_sag_job(job.sag, positions)
    for pr in () if job.sag is not None else job.problems:
        r = evaluate_positions(pr, positions, margins=job.margins)
        if res is None:
            res = r
            continue
        first = (res["reason"] == 0) & (r["reason"] != 0)
        res["reason"] = np.where(first, r["reason"], res["reason"]).astype(np.int8)
        for name in MARGIN_NAMES:
            if name in r:
                res[name] = np.minimum(res[name], r[name])
    if job.condition_number:
        cn = condition_numbers(job.problems[0], positions)
        for pr in job.problems[1:]:
            cn = np.maximum(cn, condition_numbers(pr, positions))
        res["condition_number"] = cn
    if job.interference:
        pairs = np.zeros(len(positions), dtype=np.uint64)
        plat = np.zeros(len(positions), dtype=np.uint64)
        for R in job.rotations or (None,):
            it = interference(job.robot, positions, R)
            pairs |= it.pairs
            plat |= it.platform
        res["cable_pairs"] = pairs
        res["platform_branches"] = plat
        if job.exclude_interference:
            hit = (res["reason"] == 0) & ((pairs != 0) | (plat != 0))
            res["reason"] = np.where(hit, np.int8(INTERFERENCE), res["reason"]).astype(np.int8)
    if job.lock_rank:
        res["lock_rank"] = orientation_lock_rank(job.robot, positions).astype(np.int8)
    res["mask"] = res["reason"] == 0
    return res


def _chunk_task(job: ChunkJob, grid: Grid, k: int):
    res = evaluate_job(job, grid.chunk_positions(k))
    sx, sy, sz = grid.chunk_slices(k)
    shape = (sx.stop - sx.start, sy.stop - sy.start, sz.stop - sz.start)
    out = {"reason": res["reason"].reshape(shape)}
    for name in job.fields:
        out[name] = res[name].astype(field_dtype(name), copy=False).reshape(shape)
    return k, out


def _parse_scheduler(scheduler: str | None):
    if scheduler is None or scheduler == "local":
        return None, None
    if not isinstance(scheduler, str):
        raise InputError(
            f"{label('scheduler')}: expected 'local:N' or 'tcp://HOST:PORT', got {scheduler!r}"
        )
    if scheduler.startswith("local:"):
        try:
            n = int(scheduler.split(":", 1)[1])
        except ValueError:
            n = 0
        if n < 1:
            raise InputError(
                f"{label('scheduler')}: expected 'local:N' with N >= 1 worker processes, "
                f"got {scheduler!r}"
            )
        # Each process takes memory: 'local:99999999999' is refused, not started.
        check_workers(n, "scheduler", shown=scheduler)
        return "local", n
    if scheduler.startswith("tcp://"):
        return "tcp", _tcp_address(scheduler)
    raise InputError(
        f"{label('scheduler')}: expected 'local', 'local:N' or 'tcp://HOST:PORT', got {scheduler!r}"
    )


def _tcp_address(scheduler: str) -> str:
    """``tcp://HOST:PORT`` checked before Dask sees it (Dask's own errors are tracebacks)."""
    expected = (
        f"{label('scheduler')}: expected 'tcp://HOST:PORT' (a port from 1 to 65535), "
        f"got {scheduler!r}"
    )
    try:
        parts = urlsplit(scheduler)
        port = parts.port
    except ValueError:
        raise InputError(expected) from None
    if not parts.hostname or port is None or not 1 <= port <= 65535:
        raise InputError(expected)
    if parts.path or parts.query or parts.fragment or parts.username or parts.password:
        raise InputError(expected)
    return scheduler


@contextlib.contextmanager
def open_client(scheduler: str | None):
    """A Dask client for a scheduler string (None: no client, in-process).

    Parameters
    ----------
    scheduler : str or None
        ``'local:N'`` (a local cluster of N processes) or ``'tcp://HOST:PORT'``.

    Returns
    -------
    context manager
        Yields the ``dask.distributed.Client``, or None; closes what it opened.
    """
    kind, arg = _parse_scheduler(scheduler)
    if kind is None:
        yield None
        return
    dd = require("dask.distributed", feature="--scheduler", extra="distributed")
    if kind == "local":
        # A plain script without a main guard is not run again in each worker process.
        with main_not_reimported():
            cluster = dd.LocalCluster(
                n_workers=arg,
                threads_per_worker=1,
                processes=True,
                dashboard_address=None,
                silence_logs=40,
            )
        try:
            with dd.Client(cluster) as client:
                yield client
        finally:
            cluster.close()
    else:
        try:
            client = dd.Client(arg, timeout=10)
        except OSError as exc:
            raise InputError(f"{label('scheduler')}: cannot connect to {arg}: {exc}") from None
        try:
            yield client
        finally:
            client.close()


def run_chunks(
    job: ChunkJob,
    grid: Grid,
    chunks: Iterable[int],
    on_chunk: Callable[[int, dict], None],
    *,
    client=None,
) -> None:
    """Evaluate chunks of a grid and pass each ``(k, arrays)`` to ``on_chunk``.

    Parameters
    ----------
    job : ChunkJob
    grid : Grid
    chunks : iterable of int
        Chunk numbers to evaluate.
    on_chunk : callable (k, dict of ndarray (cx, cy, nz)) -> None
        Called in this process, in completion order.
    client : dask.distributed.Client, optional
    """
    chunks = list(chunks)
    if client is None:
        for k in chunks:
            on_chunk(*_chunk_task(job, grid, k))
        return
    dd = require("dask.distributed", feature="--scheduler", extra="distributed")
    n_workers = max(1, len(client.scheduler_info().get("workers", {})))
    limit = 2 * n_workers
    jf, gf = client.scatter([job, grid], broadcast=True)
    pending = iter(chunks)
    futures = []
    for k in pending:
        futures.append(client.submit(_chunk_task, jf, gf, k, pure=False))
        if len(futures) >= limit:
            break
    ac = dd.as_completed(futures)
    for fut in ac:
        k, arrays = fut.result()
        fut.release()
        on_chunk(k, arrays)
        nxt = next(pending, None)
        if nxt is not None:
            ac.add(client.submit(_chunk_task, jf, gf, nxt, pure=False))
