"""What the paper states, and the corrections cablekit applies, for the reproduction report.

The paper: D. Sciarra, T. Rasheed, M. Mattioni, P. Cardou, S. Caro, "Design and Kinetostatic
Modeling of a Cable-Driven Schoenflies-Motion Generator", IDETC 2022.
"""

from __future__ import annotations

PAPER = (
    "Sciarra, Rasheed, Mattioni, Cardou, Caro, “Design and Kinetostatic Modeling of a "
    "Cable-Driven Schönflies-Motion Generator”, IDETC 2022"
)

# Design reference (home pose of cdsmg-b, gamma_e = +0.5 N m, the paper's pulley-load form).
SELF_CHECK_TENSIONS = (6.26, 18.76, 27.14, 18.12, 14.21, 19.14, 20.11)

# Eq. 8 and the text (erratum 1): drum1 = B, drum2 = 2A - B, drum3 = A, drums 4,5 = C, 6,7 = D.
JDD_STAR = (
    (0, 1, 0, 0),
    (2, -1, 0, 0),
    (1, 0, 0, 0),
    (0, 0, 1, 0),
    (0, 0, 1, 0),
    (0, 0, 0, 1),
    (0, 0, 0, 1),
)

PAPER_CLAIMS = {
    "largest_wfw": "cdsmg-b",
    "tilt_6_cables_max_deg": 3.0,
    "tilt_4_cables_max_deg": 10.0,
    "wrench_set": "m = 8 kg, gamma_e in [-0.5, 0.5] N m, tau_max = 150 N (tau_min = 1 N assumed)",
}

ERRATA = (
    "Eq. 12: the rows of drums 1 and 3 are swapped; Eq. 8 and the text are right: drum1 = B, "
    "drum2 = 2A − B, drum3 = A, drums 4, 5 = C, drums 6, 7 = D. Sec. 2.2's “remaining "
    "sun is connected to drum 3” means drum 2.",
    "Eq. 1 and Eq. 22 have opposite signs (and Eq. 22 says cables 2 and 3 for 2 and 1): the "
    "loop model gives alpha_dot = (rho2_dot − rho1_dot) / (2 r_p) under pure translation.",
    "omega_p is the pulley rate in Eqs. 1, 22 and the platform's angular velocity in "
    "Eqs. 17–24: we write alpha_dot and omega.",
    "Eqs. 17–21: b_i in the moment terms is P→B_i in F0 (R b_i), not O0→B_i.",
    "Eqs. 23–25: the virtual-cable Jacobian J_m gives branches 1 and 2 the moment arm of "
    "B12; the exact rows use B1 and B2. The difference is the lever arm of the parasitic tilt. "
    "Statics use the exact Jacobian; J_m is kept for comparison.",
    "Eq. 30: the last row uses r_p, not r_w (it follows from W = −Jᵀ).",
    "Eqs. 32–33: with W tau + w_e = 0 the solution is tau = −W⁻¹ w_e (Eq. 33 drops the sign).",
    "Sec. 4: “[0.5, 0.5] Nm” means [−0.5, 0.5] N m (Fig. 6 caption).",
    "Sec. 5.3, segment 7 “from P2 to P1”: after segment 6 the platform is at P1, so it "
    "runs P1 → P2.",
    "“Fully constrained” is a misnomer: 7 branches for 7 equations (6 platform + pulley) "
    "rely on gravity; the wrench-closure workspace is empty by construction.",
)

CONVENTIONS = (
    "SI units: m, rad, N, N m, kg, s; degrees only in printed reports, labelled.",
    "Base frame F0: origin at the floor centre of the frame, z up, g = (0, 0, −9.81) m/s².",
    "Platform frame F1: origin P at the platform's centre, parallel to F0 when R = I.",
    "Pose: position p of P in F0, orientation R (I in the ideal model), pulley angle alpha "
    "positive counter-clockwise about z1.",
    "Roll-pitch-yaw: R = Rz(yaw) Ry(pitch) Rx(roll).",
    "Branch vector l_i u_i = p + R b_i − a_i, from exit point A_i to anchor B_i.",
    "Paid-out lengths: rho1 = l1 − r_p alpha, rho2 = l2 + r_p alpha, rho_i = l_i "
    "otherwise; drum angles from the home pose p = (0, 0, 1.2), positive paying out.",
    "Wrench matrix W = −Jᵀ, equilibrium W tau + w_e = 0.",
    "The reference geometry (frame 4.0 × 3.5 × 3.0 m, platform 0.5 × 0.5 × 0.2 m, "
    "8 kg, r_p = 0.04 m, r_w = 0.02 m, EA = 1e5 N) is an assumption: the paper gives no "
    "coordinates.",
)
