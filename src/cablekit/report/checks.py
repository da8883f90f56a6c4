"""Stage 1: transmission and kinematic checks of the built-in robots.

Each check compares two independent routes to the same quantity (the transmission matrix
against the paper's Eq. 8, a tension solve against the design's self-check, forward
kinematics against inverse kinematics, the exact Jacobian against the paper's J_m).
"""

from __future__ import annotations

import numpy as np

from ..kinematics import (
    coordinate_jacobian,
    forward_kinematics,
    inverse_kinematics,
    jacobian,
    paper_jacobians,
)
from ..model.io import load_robot
from ..statics import external_wrench, solve_tensions
from .figures import new_figure, save_figure
from .paper import JDD_STAR, SELF_CHECK_TENSIONS
from .runner import Comparison, Context, StageOutput

ROBOTS = ("cdsmg-a", "cdsmg-b", "cdsmg-c")
SEED = 20221


def _random_poses(robot, n, rng):
    lo, hi = robot.workspace_bounds[:, 0], robot.workspace_bounds[:, 1]
    # Stay 0.2 m inside the default grid: FK from the home-pose guess is meant for the
    # workspace, not for the frame's corners next to the exit points.
    p = rng.uniform(lo + 0.2, hi - 0.2, size=(n, 3))
    alpha = rng.uniform(-np.pi, np.pi, size=n)
    return p, alpha


def _transmission(robot, rng, n):
    """Motor <-> drum identities and the pulley-rate law along random twists."""
    D = robot.drum_from_motor
    out = {
        "motor_from_drum_identity_error": float(
            np.abs(robot.motor_from_drum @ D - np.eye(robot.n_motors)).max()
        )
    }
    p, alpha = _random_poses(robot, n, rng)
    ik = inverse_kinematics(robot, p, alpha=alpha)
    out["max_reachability_residual_m"] = float(np.abs(ik.reachability_residual).max())
    q = np.concatenate([p, alpha[:, None]], axis=-1)
    qdot = rng.normal(size=q.shape)
    rho_dot = np.einsum("nij,nj->ni", coordinate_jacobian(robot, q), qdot)
    theta_dot = rho_dot[:, robot.branch_of_drum] / robot.drum_radius
    omega = theta_dot @ robot.motor_from_drum.T
    # Drum rates the four motors produce must equal the ones the pose needs.
    out["drum_rate_consistency_error"] = float(np.abs(theta_dot - omega @ D.T).max())
    names = list(robot.motor_names)
    A, B = names.index("A"), names.index("B")
    r_w = robot.drum_radius[0]
    # Design section 4: alpha_dot = r_w (omega_A - omega_B) / r_p.
    alpha_dot = r_w * (omega[:, A] - omega[:, B]) / robot.pulley_radius
    out["pulley_rate_identity_error"] = float(np.abs(alpha_dot - qdot[:, 3]).max())
    loop = np.flatnonzero(robot.loop_sign)
    i3 = list(robot.cable_names).index("3")
    # Cable 12 (the loop's mean) and cable 3 both move at r_w omega_A.
    out["cable_12_3_rate_error"] = float(
        max(
            np.abs(rho_dot[:, loop].mean(axis=1) - r_w * omega[:, A]).max(),
            np.abs(rho_dot[:, i3] - r_w * omega[:, A]).max(),
        )
    )
    return out


def _fk_ik(robot, rng, n):
    p, alpha = _random_poses(robot, n, rng)
    ik = inverse_kinematics(robot, p, alpha=alpha)
    fk = forward_kinematics(robot, ik.motor_angles, cable_model="straight")
    da = np.angle(np.exp(1j * (fk.alpha - alpha)))
    return {
        "poses": int(n),
        "success_rate": float(np.mean(fk.success)),
        "max_position_error_m": float(np.linalg.norm(fk.position - p, axis=-1).max()),
        "max_alpha_error_rad": float(np.abs(da).max()),
        "max_iterations": int(fk.iterations.max()),
    }


def _paper_jacobian(robot, rng, n):
    p, _ = _random_poses(robot, n, rng)
    J = jacobian(robot, p)
    _, _, Jm = paper_jacobians(robot, p)
    d = np.abs(J - Jm)
    loop = np.flatnonzero(robot.loop_sign)
    others = np.flatnonzero(robot.loop_sign == 0)
    out = {
        "max_difference_loop_rows": float(d[:, loop].max()),
        "max_difference_other_rows": float(d[:, others].max()),
    }
    home = robot.home_position
    exact = solve_tensions(robot, home, gamma=0.5)
    rows = list(robot.wrench_rows())
    if len(rows) == robot.n_cables:
        # Tensions the paper's J_m would give at home (tau = -W_m^-1 w_e, W_m = -J_m^T).

        Jm_h = paper_jacobians(robot, home)[2]
        Wm = -Jm_h[:, rows].T
        we = external_wrench(robot, gamma=0.5)
        tau_m = -np.linalg.solve(Wm, we)
        out["home_tension_difference_N"] = float(np.abs(tau_m - exact.tensions).max())
    return out


def run_checks(ctx: Context) -> StageOutput:
    n = int(ctx.settings.get("random_poses", 100 if ctx.quick else 1000))
    rng = np.random.default_rng(SEED)
    numbers: dict = {"random_poses": n, "seed": SEED}
    comparisons = []
    tables = []
    b = load_robot("cdsmg-b")
    jdd = np.array(JDD_STAR, dtype=float)
    jdd_err = float(np.abs(b.drum_from_motor - jdd).max())
    numbers["jdd_matches_eq8"] = bool(jdd_err == 0.0)
    numbers["jdd_max_error"] = jdd_err
    comparisons.append(
        Comparison(
            "J_DD* of cdsmg-b (Eq. 8, erratum 1 applied)",
            "equal" if jdd_err == 0 else f"differs by {jdd_err:g}",
            "Eq. 8",
            agrees=jdd_err == 0,
        )
    )
    res = solve_tensions(b, b.home_position, gamma=0.5)
    ref = np.array(SELF_CHECK_TENSIONS)
    err = float(np.abs(res.tensions - ref).max())
    numbers["self_check_tensions_N"] = [float(x) for x in res.tensions]
    numbers["self_check_reference_N"] = list(SELF_CHECK_TENSIONS)
    numbers["self_check_max_error_N"] = err
    numbers["self_check_feasible"] = bool(res.feasible)
    tables.append(
        (
            "Self-check tensions, cdsmg-b at home, gamma_e = +0.5 N m (N)",
            ["branch", "cablekit", "design reference"],
            [
                [n_, f"{t:.3f}", f"{r:.2f}"]
                for n_, t, r in zip(b.cable_names, res.tensions, ref, strict=True)
            ],
        )
    )
    per_robot = {}
    rows = []
    for name in ROBOTS:
        robot = load_robot(name)
        entry = {
            "transmission": _transmission(robot, rng, n),
            "fk_ik": _fk_ik(robot, rng, n),
            "paper_jacobian": _paper_jacobian(robot, rng, n),
        }
        per_robot[name] = entry
        tr, fk, pj = entry["transmission"], entry["fk_ik"], entry["paper_jacobian"]
        rows.append(
            [
                name,
                f"{tr['max_reachability_residual_m']:.1e}",
                f"{tr['pulley_rate_identity_error']:.1e}",
                f"{100 * fk['success_rate']:.1f} %",
                f"{fk['max_position_error_m']:.1e}",
                f"{fk['max_alpha_error_rad']:.1e}",
                f"{pj['max_difference_loop_rows']:.3f}",
                f"{pj['max_difference_other_rows']:.1e}",
            ]
        )
    numbers["robots"] = per_robot
    tables.append(
        (
            f"Kinematic checks on {n} random poses per robot (seed {SEED})",
            [
                "robot",
                "reachability residual (m)",
                "pulley-rate law error (rad/s)",
                "FK(IK) converged",
                "FK(IK) position error (m)",
                "FK(IK) alpha error (rad)",
                "|J - J_m| loop rows",
                "|J - J_m| other rows",
            ],
            rows,
        )
    )
    comparisons.append(
        Comparison(
            "Design self-check tensions (max deviation)",
            round(err, 4),
            "design \u00a78 (2 decimals)",
            "N",
            agrees=err < 0.006,
        )
    )
    jm = per_robot["cdsmg-b"]["paper_jacobian"]
    comparisons.append(
        Comparison(
            "Exact J vs paper's J_m (Eqs. 23-25), cdsmg-b",
            f"differ only in the loop rows (max {jm['max_difference_loop_rows']:.3f}); home "
            f"tensions differ by {jm.get('home_tension_difference_N', float('nan')):.2f} N",
            "J_m used throughout",
            note="erratum 5: J_m gives branches 1 and 2 the moment arm of B12",
        )
    )
    fig, ax = new_figure(size=(7, 3.5))
    x = np.arange(b.n_cables)
    ax[0, 0].bar(x - 0.2, res.tensions, 0.4, label="cablekit")
    ax[0, 0].bar(x + 0.2, ref, 0.4, label="design reference")
    ax[0, 0].set_xticks(x, [f"{c}" for c in b.cable_names])
    ax[0, 0].set_xlabel("branch")
    ax[0, 0].set_ylabel("tension (N)")
    ax[0, 0].set_title("cdsmg-b at home, gamma_e = +0.5 N m")
    ax[0, 0].legend()
    fig_path = save_figure(fig, ctx.out, "checks_self_check.png")
    return StageOutput(
        numbers=numbers,
        tables=tables,
        figures=[(fig_path, "Self-check tensions: cablekit beside the design's reference.")],
        comparisons=comparisons,
        notes=[
            "The pulley-rate law is checked as alpha_dot = r_w (omega_A - omega_B) / r_p along "
            "random twists, with the motor rates read from the drums through the transmission.",
            "FK(IK): inverse kinematics to motor angles, then forward kinematics from the "
            "default (home-linearised) initial guess.",
        ],
    )
