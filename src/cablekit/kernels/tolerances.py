"""Every numerical tolerance of the kinetostatic core, in one place, with its reason.

The compiled kernels and the NumPy references of statics, workspaces, trajectories and
inverse kinematics read their thresholds from here, so that they agree pose by pose.
Tolerances on quantities with a size (lengths, tensions, torques) have an absolute floor,
chosen for robots of metre and newton size, and a relative part that takes over for large
ones: the round-off of a quantity grows with the numbers it is computed from, so a purely
absolute threshold flips verdicts on round-off alone (at x = 1e12 m, lengths carry errors of
1e-4 m).

Singularity criterion (one for every engine)
--------------------------------------------
A pose is *singular* when a branch is degenerate (shorter than :func:`length_floor`) or when
the wrench matrix W (n x m, n <= m) is numerically rank-deficient:

    rcond(W) = 1 / (|R|_1 |R^-1|_1) < SINGULAR_RCOND,   with W^T = Q R (Householder QR),

the reciprocal 1-norm condition number of the triangular factor R (n x n) of W^T. cond_2(R)
= cond_2(W) for any W, so the test never squares the condition number (as ``W W^T`` would)
and treats square and redundant W alike; the 1-norm value is within a factor n of the 2-norm
one, and |R^-1|_1 is computed exactly from the explicit inverse of R (n^3 / 6 flops), not
estimated, so that the compiled kernels and the NumPy reference agree to round-off.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "MIN_LENGTH",
    "LENGTH_RTOL",
    "SINGULAR_RCOND",
    "BOUND_ATOL",
    "BOUND_RTOL",
    "RESIDUAL_RTOL",
    "REACHABILITY_ATOL",
    "REACHABILITY_RTOL",
    "GRAM_PIVOT_RTOL",
    "GRAM_RESIDUAL_RTOL",
    "QP_RANK_RTOL",
    "QP_DEPENDENT_RTOL",
    "QP_FEASIBILITY_RTOL",
    "LP_FACE_RTOL",
    "LP_PIVOT_ATOL",
    "LP_COST_ATOL",
    "LP_FEASIBILITY_RTOL",
    "FACET_RANK_RTOL",
    "ZERO_NORM_RTOL",
    "CLOSURE_TOLERANCE",
    "length_floor",
    "bound_tolerance",
    "reachability_tolerance",
]

MIN_LENGTH = 1e-9
"""m. A branch shorter than this has no direction (its unit vector is set to zero and the
pose is degenerate). 1 nm is far below any manufacturing tolerance and far above the
round-off of metre-size coordinates (1e-16 m)."""

LENGTH_RTOL = 1e-12
"""Relative part of the degenerate-branch test: a branch vector ``p + R b - a`` carries a
round-off of about ``eps (|p| + |b| + |a|)``; below ~4500 times that its direction is
round-off. Zero effect for metre-size robots (1e-12 m < MIN_LENGTH)."""

SINGULAR_RCOND = 1e-9
"""Reciprocal condition number (module docstring) below which W is singular. With
|w_e| ~ 100 N and cond(W) = 1e9 a backward-stable solve still balances the wrench to
~2e-5 N, yet the tensions are ~1e11 N: far outside any limit, so nothing feasible is lost,
and the solve is well inside the residual test (:data:`RESIDUAL_RTOL`)."""

BOUND_ATOL = 1e-9
"""N (tensions) and N m (motor torques). A value within this of a limit is within it:
tensions put exactly on a limit by a solver must not be flagged for round-off."""

BOUND_RTOL = 1e-12
"""Relative part of the bound tolerance, times the largest finite limit of the robot: the
round-off of well-conditioned solves is ~1e-14 relative. For limits up to 1000 N it adds
nothing to :data:`BOUND_ATOL`."""

RESIDUAL_RTOL = 1e-6
"""An equilibrium holds when ``|W tau + w_e| <= RESIDUAL_RTOL (1 + max|w_e|)``; a larger
residual means the solve lost the equilibrium to conditioning, and the pose is singular."""

REACHABILITY_ATOL = 1e-6
"""m of cable. The largest drum slip for a pose to count as reachable by the transmission
(1 um: below the encoder resolution of any cable robot)."""

REACHABILITY_RTOL = 1e-12
"""Relative part of the reachability tolerance, times the largest paid-out length (it takes
over from :data:`REACHABILITY_ATOL` beyond 1000 km): the slip is a difference of drum angles
``rho / r_w`` computed through the transmission, whose round-off grows with the lengths
(1e-4 m at 1e12 m)."""

GRAM_PIVOT_RTOL = 1e-15
"""A pivot of the Gram matrix ``W_F W_F^T`` of the free columns this small relative to its
largest diagonal means W_F is rank-deficient (closed form)."""

GRAM_RESIDUAL_RTOL = 1e-7
"""LU is backward stable, so on a numerically rank-deficient W_F the Gram solve still
"succeeds" with a huge multiplier; a residual of the normal equations above this (relative
to max(1, |rhs|)) exposes it (it grows like eps cond(G) |rhs|)."""

QP_RANK_RTOL = 1e-10
"""Tension QP (:mod:`cablekit.kernels.qp`): a row of W (scaled to unit length) closer than
this to the span of the rows before it (the diagonal of R in the QR of the unit W^T) makes
W rank-deficient: status singular. In the dispatch W has passed the singularity criterion
already; this is the QP's own guard (standalone calls, the LP tie-breaks' extra rows), so
that it never divides by a vanishing pivot."""

QP_DEPENDENT_RTOL = 1e-12
"""Tension QP: a unit constraint normal closer than this to the span of the active ones is
linearly dependent on them (Goldfarb-Idnani's step without a primal part), and a tension
whose null-space row is shorter than this is fixed by the equilibrium alone."""

QP_FEASIBILITY_RTOL = 1e-12
"""Tension QP: violations of a limit below this times the problem's scale (its largest
limit or right-hand side) are not violations (the final tensions are clipped to the limits;
the equilibrium moves by at most this)."""

LP_FACE_RTOL = 1e-12
"""LP tension distributions (:mod:`cablekit.kernels.lp`): the optimal face handed to the
2-norm tie-break is widened by this times the problem's scale, so that the rounding of the
LP's optimum cannot leave it empty; the tensions are LP-optimal to within that."""

LP_PIVOT_ATOL = 1e-11
"""Bounded simplex: tableau entries below this (rows scaled to unit length) are no pivot."""

LP_COST_ATOL = 1e-12
"""Bounded simplex: reduced costs (unit costs) within this of zero are optimal."""

LP_FEASIBILITY_RTOL = 1e-11
"""Bounded simplex: step and feasibility tolerance relative to the largest bound or
right-hand side; phase 1 ends infeasible above 10 nr times it."""

FACET_RANK_RTOL = 1e-10
"""Hyperplane shifting: a subset of n - 1 columns whose smallest singular value (a diagonal
of R in the kernels) is below this times max|W| spans no facet and is skipped. (The pose
itself is singular by the criterion of the module docstring, not by this.)"""

ZERO_NORM_RTOL = 1e-12
"""Relative size below which the force or moment part of a facet normal is zero (its margin
in that part is then +-inf)."""

CLOSURE_TOLERANCE = 1e-9
"""Smallest tension margin of the unit tension box that counts as wrench closure."""


def length_floor(coordinate_scale) -> np.ndarray:
    """Length (m) below which a branch is degenerate, given ``|p| + max(|a|, |b|)`` (m).

    Parameters
    ----------
    coordinate_scale : array_like, shape (...)
        ``|p| + max(|a|, |b|)`` of the poses (m).

    Returns
    -------
    ndarray, shape (...)
        m.
    """
    return np.maximum(MIN_LENGTH, LENGTH_RTOL * np.asarray(coordinate_scale, dtype=float))


def bound_tolerance(*limits) -> float:
    """Tolerance (N or N m) of the bound tests for a robot with these limits (any shapes).

    Parameters
    ----------
    *limits : array_like, any shape
        Tension limits (N) or torque limits (N m); infinite ones are left out.

    Returns
    -------
    float
        N or N m.
    """
    big = 0.0
    for a in limits:
        a = np.abs(np.asarray(a, dtype=float))
        a = a[np.isfinite(a)]
        if a.size:
            big = max(big, float(a.max()))
    return max(BOUND_ATOL, BOUND_RTOL * big)


def reachability_tolerance(lengths) -> np.ndarray:
    """Largest drum slip (m) that counts as reachable, given the paid-out lengths (..., m).

    Parameters
    ----------
    lengths : array_like, shape (..., m)
        Paid-out cable lengths (m).

    Returns
    -------
    ndarray, shape (...)
        m.
    """
    a = np.abs(np.asarray(lengths, dtype=float))
    big = a.max(axis=-1) if a.ndim else a
    with np.errstate(invalid="ignore"):
        return np.maximum(REACHABILITY_ATOL, REACHABILITY_RTOL * big)
