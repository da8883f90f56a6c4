"""Identification of a robot's geometric errors from its logs (rigid case: measured positions).

:func:`identify` fits the parameters of :mod:`cablekit.calibration.parameters` to a log by
weighted nonlinear least squares (``scipy.optimize.least_squares``, the analytic Jacobian of
:mod:`cablekit.calibration.model`, a robust loss on request). Parameters not selected stay
at their nominal values; any parameter may have a Gaussian prior (mean: nominal).

Identifiability: before the fit, the whitened Jacobian (data rows and the rows of the
priors given) is scaled column by column with each parameter's typical error
(:data:`DEFAULT_SCALE`, or its prior sigma) and decomposed by SVD. A right singular vector
whose singular value is below ``min_singular_value`` (default 1: the data would determine
that combination of errors no better than its typical size) is *not observable*: it is
reported by parameter name. The fit is regularised: every free parameter without a prior of
its own has a Gaussian prior of its typical size about the nominal value (the estimate is
the maximum a posteriori), so an unobservable combination stays at the nominal value with
sigma of its typical size, and a fit from few poses cannot drift along a direction the data
do not see (such directions turn with the estimate, so a constraint along the ones seen at
the nominal robot would not hold them). The fit is never silently ill-conditioned.

The covariance of the estimate is the inverse of the Gauss-Newton matrix at the solution,
in the whitened metric (so sigma is right when the noise model is); the reduced chi-square
is reported beside it. Every fifth sample (``holdout``) is kept out of the fit and its
residuals are reported before and after.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..errors import InputError
from ..model.robot import Robot
from ..results import Result, jsonable, new_axes
from .logs import RobotLog
from .model import Noise, build_model, exp_so3
from .parameters import DEFAULT_SCALE, default_scales, kind_of, parameter_names, select

__all__ = ["CalibrationResult", "identify", "DEFAULT_SCALE"]


@dataclass(frozen=True)
class CalibrationResult(Result):
    """An identification (see the module docstring).

    Attributes
    ----------
    names : tuple of str
        Every parameter (:func:`cablekit.calibration.parameters.parameter_names`).
    estimate : ndarray (n,)
        Identified corrections to the nominal robot (m, rad; 0 where fixed).
    sigma : ndarray (n,)
        Standard deviation of each estimate (0 where fixed).
    free : ndarray (n,) of bool
        The parameters that were fitted.
    covariance : ndarray (n_free, n_free)
        Of the free parameters, in their order.
    singular_values : ndarray (n_free,)
        Of the scaled identification Jacobian, descending.
    unobservable : tuple of dict
        Each combination not seen by the data: ``singular_value`` and ``combination``
        (parameter name -> coefficient, the largest first).
    rms_before, rms_after : float
        RMS of the fitted rows' length mismatch (m), at the nominal and identified robot.
    heldout_rms_before, heldout_rms_after : float
        The same on the held-out samples (None without any).
    reduced_chi2 : float
        Weighted residual sum of squares per degree of freedom, at the solution.
    rows_before, rows_after : ndarray (T, n_rows)
        Length mismatch per sample and row (m), every sample.
    heldout : ndarray (T,) of bool
    row_names : tuple of str
    status : str
        ``ok`` or ``not-converged``.
    message : str
    evaluations : int
    robot : Robot
        The corrected robot (exit points, anchors and drum radii).
    imu_mount : ndarray (3, 3)
        The identified rotation of the platform frame in the IMU frame.
    """

    names: tuple
    estimate: np.ndarray
    sigma: np.ndarray
    free: np.ndarray
    covariance: np.ndarray
    singular_values: np.ndarray
    unobservable: tuple
    rms_before: float
    rms_after: float
    heldout_rms_before: float | None
    heldout_rms_after: float | None
    reduced_chi2: float
    rows_before: np.ndarray
    rows_after: np.ndarray
    heldout: np.ndarray
    row_names: tuple
    status: str
    message: str
    evaluations: int
    robot: Robot = field(repr=False)
    imu_mount: np.ndarray = field(default_factory=lambda: np.eye(3))

    @property
    def ok(self) -> bool:
        """The fit converged (``status == 'ok'``)."""
        return self.status == "ok"

    def value(self, name: str) -> tuple[float, float]:
        """The estimate and sigma of one parameter by name."""
        try:
            k = self.names.index(name)
        except ValueError:
            raise InputError(f"name: {name!r} is not a parameter; see names") from None
        return float(self.estimate[k]), float(self.sigma[k])

    def table(self) -> list[dict]:
        """One record per free parameter: name, estimate, sigma."""
        return [
            {"name": n, "estimate": float(e), "sigma": float(s)}
            for n, e, s, f in zip(self.names, self.estimate, self.sigma, self.free, strict=True)
            if f
        ]

    def to_dict(self) -> dict:
        """Status, message, residuals before/after, every free parameter with sigma, the
        unobservable combinations and the singular values."""
        return jsonable(
            {
                "status": self.status,
                "ok": self.ok,
                "message": self.message,
                "robot": self.robot.name,
                "parameters": self.table(),
                "rms_before": self.rms_before,
                "rms_after": self.rms_after,
                "heldout_rms_before": self.heldout_rms_before,
                "heldout_rms_after": self.heldout_rms_after,
                "reduced_chi2": self.reduced_chi2,
                "samples": int(self.heldout.size),
                "heldout_samples": int(self.heldout.sum()),
                "unobservable": list(self.unobservable),
                "singular_values": self.singular_values,
                "evaluations": self.evaluations,
            }
        )

    def plot(self, ax=None):
        """RMS length mismatch per sample (mm) before and after, held-out samples marked."""
        ax = new_axes(ax, feature="CalibrationResult.plot")
        k = np.arange(self.heldout.size)
        for rows, lab in ((self.rows_before, "nominal"), (self.rows_after, "calibrated")):
            rms = 1e3 * np.sqrt(np.mean(rows**2, axis=1))
            ax.semilogy(k, rms, ".", label=lab)
        h = self.heldout
        if h.any():
            ax.semilogy(
                k[h],
                1e3 * np.sqrt(np.mean(self.rows_after[h] ** 2, axis=1)),
                "o",
                mfc="none",
                color="C3",
                label="held out",
            )
        ax.set_xlabel("sample")
        ax.set_ylabel("RMS length mismatch (mm)")
        ax.set_title(self.message, fontsize="small")
        ax.legend(fontsize="small")
        return ax


def identify(
    robot: Robot,
    log: RobotLog,
    *,
    params=None,
    priors: dict | None = None,
    noise: Noise | None = None,
    loss: str = "linear",
    holdout: int = 5,
    min_singular_value: float = 1.0,
    max_evaluations: int = 100,
) -> CalibrationResult:
    """Identify the geometric errors of ``robot`` from ``log`` (rigid model).

    Parameters
    ----------
    robot : Robot
        The nominal robot.
    log : RobotLog
        With measured positions (and the IMU for a platform that turns).
    params : sequence of str, optional
        Patterns of the parameters to fit (see :func:`cablekit.calibration.parameters.select`);
        default every parameter (``imu_mount`` only with an IMU).
    priors : dict of str -> float, optional
        Pattern -> prior standard deviation (m, rad) about the nominal value.
    noise : Noise, optional
        Sensor noise for the weights.
    loss : str
        ``linear`` or a robust loss of :func:`scipy.optimize.least_squares` (``soft_l1``,
        ``huber``, ``cauchy``, ``arctan``), on whitened residuals.
    holdout : int
        Every ``holdout``-th sample is kept out of the fit; 0 keeps none out.
    min_singular_value : float
        Threshold of observability of the scaled Jacobian (see the module docstring).
    max_evaluations : int
        Of the residual function.

    Returns
    -------
    CalibrationResult

    Raises
    ------
    InputError
        Bad options, a selection that names no parameter, ``imu_mount`` without an IMU
        channel, a log with no samples left to fit. (Fewer rows than parameters is not an
        error: the combinations the rows cannot see are reported and held at nominal.)
    """
    from scipy.optimize import least_squares

    noise = Noise() if noise is None else noise
    if loss not in ("linear", "soft_l1", "huber", "cauchy", "arctan"):
        raise InputError(f"loss: expected linear, soft_l1, huber, cauchy or arctan, got {loss!r}")
    if int(holdout) < 0 or int(holdout) == 1:
        raise InputError(f"holdout: expected 0 or an integer >= 2, got {holdout!r}")
    if not (np.isfinite(min_singular_value) and min_singular_value > 0):
        raise InputError(
            f"min_singular_value: expected a positive number, got {min_singular_value!r}"
        )
    names = parameter_names(robot)
    has_imu = log.imu_rotation is not None
    if params is None:
        free = np.array([has_imu or kind_of(n) != "imu_mount" for n in names])
    else:
        free = select(robot, params)
        imu = np.array([kind_of(n) == "imu_mount" for n in names])
        if not has_imu and (free & imu).any():
            raise InputError(
                "params: imu_mount is not observable without IMU channels (roll, pitch, yaw "
                "or qw, qx, qy, qz) in the log; add them or leave imu_mount out"
            )
    scale = default_scales(robot)
    prior = np.full(len(names), np.nan)
    for pat, s in (priors or {}).items():
        s = float(s)
        if not (np.isfinite(s) and s > 0):
            raise InputError(f"priors[{pat!r}]: expected a positive standard deviation, got {s!r}")
        prior[select(robot, [pat], what="priors")] = s
    has_prior = np.isfinite(prior) & free
    scale = np.where(has_prior, prior, scale)

    T = log.n_samples
    out = np.zeros(T, dtype=bool)
    if holdout:
        out[holdout - 1 :: holdout] = True
    fit_log = log.take(~out)
    model = build_model(robot, fit_log, noise)
    full = build_model(robot, log, noise)
    fi = np.flatnonzero(free)
    nf = fi.size
    if fit_log.n_samples < 1:
        raise InputError(f"{log.source}: no samples left to fit after holding out every {holdout}")
    s_f = scale[fi]
    prior_rows = np.flatnonzero(has_prior[fi])

    def expand(z):
        x = np.zeros(len(names))
        x[fi] = z * s_f
        return x

    # Identifiability at the nominal robot, in scaled parameters z = x / scale.
    _, J0 = model.residuals(np.zeros(len(names)), jacobian=True)
    A = J0[:, fi] * s_f
    P = np.eye(nf)[prior_rows]
    _, sv, Vt = np.linalg.svd(np.vstack([A, P]), full_matrices=False)
    weak = sv < min_singular_value
    unobservable = tuple(
        _combination(Vt[k], [names[j] for j in fi], sv[k]) for k in np.flatnonzero(weak)
    )
    n_data = A.shape[0]

    def fun(z):
        y = model.residuals(expand(z))
        return np.concatenate([y, z])

    def jac(z):
        _, J = model.residuals(expand(z), jacobian=True)
        return np.vstack([J[:, fi] * s_f, np.eye(nf)])

    sol = least_squares(
        fun,
        np.zeros(nf),
        jac=jac,
        method="trf",
        loss=loss,
        max_nfev=int(max_evaluations),
        x_scale=1.0,
    )
    z = sol.x
    Jz = jac(z)
    H = Jz.T @ Jz
    cov_z = np.linalg.inv(H)
    cov = cov_z * np.outer(s_f, s_f)
    x = expand(z)
    sigma = np.zeros(len(names))
    sigma[fi] = np.sqrt(np.diag(cov))
    res = fun(z)
    dof = max(1, n_data - (nf - len(unobservable)))
    chi2 = float(np.sum(res[:n_data] ** 2) / dof)
    rows0 = full.rows(np.zeros(len(names)))
    rows1 = full.rows(x)

    def rms(rows, mask):
        return float(np.sqrt(np.mean(rows[mask] ** 2))) if mask.any() else None

    status = "ok" if sol.status > 0 else "not-converged"
    da, db, dr, _, phi = model.split(x)
    calibrated = robot.replace(
        exit_points=robot.exit_points + da,
        anchors=robot.anchors + db,
        drum_radius=robot.drum_radius + dr,
    )
    r0, r1 = rms(rows0, ~out), rms(rows1, ~out)
    if status == "ok":
        msg = (
            f"{nf} parameters from {fit_log.n_samples} samples: RMS length mismatch "
            f"{1e3 * r0:.4g} -> {1e3 * r1:.4g} mm"
        )
        if out.any():
            msg += f" ({1e3 * rms(rows0, out):.4g} -> {1e3 * rms(rows1, out):.4g} mm held out)"
        if unobservable:
            msg += f"; {len(unobservable)} combination(s) not observable, held by the prior"
    else:
        msg = (
            f"the fit did not converge in {sol.nfev} evaluations ({sol.message}); RMS length "
            f"mismatch {1e3 * r1:.4g} mm; no calibrated robot"
        )
    return CalibrationResult(
        names=names,
        estimate=x,
        sigma=sigma,
        free=free,
        covariance=cov,
        singular_values=sv,
        unobservable=unobservable,
        rms_before=r0,
        rms_after=r1,
        heldout_rms_before=rms(rows0, out),
        heldout_rms_after=rms(rows1, out),
        reduced_chi2=chi2,
        rows_before=rows0,
        rows_after=rows1,
        heldout=out,
        row_names=model.row_names,
        status=status,
        message=msg,
        evaluations=int(sol.nfev),
        robot=calibrated,
        imu_mount=exp_so3(phi),
    )


def _combination(v, names, s, keep: int = 6) -> dict:
    """The largest coefficients of a singular vector, by parameter name."""
    order = np.argsort(-np.abs(v))
    order = [k for k in order[:keep] if abs(v[k]) >= 0.1 * abs(v[order[0]])]
    sign = np.sign(v[order[0]])
    return {
        "singular_value": float(s),
        "combination": {names[k]: round(float(sign * v[k]), 4) for k in order},
    }
