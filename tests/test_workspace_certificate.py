"""Certificates of feasibility of the mask-only hyperplane kernel
(:mod:`cablekit.workspace.certificate`), checked against linear programs (HiGHS through
scipy.optimize.linprog, in :func:`cablekit.workspace.hyperplane.lp_feasible`): a pose
certified with margin d must have tensions within ``[lo + d, hi - d]`` (shrunk by 0.1 % of
d for round-off) that balance every vertex of the wrench set."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

import cablekit as ck
from cablekit.kernels.lanes import LANE_OK, LANE_SINGULAR, LANES
from cablekit.workspace import build_problem, evaluate_positions
from cablekit.workspace.certificate import CERT_RTOL, certificate, shift_certificate
from cablekit.workspace.conditions import reference_wrench_matrix
from cablekit.workspace.hyperplane import lp_feasible
from conftest import EXAMPLES


def _lanes(W):
    """W^T and W^+ (m, n, LANES) of LANES matrices W (LANES, n, m), pose index last."""
    WT = np.ascontiguousarray(np.transpose(W, (2, 1, 0)))
    Wp = np.ascontiguousarray(np.transpose(np.linalg.pinv(W), (1, 2, 0)))
    return WT, Wp


def _certify(W, lo, hi, centre, radius, flag=None):
    """Both certificates for a wrench box: (least-norm, shifted), each (LANES,)."""
    n, m = W.shape[1:]
    WT, Wp = _lanes(W)
    flag = np.full(LANES, LANE_OK, dtype=np.int8) if flag is None else flag
    tau0 = 0.5 * (lo + hi)
    cert = np.empty(LANES)
    req = np.zeros((1, n))
    z, tc, sp = np.empty((n, LANES)), np.empty(LANES), np.empty(LANES)
    certificate(WT, tau0, lo, hi, req, True, centre, radius, Wp, z, cert, tc, sp)
    least = cert.copy()
    tol = CERT_RTOL * max(1.0, np.abs(lo).max(), np.abs(hi).max())
    V, G, S = np.empty((4, m, LANES)), np.empty((n, n, LANES)), np.empty((3, LANES))
    shift_certificate(WT, tau0, lo, hi, req, True, centre, radius, Wp, flag, cert, tol, V, G, z, S)
    return least, cert, tol


def _box_vertices(centre, radius):
    signs = np.array(list(itertools.product([-1.0, 1.0], repeat=len(centre))))
    return centre + signs * radius


@pytest.mark.parametrize(
    "n, m, seed, half", [(3, 5, 0, 5.0), (6, 8, 1, 1.0), (6, 10, 2, 5.0), (2, 4, 3, 5.0)]
)
def test_shifted_certificate_is_sound_and_keeps_the_least_norm_one(n, m, seed, half):
    rng = np.random.default_rng(seed)
    W = rng.normal(size=(LANES, n, m))
    lo, hi = np.full(m, 1.0), np.full(m, 100.0)
    centre, radius = rng.normal(size=n) * 5.0, np.full(n, half)
    least, cert, tol = _certify(W, lo, hi, centre, radius)
    kept = least >= tol
    np.testing.assert_array_equal(cert[kept], least[kept])  # not recomputed
    verts = _box_vertices(centre, radius)
    for k in np.nonzero(cert >= tol)[0]:
        d = 0.999 * cert[k]
        assert lp_feasible(W[k], lo + d, hi - d, verts), k
    # the shift proves lanes the least-norm tensions leave open (about a third more here)
    assert (cert >= tol).sum() > kept.sum() > 0


def test_shifted_certificate_proves_poses_the_least_norm_one_leaves_open():
    rng = np.random.default_rng(7)
    n, m = 6, 12
    found = 0
    for _ in range(4):
        W = rng.normal(size=(LANES, n, m))
        lo, hi = np.full(m, 5.0), np.full(m, 500.0)
        centre = rng.normal(size=n) * 200.0
        radius = np.full(n, 20.0)
        least, cert, tol = _certify(W, lo, hi, centre, radius)
        new = (cert >= tol) & (least < tol)
        verts = _box_vertices(centre, radius)
        for k in np.nonzero(new)[0][:10]:
            assert lp_feasible(W[k], lo + 0.999 * cert[k], hi - 0.999 * cert[k], verts)
        found += new.sum()
    assert found > 20


def test_shifted_certificate_never_certifies_a_singular_gram_or_a_flagged_lane():
    # Duplicate columns and too few independent cables: the Gram matrix of the free cables
    # becomes singular once cables are fixed (NaN or garbage): never certified. Flagged
    # lanes keep their value.
    rng = np.random.default_rng(3)
    n, m = 3, 5
    base = rng.normal(size=(LANES, n, 2))
    W = np.concatenate([base, base[:, :, :1], base[:, :, :1], base[:, :, 1:]], axis=2)
    W[:, 2, :] = 0.0  # rank 2 < n: W^+ W != I, no tension balances a wrench with w_2 != 0
    lo, hi = np.full(m, 1.0), np.full(m, 10.0)
    centre, radius = np.array([0.0, 0.0, 3.0]), np.full(n, 0.1)
    flag = np.full(LANES, LANE_OK, dtype=np.int8)
    flag[::2] = LANE_SINGULAR
    least, cert, tol = _certify(W, lo, hi, centre, radius, flag)
    assert not (cert >= tol).any()
    np.testing.assert_array_equal(cert[::2], least[::2])


def test_mask_only_on_spatial_16_keeps_reasons_and_bounds_margins(rng):
    """Nearly every pose of spatial-16's box is inside; the least-norm certificate proves
    about half of them, the shifted one nearly all the rest: the reasons stay those of
    margins=True and each certified margin is a lower bound, confirmed by LP."""
    robot = ck.load_robot(EXAMPLES / "robots" / "spatial-16.yaml")
    box = np.array([[-5.0, -5, -5, -0.5, -0.5, -0.5], [5.0, 5, 5, 0.5, 0.5, 0.5]])
    pr = build_problem(robot, wrench_box=box)
    lo, hi = np.asarray(robot.workspace_bounds).T
    P = rng.uniform(lo, hi, size=(320, 3))
    full = evaluate_positions(pr, P)
    quick = evaluate_positions(pr, P, margins=False)
    np.testing.assert_array_equal(quick["reason"], full["reason"])
    inside = full["reason"] == 0
    assert inside.mean() > 0.9
    tq, tf = quick["tension_margin"][inside], full["tension_margin"][inside]
    assert (tq <= tf + 1e-9).all()
    bound = ~np.isclose(tq, tf, rtol=1e-7, atol=1e-9)
    assert bound.mean() > 0.9  # proved inside without the facets
    tol = CERT_RTOL * max(1.0, np.abs(pr.lo).max(), np.abs(pr.hi).max())
    assert (tq[bound] >= tol).all()
    W = reference_wrench_matrix(pr, P[inside][bound][:15])
    for Wk, d in zip(W, tq[bound][:15], strict=True):
        assert lp_feasible(Wk, pr.lo + 0.999 * d, pr.hi - 0.999 * d, pr.required)
