"""Compiled hyperplane shifting (Numba): wrench feasibility and margins of redundant W.

The kernel of :mod:`cablekit.workspace.kernels` for ``n < m`` (:func:`hyperplane_kernel`),
on lane blocks as the vertex test there. The facets of the zonotope ``W [lo, hi]`` are
normal to n - 1 columns S. With ``N`` (m x r) an orthonormal basis of the null space of W
(the last r columns of Q) and T the r + 1 other columns, the projections ``p = W^T c`` of a
facet normal c vanish on S and satisfy ``N_T^T p_T = 0``: p_T is the generalised cross
product of the columns of ``N_T`` (r + 1 numbers), and ``c = R^-1 Q_1^T p = (W^+)^T p``
with ``Q_1 = W^T R^-1`` and the pseudo-inverse ``W^+ = Q_1 R^-T`` (computed once per pose).
The facet offset needs only the r + 1 columns of T, so a subset costs O(n r) instead of a
QR of ``W_S``. ``|p_T|`` (the product of the singular values of ``N_T``) below
:data:`~cablekit.kernels.tolerances.FACET_RANK_RTOL` means ``rank W_S < n - 1``: the subset
spans no facet and is skipped.

Mask only (``want_margins`` False), the kernel first tries the certificates of
:mod:`cablekit.workspace.certificate`, which cost a few facets: tensions linear in the
wrench that stay within the bounds over the whole wrench set prove the pose inside, with
their distance to the bounds as a lower bound of its tension margin. Every pose gets the
least-norm one; the poses it leaves open are gathered into lane blocks of their own for the
shifted one (where the facets are many), and those still open (outside, or inside by too
little) into blocks for the facets, which stop at the first facet that every pose of a
block violates.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..kernels.lanes import (
    FASTMATH,
    LANE_NON_FINITE,
    LANE_OK,
    LANE_SINGULAR,
    LANES,
    PW_ROWS,
    apply_q,
    build_wt,
    householder,
    r_inverse,
    ratio,
)
from ..kernels.solve import bound_tol
from ..kernels.status import Status
from ..kernels.tolerances import FACET_RANK_RTOL
from .certificate import CERT_RTOL, certificate, shift_certificate

__all__ = ["CERT_RTOL", "hyperplane_kernel"]

OK = int(Status.OK)
SINGULAR = int(Status.SINGULAR)
TENSION = int(Status.TENSION_LIMITS)
NON_FINITE = int(Status.NON_FINITE)


@njit(cache=True, fastmath=FASTMATH, error_model="numpy")
def _null_cross(Nn, T, r, p, Ns, sd, sb, tmp):
    """p (r + 1, lane): the generalised cross product of the columns of ``N_T`` (rows T of
    the null basis Nn (m, r, lane)): orthogonal to them, of norm the product of their
    singular values. Closed forms for r = 1, 2; a Householder QR of N_T otherwise."""
    if r == 1:
        t0 = T[0]
        t1 = T[1]
        for b in range(LANES):
            p[0, b] = Nn[t1, 0, b]
            p[1, b] = -Nn[t0, 0, b]
        return
    if r == 2:
        t0 = T[0]
        t1 = T[1]
        t2 = T[2]
        for b in range(LANES):
            a0, a1, a2 = Nn[t0, 0, b], Nn[t1, 0, b], Nn[t2, 0, b]
            c0, c1, c2 = Nn[t0, 1, b], Nn[t1, 1, b], Nn[t2, 1, b]
            p[0, b] = a1 * c2 - a2 * c1
            p[1, b] = a2 * c0 - a0 * c2
            p[2, b] = a0 * c1 - a1 * c0
        return
    for i in range(r + 1):
        for c in range(r):
            for b in range(LANES):
                Ns[i, c, b] = Nn[T[i], c, b]
    householder(Ns, r, sd, sb, tmp)
    # The last column of Q is Q e_r; scaled by prod |R_kk| (the cross product's norm).
    for i in range(r + 1):
        for b in range(LANES):
            p[i, b] = 1.0 if i == r else 0.0
    apply_q(Ns, sb, r, p, tmp)
    for b in range(LANES):
        tmp[b] = 1.0
    for k in range(r):
        for b in range(LANES):
            tmp[b] *= abs(sd[k, b])
    for i in range(r + 1):
        for b in range(LANES):
            p[i, b] *= tmp[b]


@njit(cache=True, nogil=True, fastmath=FASTMATH, error_model="numpy")
def hyperplane_kernel(
    P,
    A,
    B,
    E,
    rows,
    mom,
    lo,
    hi,
    req,
    is_box,
    bc,
    br,
    combos,
    comps,
    L,
    extent,
    U,
    F,
    want_margins,
    out_reason,
    out_margins,
):
    """Hyperplane shifting for redundant W (n < m) at positions P (N, 3).

    ``combos`` (C, n - 1) are the column subsets S, ``comps`` (C, m - n + 1) their
    complements T (:func:`cablekit.workspace.kernels.complements`). With ``want_margins``
    False only the tension margin (column 3 of out_margins) is written, and the kernel
    stops at the first certificate of the verdict (module docstring): a pose proved inside
    by a certificate gets the certificate's tension margin (a lower bound of its margin, at
    least :data:`CERT_RTOL` times the largest bound); the other poses are gathered into
    blocks of their own, and a block stops at the first facet that every pose of it
    violates (the margin of a pose outside is then that facet's: negative, not
    necessarily the smallest). Motor-torque limits are not applied here (the caller checks
    those poses by LP). ``U``, ``F`` as in :func:`cablekit.workspace.kernels.square_kernel`.
    """
    N = P.shape[0]
    n = rows.shape[0]
    m = A.shape[0]
    r = m - n
    half = np.inf
    big = 1.0
    for j in range(m):
        half = min(half, 0.5 * (hi[j] - lo[j]))
        big = max(big, abs(lo[j]), abs(hi[j]))
    btol = bound_tol(lo, hi)
    # The certificate needs finite bounds (its tensions start from the box's centre), and
    # pays where facets are many: with fewer than 4 m of them (cdsmg-a's translational
    # model: 10 for 5 cables) the poses it leaves open cost more than it saves
    # (bench_margins.py).
    certify = not want_margins and half < np.inf and comps.shape[0] >= 4 * m
    # The shifted certificate costs about as much as a few dozen facets, also for the poses
    # outside that it cannot prove: it pays with 16 m facets or more (spatial-16: 4,368
    # for 16 cables); on spatial-8 (56 for 8) it cost more on a grid 60 % outside than it
    # saved (bench_margins.py).
    shift = certify and comps.shape[0] >= 16 * m
    cert_tol = CERT_RTOL * big
    tau0 = np.empty(m)
    for j in range(m):
        tau0[j] = 0.5 * (lo[j] + hi[j]) if certify else 0.0
    # Scratch for one lane block, allocated once per call (the caller's threads each run
    # their own call).
    WT = np.empty((m, n, LANES))
    M = np.empty((m, n, LANES))
    J = np.empty((7, LANES))
    pw = np.empty((PW_ROWS, LANES))
    rdiag = np.empty((n, LANES))
    beta = np.empty((n, LANES))
    dinv = np.empty((n, LANES))
    Rinv = np.empty((n, n, LANES))
    Q1 = np.empty((m, n, LANES))
    Wp = np.empty((m, n, LANES))  # the pseudo-inverse W^+ = Q_1 R^-T
    Nn = np.empty((m, max(r, 1), LANES))
    x = np.empty((m, LANES))
    p = np.empty((r + 1, LANES))
    z = np.empty((n, LANES))
    c = np.empty((n, LANES))
    Ns = np.empty((r + 1, max(r, 1), LANES))
    sd = np.empty((max(r, 1), LANES))
    sb = np.empty((max(r, 1), LANES))
    flag = np.empty(LANES, dtype=np.int8)
    colmax = np.empty(LANES)
    lv = np.empty((21, LANES))
    sel = np.empty(LANES, dtype=np.int64)  # the pose of each lane
    nlane = (N + LANES - 1) // LANES
    if not certify:
        for b in range(LANES):
            lv[17, b] = -np.inf  # no certificate
        for lb in range(nlane):
            i0 = lb * LANES
            cnt = min(LANES, N - i0)
            for b in range(cnt):
                sel[b] = i0 + b
            _prepare(
                P,
                i0,
                N,
                A,
                B,
                E,
                rows,
                extent,
                U,
                F,
                WT,
                M,
                J,
                pw,
                rdiag,
                beta,
                dinv,
                Rinv,
                Q1,
                Wp,
                flag,
                colmax,
                lv,
            )
            _facets(
                M,
                beta,
                Wp,
                colmax,
                flag,
                lo,
                hi,
                req,
                is_box,
                bc,
                br,
                comps,
                mom,
                L,
                btol,
                cert_tol,
                want_margins,
                Nn,
                x,
                p,
                z,
                c,
                Ns,
                sd,
                sb,
                lv,
            )
            _write(sel, cnt, flag, lv, half, btol, cert_tol, want_margins, out_reason, out_margins)
        return
    # Pass 1: the certificate for every pose; the poses it leaves open are gathered.
    cv = np.empty((4, m, LANES))
    cg = np.empty((n, n, LANES))
    pend = np.empty(N, dtype=np.int64)
    npend = 0
    cert = lv[17]
    for lb in range(nlane):
        i0 = lb * LANES
        cnt = min(LANES, N - i0)
        _prepare(
            P,
            i0,
            N,
            A,
            B,
            E,
            rows,
            extent,
            U,
            F,
            WT,
            M,
            J,
            pw,
            rdiag,
            beta,
            dinv,
            Rinv,
            Q1,
            Wp,
            flag,
            colmax,
            lv,
        )
        certificate(WT, tau0, lo, hi, req, is_box, bc, br, Wp, z, cert, lv[18], lv[19])
        for b in range(cnt):
            i = i0 + b
            if flag[b] != LANE_OK:
                out_reason[i] = NON_FINITE if flag[b] == LANE_NON_FINITE else SINGULAR
                for q in range(4):
                    out_margins[i, q] = -np.inf
            elif cert[b] >= cert_tol:
                out_reason[i] = OK
                out_margins[i, 3] = cert[b]
            else:
                pend[npend] = i
                npend += 1
    routed = U is not None
    Pb = np.empty((LANES, 3))
    Ub = np.empty((LANES, m, 3) if routed else (0, m, 3))
    Fb = np.empty(LANES if routed else 0, dtype=np.int8)
    # Pass 2: the shifted certificate of the open poses, in blocks of their own; the poses
    # it leaves open are gathered again (in place: never ahead of the block being read).
    nopen = 0 if shift else npend
    for s0 in range(0, npend if shift else 0, LANES):
        cnt = min(LANES, npend - s0)
        _prepare_gathered(
            P,
            U,
            F,
            pend,
            s0,
            cnt,
            sel,
            Pb,
            Ub,
            Fb,
            A,
            B,
            E,
            rows,
            extent,
            WT,
            M,
            J,
            pw,
            rdiag,
            beta,
            dinv,
            Rinv,
            Q1,
            Wp,
            flag,
            colmax,
            lv,
        )
        for b in range(LANES):
            cert[b] = -np.inf
        shift_certificate(
            WT, tau0, lo, hi, req, is_box, bc, br, Wp, flag, cert, cert_tol, cv, cg, z, lv[18:21]
        )
        for b in range(cnt):
            i = sel[b]
            if flag[b] == LANE_OK and cert[b] >= cert_tol:
                out_reason[i] = OK
                out_margins[i, 3] = cert[b]
            else:
                pend[nopen] = i
                nopen += 1
    # Pass 3: the facets of the poses still open, in blocks of their own.
    for s0 in range(0, nopen, LANES):
        cnt = min(LANES, nopen - s0)
        _prepare_gathered(
            P,
            U,
            F,
            pend,
            s0,
            cnt,
            sel,
            Pb,
            Ub,
            Fb,
            A,
            B,
            E,
            rows,
            extent,
            WT,
            M,
            J,
            pw,
            rdiag,
            beta,
            dinv,
            Rinv,
            Q1,
            Wp,
            flag,
            colmax,
            lv,
        )
        for b in range(LANES):
            cert[b] = -np.inf
        _facets(
            M,
            beta,
            Wp,
            colmax,
            flag,
            lo,
            hi,
            req,
            is_box,
            bc,
            br,
            comps,
            mom,
            L,
            btol,
            cert_tol,
            want_margins,
            Nn,
            x,
            p,
            z,
            c,
            Ns,
            sd,
            sb,
            lv,
        )
        _write(sel, cnt, flag, lv, half, btol, cert_tol, want_margins, out_reason, out_margins)


@njit(cache=True, fastmath=FASTMATH, error_model="numpy")
def _prepare_gathered(
    P,
    U,
    F,
    pend,
    s0,
    cnt,
    sel,
    Pb,
    Ub,
    Fb,
    A,
    B,
    E,
    rows,
    extent,
    WT,
    M,
    J,
    pw,
    rdiag,
    beta,
    dinv,
    Rinv,
    Q1,
    Wp,
    flag,
    colmax,
    lv,
):
    """:func:`_prepare` for the poses ``pend[s0:s0 + cnt]`` (into ``sel``), gathered into
    ``Pb`` (and ``Ub``, ``Fb`` over exit pulleys)."""
    m = A.shape[0]
    for b in range(cnt):
        i = pend[s0 + b]
        sel[b] = i
        Pb[b, 0] = P[i, 0]
        Pb[b, 1] = P[i, 1]
        Pb[b, 2] = P[i, 2]
    if U is not None:
        for b in range(cnt):
            i = sel[b]
            Fb[b] = F[i]
            for j in range(m):
                for q in range(3):
                    Ub[b, j, q] = U[i, j, q]
        _prepare(
            Pb,
            0,
            cnt,
            A,
            B,
            E,
            rows,
            extent,
            Ub,
            Fb,
            WT,
            M,
            J,
            pw,
            rdiag,
            beta,
            dinv,
            Rinv,
            Q1,
            Wp,
            flag,
            colmax,
            lv,
        )
    else:
        _prepare(
            Pb,
            0,
            cnt,
            A,
            B,
            E,
            rows,
            extent,
            U,
            F,
            WT,
            M,
            J,
            pw,
            rdiag,
            beta,
            dinv,
            Rinv,
            Q1,
            Wp,
            flag,
            colmax,
            lv,
        )


@njit(cache=True, fastmath=FASTMATH, error_model="numpy")
def _prepare(
    P,
    i0,
    N,
    A,
    B,
    E,
    rows,
    extent,
    U,
    F,
    WT,
    M,
    J,
    pw,
    rdiag,
    beta,
    dinv,
    Rinv,
    Q1,
    Wp,
    flag,
    colmax,
    lv,
):
    """W^T of a lane block (WT), its QR (M, rdiag, beta), R^-1 with the singularity test
    (Rinv, dinv, flag), ``Q_1 = W^T R^-1`` (Q1) and the pseudo-inverse ``W^+ = Q_1 R^-T``
    (Wp, m x n); the rows of ``lv`` are scratch."""
    m = WT.shape[0]
    n = WT.shape[1]
    tmp = lv[1]
    build_wt(P, i0, N, A, B, E, rows, extent, U, F, WT, J, flag, colmax, pw)
    for i in range(m):
        for k in range(n):
            for b in range(LANES):
                M[i, k, b] = WT[i, k, b]
    householder(M, n, rdiag, beta, tmp)
    r_inverse(M, rdiag, n, Rinv, dinv, flag, lv[2], lv[3], lv[4])
    # Q_1 = W^T R^-1 (m x n): the range of W^T, orthonormal.
    for i in range(m):
        for k in range(n):
            for b in range(LANES):
                Q1[i, k, b] = 0.0
            for q in range(k + 1):
                for b in range(LANES):
                    Q1[i, k, b] += WT[i, q, b] * Rinv[q, k, b]
    # W^+ = Q_1 R^-T: Wp[j, i] = sum over k >= i of Q_1[j, k] R^-1[i, k].
    for j in range(m):
        for i in range(n):
            for b in range(LANES):
                Wp[j, i, b] = 0.0
            for k in range(i, n):
                for b in range(LANES):
                    Wp[j, i, b] += Q1[j, k, b] * Rinv[i, k, b]


@njit(cache=True, fastmath=FASTMATH, error_model="numpy")
def _facets(
    M,
    beta,
    Wp,
    colmax,
    flag,
    lo,
    hi,
    req,
    is_box,
    bc,
    br,
    comps,
    mom,
    L,
    btol,
    cert_tol,
    want_margins,
    Nn,
    x,
    p,
    z,
    c,
    Ns,
    sd,
    sb,
    lv,
):
    """The facets of a prepared lane block (:func:`_prepare`): into the rows of ``lv`` the
    finiteness probe (0), the margins (5, 6, 7) and the tension margin (8). Without margins,
    stops once every lane has a violated facet, a certificate (row 17 at least
    ``cert_tol``), or is flagged."""
    m = M.shape[0]
    n = M.shape[1]
    r = m - n
    K = req.shape[0]
    C = comps.shape[0]
    fin, tmp, ms, mf, mm, tm = lv[0], lv[1], lv[5], lv[6], lv[7], lv[8]
    pn, dp, dm, asum, hp, hm, nf, nm, cert = (
        lv[9],
        lv[10],
        lv[11],
        lv[12],
        lv[13],
        lv[14],
        lv[15],
        lv[16],
        lv[17],
    )
    # N = Q [0; I_r] (m x r): the null space of W, orthonormal.
    for cc in range(r):
        for i in range(m):
            for b in range(LANES):
                x[i, b] = 1.0 if i == n + cc else 0.0
        apply_q(M, beta, n, x, tmp)
        for i in range(m):
            for b in range(LANES):
                Nn[i, cc, b] = x[i, b]
    for b in range(LANES):
        ms[b] = np.inf
        mf[b] = np.inf
        mm[b] = np.inf
        tm[b] = np.inf
        fin[b] = 0.0
    for ci in range(C):
        T = comps[ci]
        _null_cross(Nn, T, r, p, Ns, sd, sb, tmp)
        for b in range(LANES):
            pn[b] = 0.0
            dp[b] = 0.0
            dm[b] = 0.0
            asum[b] = 0.0
        for t in range(r + 1):
            q = T[t]
            lq = lo[q]
            hq = hi[q]
            for b in range(LANES):
                v = p[t, b]
                pn[b] += v * v
                dp[b] += max(v * hq, v * lq)
                dm[b] += max(-v * lq, -v * hq)
                asum[b] += abs(v)
        # c = R^-1 Q_1^T p = (W^+)^T p, p vanishing outside T.
        for i in range(n):
            for b in range(LANES):
                c[i, b] = 0.0
            for t in range(r + 1):
                q = T[t]
                for b in range(LANES):
                    c[i, b] += Wp[q, i, b] * p[t, b]
        if is_box:
            for b in range(LANES):
                hp[b] = 0.0
                hm[b] = 0.0
            for i in range(n):
                ci_ = bc[i]
                ri_ = br[i]
                for b in range(LANES):
                    hp[b] += c[i, b] * ci_
                    hm[b] += abs(c[i, b]) * ri_
            for b in range(LANES):
                t0 = hp[b]
                hp[b] = t0 + hm[b]
                hm[b] = hm[b] - t0
        else:
            for b in range(LANES):
                hp[b] = -np.inf
                hm[b] = -np.inf
            for kv in range(K):
                for b in range(LANES):
                    tmp[b] = 0.0
                for i in range(n):
                    v = req[kv, i]
                    for b in range(LANES):
                        tmp[b] += c[i, b] * v
                for b in range(LANES):
                    hp[b] = np.fmax(hp[b], tmp[b])
                    hm[b] = np.fmax(hm[b], -tmp[b])
        for b in range(LANES):
            nf[b] = 0.0
            nm[b] = 0.0
        if want_margins:
            for i in range(n):
                if mom[i]:
                    for b in range(LANES):
                        nm[b] += c[i, b] * c[i, b]
                else:
                    for b in range(LANES):
                        nf[b] += c[i, b] * c[i, b]
        else:
            for i in range(n):
                for b in range(LANES):
                    nf[b] += c[i, b] * c[i, b]
        # Branch-free over lanes: a subset of rank < n - 1 contributes +inf.
        for b in range(LANES):
            live = pn[b] > FACET_RANK_RTOL * FACET_RANK_RTOL
            sv = min(dp[b] - hp[b], dm[b] - hm[b])
            fin[b] += (sv if live else 0.0) * 0.0
            tot = np.sqrt(nf[b] + nm[b])
            t = ratio(sv, asum[b], tot * colmax[b])
            tm[b] = np.fmin(tm[b], t if live else np.inf)
        if want_margins:
            for b in range(LANES):
                live = pn[b] > FACET_RANK_RTOL * FACET_RANK_RTOL
                sv = min(dp[b] - hp[b], dm[b] - hm[b])
                tot = np.sqrt(nf[b] + nm[b])
                a = sv / np.sqrt(nf[b] + L * L * nm[b])
                f = ratio(sv, np.sqrt(nf[b]), tot)
                q = ratio(sv, np.sqrt(nm[b]), tot)
                ms[b] = np.fmin(ms[b], a if live else np.inf)
                mf[b] = np.fmin(mf[b], f if live else np.inf)
                mm[b] = np.fmin(mm[b], q if live else np.inf)
        else:
            # Mask only: once every lane has a violated facet, a certificate, or is
            # singular or non-finite, the block's verdicts are known.
            done = True
            for b in range(LANES):
                if (
                    flag[b] == LANE_OK
                    and fin[b] == 0.0
                    and tm[b] >= -btol
                    and not cert[b] >= cert_tol
                ):
                    done = False
            if done:
                break


@njit(cache=True)
def _write(sel, cnt, flag, lv, half, btol, cert_tol, want_margins, out_reason, out_margins):
    """Verdicts and margins of the first ``cnt`` lanes (poses ``sel``) from ``lv``."""
    fin, ms, mf, mm, tm, cert = lv[0], lv[5], lv[6], lv[7], lv[8], lv[17]
    for b in range(cnt):
        i = sel[b]
        if flag[b] == LANE_NON_FINITE:
            st = NON_FINITE
        elif flag[b] == LANE_SINGULAR:
            st = SINGULAR
        elif cert[b] >= cert_tol:
            out_reason[i] = OK
            out_margins[i, 3] = cert[b]
            continue
        elif fin[b] != 0.0:
            st = NON_FINITE
        else:
            st = OK
        if st != OK:
            out_reason[i] = st
            for q in range(4):
                out_margins[i, q] = -np.inf
            continue
        t1 = min(tm[b], half)
        out_reason[i] = OK if t1 >= -btol else TENSION
        out_margins[i, 3] = t1
        if want_margins:
            out_margins[i, 0] = ms[b]
            out_margins[i, 1] = mf[b]
            out_margins[i, 2] = mm[b]
