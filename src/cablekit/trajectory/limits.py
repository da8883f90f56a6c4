"""Limit checks along a sampled trajectory, reported as violation records.

A violation record is a dict::

    {"quantity": "cable_speed", "name": "3", "first_time": 12.345, "value": 6.1,
     "limit": 5.9, "count": 812, "worst_time": 12.8}

- ``quantity``: what is out of its limits (see :data:`QUANTITIES`);
- ``name``: the branch, drum, motor or axis concerned ('' for a whole-pose condition);
- ``first_time``: the first sample time at which the limit is broken (s);
- ``value``: the worst value reached (in the quantity's unit, signed);
- ``limit``: the limit it is compared with (same unit, signed like ``value``);
- ``count``: the number of samples that break it;
- ``worst_time``: the time of the worst value (s).

Nothing is clipped: the profiles keep the values that break the limits.
"""

from __future__ import annotations

import numpy as np

from ..kernels.tolerances import BOUND_ATOL

__all__ = ["QUANTITIES", "LIMIT_TOLERANCE", "violations_above", "violations_below", "flag"]

QUANTITIES = {
    "cable_speed": "m/s, |rho_dot| of a branch above the robot's max_cable_speed",
    "tension_min": "N, a tension below its lower bound",
    "tension_max": "N, a tension above its upper bound",
    "equilibrium": "no tensions balance the wrench (singular W, infeasible redundant solve or "
    "a number that overflowed)",
    "motor_torque": "N m, |motor torque| above the motor's torque limit",
    "motor_speed": "rad/s, |motor rate| above the motor's speed limit",
    "reachability": "m, transmission residual (drum slip) above the reachability tolerance "
    "(cablekit.kernels.tolerances.reachability_tolerance)",
    "degenerate": "a branch of zero length",
    "workspace": "m, the position leaves the robot's workspace_bounds (else frame_bounds)",
}
"""The quantities checked, with their units and meaning."""

LIMIT_TOLERANCE = BOUND_ATOL
"""Values within this of a limit are not violations (round-off of exact solves;
:data:`cablekit.kernels.tolerances.BOUND_ATOL`)."""


def _records(quantity, names, t, excess, values, limits):
    """Records for the columns of ``excess`` (T, c) that have a positive entry."""
    out = []
    bad = excess > 0
    if not bad.any():
        return out
    any_bad = bad.any(axis=0)
    # The earliest violating time (samples need not be in time order).
    first = np.argmin(np.where(bad, np.asarray(t, dtype=float)[:, None], np.inf), axis=0)
    worst = np.argmax(np.where(bad, excess, -np.inf), axis=0)
    counts = bad.sum(axis=0)
    for c in np.flatnonzero(any_bad):
        w = worst[c]
        out.append(
            {
                "quantity": quantity,
                "name": str(names[c]),
                "first_time": float(t[first[c]]),
                "value": float(values[w, c]),
                "limit": float(limits[w, c]),
                "count": int(counts[c]),
                "worst_time": float(t[w]),
            }
        )
    return out


def violations_above(quantity, names, t, values, limit, *, absolute: bool = False) -> list[dict]:
    """Records where ``values`` (or ``|values|``) exceed ``limit``.

    Parameters
    ----------
    quantity : str
    names : sequence of str, length c
    t : ndarray (T,)
    values : ndarray (T, c)
    limit : ndarray (c,) or (T, c)
        inf means no limit; (T, c) for a limit that varies along the trajectory.
    absolute : bool
        Compare ``|values|``; the reported limit then has the sign of the worst value.
    """
    values = np.asarray(values, dtype=float)
    limit = np.asarray(limit, dtype=float)
    if limit.ndim == 2:
        limit = np.broadcast_to(limit, values.shape)
    else:
        limit = np.broadcast_to(limit, values.shape[-1:])
    if not np.isfinite(limit).any():
        return []
    if values.size == 0:
        return []
    # Fast paths: reductions decide that nothing is violated (the common case); first over
    # the whole contiguous array against the smallest limit, then per column.
    lim_min = float(limit.min())
    whole = max(float(values.max()), -float(values.min())) if absolute else float(values.max())
    if whole <= lim_min + LIMIT_TOLERANCE:
        return []
    top = values.max(axis=0)
    if absolute:
        top = np.maximum(top, -values.min(axis=0))
    if np.all(top <= limit.min(axis=0) + LIMIT_TOLERANCE):
        return []
    mag = np.abs(values) if absolute else values
    excess = np.where(np.isfinite(limit), mag - limit - LIMIT_TOLERANCE, -1.0)
    lim = np.broadcast_to(limit, values.shape)
    if absolute:
        lim = np.where(values < 0, -lim, lim)
    return _records(quantity, names, t, excess, values, lim)


def violations_below(quantity, names, t, values, limit) -> list[dict]:
    """Records where ``values`` (T, c) fall below ``limit`` (c,).

    Parameters
    ----------
    quantity : str
    names : sequence of str, length c
    t : ndarray (T,)
        Sample times (s).
    values : ndarray (T, c)
    limit : ndarray (c,)
        -inf means no limit.

    Returns
    -------
    list of dict
        Violation records (module docstring), one per column that breaks its limit.
    """
    values = np.asarray(values, dtype=float)
    limit = np.broadcast_to(np.asarray(limit, dtype=float), values.shape[-1:])
    if values.size == 0 or float(values.min()) >= float(limit.max()) - LIMIT_TOLERANCE:
        return []
    if np.all(values.min(axis=0) >= limit - LIMIT_TOLERANCE):
        return []
    excess = limit - values - LIMIT_TOLERANCE
    return _records(quantity, names, t, excess, values, np.broadcast_to(limit, values.shape))


def flag(quantity, name, t, mask, values=None, limit=float("nan")) -> list[dict]:
    """One record for a boolean condition ``mask`` (T,), or none.

    Parameters
    ----------
    quantity : str
        What is flagged (:data:`QUANTITIES`).
    name : str
        The branch, drum, motor or axis concerned ('' for a whole-pose condition).
    t : ndarray (T,)
        Sample times (s).
    mask : array_like of bool, shape (T,)
        Where the condition holds.
    values : array_like, shape (T,), optional
        The value reported at the first sample flagged (NaN without).
    limit : float
        The limit reported (NaN without).

    Returns
    -------
    list of dict
        One violation record, or none when ``mask`` is all false.
    """
    mask = np.asarray(mask, dtype=bool)
    if not mask.any():
        return []
    first = int(np.argmin(np.where(mask, np.asarray(t, dtype=float), np.inf)))
    val = float("nan") if values is None else float(np.asarray(values)[first])
    return [
        {
            "quantity": quantity,
            "name": name,
            "first_time": float(t[first]),
            "value": val,
            "limit": float(limit),
            "count": int(mask.sum()),
            "worst_time": float(t[first]),
        }
    ]
