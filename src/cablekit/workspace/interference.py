"""Interference: cable-cable and cable-platform collisions at positions.

Over a swivel pulley at the exit (docs/cable-models.md) the tested segment is the free one,
from the tangent point T_i (which moves with the platform) to B_i; the wrap over the wheel is
not tested (it lies within the wheel's radius of the exit point).

- Cable-cable: two branches (straight segments A_i -> B_i) collide when their distance is
  below the mean of their diameters (the sum of the radii). Pairs that share an exit point or
  an anchor (closer than that distance) are not tested: they meet only at the shared point.
- Cable-platform: a branch collides with the platform when it runs through the platform box
  (edges ``robot.box_size``, centred on P, in F1) over more than :data:`INSIDE_TOLERANCE`;
  an anchor on the box surface with the cable leaving outwards touches it at one point only.

Colliding pairs are reported as bit masks: bit p of ``pairs`` is the pair ``PAIRS[p]``
(branch indices, i < j); bit i of ``platform`` is branch i.
"""

from __future__ import annotations

from dataclasses import dataclass
from itertools import combinations

import numpy as np

from ..errors import InputError
from ..kernels.pulley import exit_pulley_geometry
from ..kernels.reference import coordinate_extent, coordinate_floor
from ..kernels.status import Status
from ..model.robot import Robot
from ..results import Result, jsonable, new_axes

__all__ = ["InterferenceResult", "interference", "segment_distance", "INSIDE_TOLERANCE"]

INSIDE_TOLERANCE = 1e-6
"""Length of a branch inside the platform box above which it collides (m)."""


@dataclass(frozen=True)
class InterferenceResult(Result):
    """Interference at N positions.

    Follows the result protocol of :mod:`cablekit.results`: ``ok`` is "no contact",
    ``status`` ``ok`` or ``interference`` per position.

    Attributes
    ----------
    cable_cable : ndarray (N,) of bool
    cable_platform : ndarray (N,) of bool
    pairs : ndarray (N,) of uint64
        Bit p set: the branches ``pair_index[p]`` collide.
    platform : ndarray (N,) of uint64
        Bit i set: branch i runs through the platform.
    pair_index : ndarray (P, 2) of int
        The tested pairs (i, j).
    cable_names : tuple of str
    """

    cable_cable: np.ndarray
    cable_platform: np.ndarray
    pairs: np.ndarray
    platform: np.ndarray
    pair_index: np.ndarray
    cable_names: tuple[str, ...]

    @property
    def any(self) -> np.ndarray:
        """Per position: some contact, (N,) of bool."""
        return self.cable_cable | self.cable_platform

    @property
    def ok(self) -> np.ndarray:
        """Per position: no contact, (N,) of bool."""
        return ~self.any

    @property
    def status(self) -> np.ndarray:
        """Per position: ``ok`` or ``interference``, (N,) of str."""
        return np.where(self.any, Status.INTERFERENCE.label, Status.OK.label)

    @property
    def message(self) -> str:
        return (
            f"{int(np.count_nonzero(self.any))} of {self.any.size} positions interfere "
            f"({int(np.count_nonzero(self.cable_cable))} cable-cable, "
            f"{int(np.count_nonzero(self.cable_platform))} cable-platform)"
        )

    def counts(self) -> dict:
        """Positions with each colliding pair (``"a-b"``) and each branch through the
        platform (its name)."""
        pairs, branches = {}, {}
        for p, (i, j) in enumerate(self.pair_index):
            n = int(np.count_nonzero((self.pairs >> np.uint64(p)) & np.uint64(1)))
            if n:
                pairs[f"{self.cable_names[i]}-{self.cable_names[j]}"] = n
        for i, name in enumerate(self.cable_names):
            n = int(np.count_nonzero((self.platform >> np.uint64(i)) & np.uint64(1)))
            if n:
                branches[name] = n
        return {"pairs": pairs, "platform_branches": branches}

    def to_dict(self) -> dict:
        """Per position ``cable_cable``, ``cable_platform``, ``ok``, ``status``; the
        :meth:`counts`, ``cable_names`` and ``message``."""
        return jsonable(
            {
                "cable_cable": self.cable_cable,
                "cable_platform": self.cable_platform,
                "ok": self.ok,
                "status": self.status,
                **self.counts(),
                "cable_names": list(self.cable_names),
                "message": self.message,
            }
        )

    def plot(self, ax=None):
        """Positions per colliding pair and per branch through the platform (bars).

        Parameters
        ----------
        ax : matplotlib Axes, optional

        Returns
        -------
        matplotlib.axes.Axes
        """
        ax = new_axes(ax, feature="InterferenceResult.plot")
        c = self.counts()
        names = list(c["pairs"]) + [f"{n} / platform" for n in c["platform_branches"]]
        vals = list(c["pairs"].values()) + list(c["platform_branches"].values())
        ax.bar(names, vals)
        ax.set_ylabel("positions")
        ax.set_title(self.message)
        ax.tick_params(axis="x", labelrotation=45)
        return ax

    def colliding_pairs(self, k: int) -> list[tuple[str, str]]:
        """Names of the colliding branch pairs at position k."""
        bits = int(self.pairs[k])
        return [
            (self.cable_names[i], self.cable_names[j])
            for p, (i, j) in enumerate(self.pair_index)
            if bits >> p & 1
        ]

    def platform_branches(self, k: int) -> list[str]:
        """Names of the branches through the platform at position k."""
        bits = int(self.platform[k])
        return [n for i, n in enumerate(self.cable_names) if bits >> i & 1]


def segment_distance(p0, p1, q0, q1) -> np.ndarray:
    """Distance between segments [p0, p1] and [q0, q1], batched over leading axes (m).

    The closest-point method of Ericson (Real-Time Collision Detection, 2005, sec. 5.1.9),
    with the parallel and point-segment cases handled.

    Parameters
    ----------
    p0, p1 : array_like, shape (..., 3)
        Ends of the first segments (m).
    q0, q1 : array_like, shape (..., 3)
        Ends of the second segments (m).

    Returns
    -------
    ndarray, shape (...)
        m.
    """
    p0, p1, q0, q1 = (np.asarray(a, dtype=float) for a in (p0, p1, q0, q1))
    d1 = p1 - p0
    d2 = q1 - q0
    r = p0 - q0
    a = np.einsum("...i,...i->...", d1, d1)
    e = np.einsum("...i,...i->...", d2, d2)
    f = np.einsum("...i,...i->...", d2, r)
    c = np.einsum("...i,...i->...", d1, r)
    b = np.einsum("...i,...i->...", d1, d2)
    eps = 1e-300
    denom = a * e - b * b
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.where(denom > 1e-12 * a * e + eps, np.clip((b * f - c * e) / denom, 0, 1), 0.0)
        t = np.where(e > eps, (b * s + f) / np.where(e > eps, e, 1.0), 0.0)
        # Clamp t and recompute s.
        s = np.where(t < 0, np.where(a > eps, np.clip(-c / np.where(a > eps, a, 1), 0, 1), 0), s)
        s = np.where(
            t > 1, np.where(a > eps, np.clip((b - c) / np.where(a > eps, a, 1), 0, 1), 0), s
        )
        t = np.clip(t, 0, 1)
        # A point-like second segment (t = 0): s from the point-segment projection.
        s = np.where(e <= eps, np.where(a > eps, np.clip(-c / np.where(a > eps, a, 1), 0, 1), 0), s)
    diff = (p0 + s[..., None] * d1) - (q0 + t[..., None] * d2)
    return np.sqrt(np.einsum("...i,...i->...", diff, diff))


def _inside_length(a_local, b_local, half):
    """Length of the segments a -> b (..., 3) inside the box [-half, half] (m)."""
    d = b_local - a_local
    t0 = np.zeros(d.shape[:-1])
    t1 = np.ones(d.shape[:-1])
    with np.errstate(divide="ignore", invalid="ignore"):
        for k in range(3):
            dk = d[..., k]
            ak = a_local[..., k]
            par = np.abs(dk) < 1e-15
            lo = (-half[k] - ak) / np.where(par, 1.0, dk)
            hi = (half[k] - ak) / np.where(par, 1.0, dk)
            tmin = np.minimum(lo, hi)
            tmax = np.maximum(lo, hi)
            outside = par & ((ak < -half[k]) | (ak > half[k]))
            t0 = np.where(par, t0, np.maximum(t0, tmin))
            t1 = np.where(par, t1, np.minimum(t1, tmax))
            t1 = np.where(outside, -1.0, t1)
    return np.maximum(t1 - t0, 0.0) * np.linalg.norm(d, axis=-1)


def interference(robot: Robot, positions, rotation=None, *, chunk: int = 65536):
    """Cable-cable and cable-platform interference at positions.

    Parameters
    ----------
    robot : Robot
    positions : array_like, shape (N, 3) (m)
    rotation : array_like, shape (3, 3), optional
        Fixed platform orientation (default I).
    chunk : int
        Positions per block (memory).

    Returns
    -------
    InterferenceResult
    """
    P = np.asarray(positions, dtype=float)
    if P.ndim != 2 or P.shape[1] != 3:
        raise InputError(f"positions: expected shape (N, 3), got {P.shape}")
    if not np.all(np.isfinite(P)):
        raise InputError("positions: expected finite numbers, got NaN or inf")
    R = np.eye(3) if rotation is None else np.asarray(rotation, dtype=float)
    A = robot.exit_points
    Bf = robot.anchors @ R.T
    m = robot.n_cables
    diam = robot.cable_diameter
    pairs = []
    for i, j in combinations(range(m), 2):
        limit = 0.5 * (diam[i] + diam[j])
        shared = np.linalg.norm(A[i] - A[j]) <= limit or np.linalg.norm(Bf[i] - Bf[j]) <= limit
        if not shared:
            pairs.append((i, j))
    pair_index = np.asarray(pairs, dtype=int).reshape(-1, 2)
    if len(pair_index) > 64 or m > 64:
        raise InputError(f"{robot.name}: interference bit masks support up to 64 pairs/branches")
    routed = None
    if robot.has_exit_pulleys:
        extent = coordinate_extent(robot.exit_points, robot.anchors)

        def routed(p, B):
            floor = coordinate_floor(p, extent)
            g = exit_pulley_geometry(
                B,
                A,
                robot.exit_pulley_axis,
                robot.exit_pulley_radius,
                robot.exit_pulley_max_wrap,
                floor=floor,
            )
            return g.tangent_points

    N = len(P)
    bits_pairs = np.zeros(N, dtype=np.uint64)
    bits_plat = np.zeros(N, dtype=np.uint64)
    half = 0.5 * np.asarray(robot.box_size, dtype=float)
    has_box = bool(np.all(half > 0))
    for s in range(0, N, chunk):
        p = P[s : s + chunk]
        B = p[:, None, :] + Bf[None]  # (n, m, 3)
        # Where each tested segment starts: the exit point, or the tangent point per pose.
        T = A[None] if routed is None else routed(p, B)
        if len(pair_index):
            i, j = pair_index[:, 0], pair_index[:, 1]
            d = segment_distance(T[:, i], B[:, i], T[:, j], B[:, j])  # (n, P)
            hit = d < 0.5 * (diam[i] + diam[j])
            w = (np.uint64(1) << np.arange(len(pair_index), dtype=np.uint64))[None]
            bits_pairs[s : s + chunk] = np.bitwise_or.reduce(np.where(hit, w, 0), axis=1)
        if has_box:
            a_local = (T - p[:, None, :]) @ R  # R^T (a - p)
            inside = _inside_length(a_local, np.broadcast_to(robot.anchors, a_local.shape), half)
            hit = inside > INSIDE_TOLERANCE
            w = (np.uint64(1) << np.arange(m, dtype=np.uint64))[None]
            bits_plat[s : s + chunk] = np.bitwise_or.reduce(np.where(hit, w, 0), axis=1)
    return InterferenceResult(
        cable_cable=bits_pairs != 0,
        cable_platform=bits_plat != 0,
        pairs=bits_pairs,
        platform=bits_plat,
        pair_index=pair_index,
        cable_names=robot.cable_names,
    )
