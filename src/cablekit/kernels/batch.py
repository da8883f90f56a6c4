"""Tension solves over batches of poses: one small compiled kernel per method.

Every batch engine (statics, :mod:`cablekit.kernels.tensions`; trajectories,
:mod:`cablekit.trajectory._kernels`) first assembles the wrench matrices of its poses, then
hands them to :func:`solve_batch`, which picks the method's kernel in Python. Each kernel
calls its method's per-pose function of :mod:`cablekit.kernels.solve` and
:func:`~cablekit.kernels.solve.finish_pose`, so a command compiles only the method it uses
(the QP and the LP distributions take far longer to compile than the exact solve that a
square robot needs), and the kernels are sequential (``nogil``): :func:`run_threads`
spreads blocks of poses over threads, which compiles much faster than ``parallel=True``.

Numba links the code of every compiled function a kernel calls into the kernel's own module
and optimises and compiles it again there, so each compiled layer between a kernel and the
QP or the simplex costs their compile time once more: the per-method functions of
:mod:`~cablekit.kernels.solve` (and :func:`~cablekit.kernels.qp.min_norm_tensions`) are
inlined into these kernels, while the solvers themselves (``gi_solve``, ``lp_tensions``, the
simplex) stay compiled functions of their own, each compiled once (inlining them costs more:
one large function compiles in more than the sum of its parts). The LP kernel is compiled
for each distribution (``kind`` a constant), so that it holds the code of that one only.

Per pose, ``pre[s]`` is the verdict of the geometry (:data:`SOLVE`: go on;
``Status.SINGULAR``: a degenerate branch; ``Status.NON_FINITE``: an overflowed length). The
QP's active set is carried from one pose to the next within each run of ``chunk`` poses
(counted from the first pose of the batch) and reset at its start. The tension limits are
shared by every pose (m,) or given per pose (N, m) (the catenary statics, whose limits move
with each cable's weight); the kernels take them as rows (1, m) or (N, m), one compiled
specialisation for both.
"""

from __future__ import annotations

import threading
from concurrent.futures import ThreadPoolExecutor

import numpy as np
from numba import njit

from .solve import (
    CLOSED_FORM,
    EXACT,
    MAX_MARGIN,
    MIN_1_NORM,
    MIN_INF_NORM,
    QP,
    finish_pose,
    iwork_size,
    reset_state,
    solve_closed_form,
    solve_exact,
    solve_lp,
    solve_qp,
    work_size,
)

__all__ = ["SOLVE", "solve_batch", "run_threads", "thread_count"]

SOLVE = -1
"""``pre`` value of a pose whose tensions are to be solved."""


@njit(cache=True, inline="always")
def _row(a, s):
    """Row ``s`` of per-pose limits (N, m), or the one row (1, m) that every pose shares."""
    return a[s] if a.shape[0] > 1 else a[0]


@njit(cache=True, inline="always")
def _store(W, w, tau, lo, hi, G, tlim, st, torque, status, residual, margin, s):
    st, res, marg = finish_pose(W, w, tau, lo, hi, G, tlim, st, torque)
    status[s] = st
    residual[s] = res
    margin[s] = marg


@njit(cache=True, nogil=True)
def _exact_batch(
    W, w, pre, lo, hi, G, tlim, chunk, tau, status, residual, margin, torque, work, iwork
):
    N, n, m = W.shape
    for s in range(N):
        st = pre[s]
        lo_s = _row(lo, s)
        hi_s = _row(hi, s)
        if st == SOLVE:
            st = solve_exact(W[s], w[s], lo_s, hi_s, tau[s], work, iwork)
        _store(W[s], w[s], tau[s], lo_s, hi_s, G, tlim, st, torque[s], status, residual, margin, s)


@njit(cache=True, nogil=True)
def _closed_form_batch(
    W, w, pre, lo, hi, G, tlim, chunk, tau, status, residual, margin, torque, work, iwork
):
    N, n, m = W.shape
    for s in range(N):
        st = pre[s]
        lo_s = _row(lo, s)
        hi_s = _row(hi, s)
        if st == SOLVE:
            st = solve_closed_form(W[s], w[s], lo_s, hi_s, tau[s], work, iwork)
        _store(W[s], w[s], tau[s], lo_s, hi_s, G, tlim, st, torque[s], status, residual, margin, s)


@njit(cache=True, nogil=True)
def _qp_batch(
    W, w, pre, lo, hi, G, tlim, chunk, tau, status, residual, margin, torque, work, iwork
):
    N, n, m = W.shape
    for s in range(N):
        if s % chunk == 0:
            reset_state(iwork, n, m)
        st = pre[s]
        lo_s = _row(lo, s)
        hi_s = _row(hi, s)
        if st == SOLVE:
            st = solve_qp(W[s], w[s], lo_s, hi_s, tau[s], work, iwork)
        _store(W[s], w[s], tau[s], lo_s, hi_s, G, tlim, st, torque[s], status, residual, margin, s)


@njit(cache=True, inline="always")
def _lp_rows(kind, W, w, pre, lo, hi, G, tlim, tau, status, residual, margin, torque, work, iwork):
    """The poses of an LP kernel; ``kind`` a constant of its caller, so that the LP is
    compiled with only that distribution's branches."""
    N = W.shape[0]
    for s in range(N):
        st = pre[s]
        lo_s = _row(lo, s)
        hi_s = _row(hi, s)
        if st == SOLVE:
            st = solve_lp(kind, W[s], w[s], lo_s, hi_s, tau[s], work, iwork)
        _store(W[s], w[s], tau[s], lo_s, hi_s, G, tlim, st, torque[s], status, residual, margin, s)


@njit(cache=True, nogil=True)
def _min_1_norm_batch(
    W, w, pre, lo, hi, G, tlim, chunk, tau, status, residual, margin, torque, work, iwork
):
    _lp_rows(0, W, w, pre, lo, hi, G, tlim, tau, status, residual, margin, torque, work, iwork)


@njit(cache=True, nogil=True)
def _min_inf_norm_batch(
    W, w, pre, lo, hi, G, tlim, chunk, tau, status, residual, margin, torque, work, iwork
):
    _lp_rows(1, W, w, pre, lo, hi, G, tlim, tau, status, residual, margin, torque, work, iwork)


@njit(cache=True, nogil=True)
def _max_margin_batch(
    W, w, pre, lo, hi, G, tlim, chunk, tau, status, residual, margin, torque, work, iwork
):
    _lp_rows(2, W, w, pre, lo, hi, G, tlim, tau, status, residual, margin, torque, work, iwork)


_LP_BATCH = {
    MIN_1_NORM: _min_1_norm_batch,
    MIN_INF_NORM: _min_inf_norm_batch,
    MAX_MARGIN: _max_margin_batch,
}
"""The LP kernel of each distribution (the ``kind`` of :mod:`cablekit.kernels.lp`:
method - ``MIN_1_NORM``)."""


def _writable(a, dtype=np.float64) -> np.ndarray:
    """``a`` as a writable C-contiguous array of ``dtype`` (copied only when it is not)."""
    return np.require(a, dtype=dtype, requirements=["C", "W"])


def solve_batch(method, W, w, pre, lo, hi, G, tlim, chunk, tau, status, residual, margin, torque):
    """Tensions, verdicts and motor torques of N poses by one method, in place.

    Parameters
    ----------
    method : int
        A code of :data:`cablekit.kernels.solve.METHODS`.
    W : ndarray (N, n, m)
        Wrench matrices (C-contiguous float64, as every array here).
    w : ndarray (N, n)
        External wrenches (N, N m).
    pre : ndarray (N,) int8
        :data:`SOLVE` or the geometry's status (module docstring).
    lo, hi : ndarray (m,) or (N, m)
        Tension limits (N): shared by every pose, or per pose (the same compiled kernel:
        shared limits are passed as one row).
    G : ndarray (k, m)
        Motor torque per tension (N m / N).
    tlim : ndarray (k,)
        Motor torque limits (N m), inf when none.
    chunk : int
        Poses over which the QP's active set is carried (module docstring).
    tau, status, residual, margin, torque : ndarray (N, m), (N,) int8, (N,), (N,), (N, k)
        Outputs, as :func:`cablekit.kernels.solve.finish_pose` gives them.
    """
    N, n, m = W.shape
    for name, a in (("lo", lo), ("hi", hi)):
        if a.shape not in ((m,), (N, m)):
            raise ValueError(
                f"solve_batch: {name} of shape {a.shape}, expected ({m},) or ({N}, {m})"
            )
    # One array type per argument whoever calls (a read-only torque limit of a robot, a
    # strided column of its tension limits): one compiled specialisation, shared by the
    # statics, trajectory and simulation paths.
    W, w, lo, hi, G, tlim = (_writable(a) for a in (W, w, lo, hi, G, tlim))
    lo, hi = (a.reshape(1, m) if a.ndim == 1 else a for a in (lo, hi))
    pre = _writable(pre, np.int8)
    # Buffers sized here (plain Python: the size functions are not compiled for it).
    work = np.empty(work_size(n, m))
    iwork = np.empty(iwork_size(n, m), dtype=np.int64)
    args = (W, w, pre, lo, hi, G, tlim, chunk, tau, status, residual, margin, torque, work, iwork)
    if method == EXACT:
        _exact_batch(*args)
    elif method == CLOSED_FORM:
        _closed_form_batch(*args)
    elif method == QP:
        _qp_batch(*args)
    elif method in _LP_BATCH:
        _LP_BATCH[method](*args)
    else:
        raise ValueError(f"solve_batch: unknown method code {method}")


def thread_count() -> int:
    """Threads for :func:`run_threads`: Numba's thread count (``NUMBA_NUM_THREADS``, by
    default the CPUs this process may use)."""
    from numba import config

    return max(1, int(config.NUMBA_NUM_THREADS))


def run_threads(fn, n_items: int, align: int = 1, min_items: int = 1, pieces: int = 1) -> None:
    """Call ``fn(start, stop)`` on contiguous blocks covering ``range(n_items)``, on threads.

    Parameters
    ----------
    fn : callable
        ``fn(start, stop)``; it should release the GIL (compiled ``nogil`` kernels) for the
        threads to run at once.
    n_items : int
        Items (poses, samples) to cover.
    align : int
        Every block starts at a multiple of ``align`` (the QP's warm-start runs).
    min_items : int
        Items per thread at least: with fewer than ``2 * min_items`` items (or one thread,
        :func:`thread_count`) ``fn(0, n_items)`` runs in this thread.
    pieces : int
        Blocks per thread: the range is cut into ``threads x pieces`` blocks, taken in
        order by whichever thread is free, so that on a shared machine a thread slowed by
        other work takes fewer of them (1: one block per thread).

    Raises
    ------
    Exception
        The first exception a block raised.
    """
    threads = min(thread_count(), n_items // max(1, min_items))
    if threads <= 1:
        fn(0, n_items)
        return
    units = -(-n_items // align)
    blocks = max(threads, min(threads * max(1, pieces), units))
    per = -(-units // blocks) * align
    bounds = iter([(a, min(n_items, a + per)) for a in range(0, n_items, per)])
    lock = threading.Lock()

    def work():
        while True:
            with lock:
                ab = next(bounds, None)
            if ab is None:
                return
            fn(*ab)

    with ThreadPoolExecutor(threads - 1) as ex:
        futures = [ex.submit(work) for _ in range(threads - 1)]
        work()
        for f in futures:
            f.result()
