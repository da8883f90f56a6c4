"""Identification of a robot's geometric errors from its logs.

:func:`identify` fits the parameters of :mod:`cablekit.calibration.parameters` to a log by
weighted nonlinear least squares (``scipy.optimize.least_squares``, a robust loss on
request) with one of two forward models and its analytic Jacobian: the rigid model of
:mod:`cablekit.calibration.model` (cable lengths against the measured positions) or the
elastic model of :mod:`cablekit.calibration.elastic` (the pose predicted through the elastic
static equilibrium from the motor angles, against the IMU and any measured positions).
Parameters not selected stay at their nominal values; any parameter may have a Gaussian
prior (mean: nominal).

Identifiability: before the fit, the whitened Jacobian (data rows and the rows of the
priors given) is scaled column by column with each parameter's typical error
(:data:`DEFAULT_SCALE`, or its prior sigma) and decomposed by SVD. A right singular vector
whose singular value is below ``min_singular_value`` (default 1: the data would determine
that combination of errors no better than its typical size) is *not observable*: it is
reported by parameter name, with what would make it observable (for a log without
positions: whether logged positions would). The fit is regularised: every free parameter
without a prior of its own has a Gaussian prior of its typical size about the nominal
value (the estimate is the maximum a posteriori), so an unobservable combination stays at
the nominal value with sigma of its typical size, and a fit from few poses cannot drift
along a direction the data do not see (such directions turn with the estimate, so a
constraint along the ones seen at the nominal robot would not hold them). The fit is never
silently ill-conditioned.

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
from ..model.spec import MAX_MAGNITUDE, MIN_POSITIVE
from ..results import Result, jsonable, new_axes
from .elastic import build_elastic_model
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
        RMS of the fitted samples' mismatch at the nominal and identified robot: of the
        cable lengths (m, rigid model), or of the orientation against the IMU (rad, elastic
        model; of the positions (m) without an IMU). See ``quantity``.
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
    model : str
        ``rigid`` or ``elastic``.
    quantity : str
        What ``rms_*`` measure: ``length`` (m), ``orientation`` (rad) or ``position`` (m).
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
    model: str = "rigid"
    quantity: str = "length"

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
                "model": self.model,
                "quantity": self.quantity,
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

    @property
    def unit(self) -> tuple[str, float]:
        """The printed unit of ``rms_*`` and its factor from SI: ``('mm', 1e3)`` or
        ``('deg', 180 / pi)``."""
        return ("deg", float(np.degrees(1.0))) if self.quantity == "orientation" else ("mm", 1e3)

    def sample_mismatch(self, rows) -> np.ndarray:
        """RMS over each sample's rows of ``quantity`` (T,), in SI units."""
        rows = np.asarray(rows)
        if self.model == "elastic":
            rows = rows[:, 0:3]  # the IMU rows, or the position rows without an IMU
        return np.sqrt(np.mean(rows**2, axis=1))

    def plot(self, ax=None):
        """RMS mismatch per sample (mm or deg) before and after, held-out samples marked."""
        ax = new_axes(ax, feature="CalibrationResult.plot")
        unit, f = self.unit
        k = np.arange(self.heldout.size)
        for rows, lab in ((self.rows_before, "nominal"), (self.rows_after, "calibrated")):
            ax.semilogy(k, f * self.sample_mismatch(rows), ".", label=lab)
        h = self.heldout
        if h.any():
            ax.semilogy(
                k[h],
                f * self.sample_mismatch(self.rows_after)[h],
                "o",
                mfc="none",
                color="C3",
                label="held out",
            )
        ax.set_xlabel("sample")
        ax.set_ylabel(f"RMS {self.quantity} mismatch ({unit})")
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
    model: str = "auto",
    loss: str = "linear",
    holdout: int = 5,
    min_singular_value: float = 1.0,
    max_evaluations: int = 100,
) -> CalibrationResult:
    """Identify the geometric errors of ``robot`` from ``log``.

    Parameters
    ----------
    robot : Robot
        The nominal robot.
    log : RobotLog
        Motor angles with measured positions (rigid model), or with the IMU, positions or
        both (elastic model).
    params : sequence of str, optional
        Patterns of the parameters to fit (see :func:`cablekit.calibration.parameters.select`);
        default every parameter (``imu_mount`` only with an IMU).
    priors : dict of str -> float, optional
        Pattern -> prior standard deviation (m, rad) about the nominal value.
    noise : Noise, optional
        Sensor noise for the weights.
    model : {'auto', 'rigid', 'elastic'}
        The forward model: ``rigid`` compares cable lengths at the measured positions;
        ``elastic`` predicts the pose through the elastic static equilibrium and compares it
        with the IMU (and the positions, when logged). ``auto``: rigid when the log has
        positions, elastic otherwise.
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
        ``status`` ``not-converged`` when the least-squares fit stops before converging or,
        for the elastic model, an equilibrium is not found at the estimate.

    Raises
    ------
    InputError
        Bad options, a selection that names no parameter, ``imu_mount`` without an IMU
        channel, a log without the channels of its model, a log with no samples left to
        fit. (Fewer rows than parameters is not an error: the combinations the rows cannot
        see are reported and held at nominal.)
    """
    from scipy.optimize import least_squares

    robot.require("calibration from motor angles", "drum_radius")
    noise = Noise() if noise is None else noise
    if model not in ("auto", "rigid", "elastic"):
        raise InputError(f"model: expected auto, rigid or elastic, got {model!r}")
    if loss not in ("linear", "soft_l1", "huber", "cauchy", "arctan"):
        raise InputError(f"loss: expected linear, soft_l1, huber, cauchy or arctan, got {loss!r}")
    if int(holdout) < 0 or int(holdout) == 1:
        raise InputError(f"holdout: expected 0 or an integer >= 2, got {holdout!r}")
    if not (np.isfinite(min_singular_value) and min_singular_value > 0):
        raise InputError(
            f"min_singular_value: expected a positive number, got {min_singular_value!r}"
        )
    if model == "auto":
        model = "rigid" if log.position is not None else "elastic"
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
        if not MIN_POSITIVE <= s <= MAX_MAGNITUDE:
            # The prior scales its parameter's column: 1e308 overflows the solver's products.
            raise InputError(
                f"priors[{pat!r}]: expected a standard deviation from {MIN_POSITIVE:g} to "
                f"{MAX_MAGNITUDE:g} (m, rad), got {s:g}"
            )
        prior[select(robot, [pat], what="priors")] = s
    has_prior = np.isfinite(prior) & free
    scale = np.where(has_prior, prior, scale)

    T = log.n_samples
    out = np.zeros(T, dtype=bool)
    if holdout:
        out[holdout - 1 :: holdout] = True
    fit_log = log.take(~out)
    if fit_log.n_samples < 1:
        raise InputError(f"{log.source}: no samples left to fit after holding out every {holdout}")
    build = build_model if model == "rigid" else build_elastic_model
    fitted = build(robot, fit_log, noise)
    full = build(robot, log, noise)
    fi = np.flatnonzero(free)
    nf = fi.size
    s_f = scale[fi]
    prior_rows = np.flatnonzero(has_prior[fi])

    def expand(z):
        x = np.zeros(len(names))
        x[fi] = z * s_f
        return x

    # Identifiability at the nominal robot, in scaled parameters z = x / scale.
    _, J0 = fitted.residuals(np.zeros(len(names)), jacobian=True)
    A = J0[:, fi] * s_f
    P = np.eye(nf)[prior_rows]
    _, sv, Vt = np.linalg.svd(np.vstack([A, P]), full_matrices=False)
    weak = np.flatnonzero(sv < min_singular_value)
    # What would make a weak combination observable: for a log without positions, the rows
    # that logged positions (at the default noise) would add.
    extra = None
    if model == "elastic" and log.position is None:
        extra = fitted.position_rows(np.zeros(len(names)))[:, fi] * s_f / noise.position
    unobservable = tuple(
        _combination(
            Vt[k],
            [names[j] for j in fi],
            sv[k],
            hint=_hint(Vt[k], A, P, extra, min_singular_value, model),
        )
        for k in weak
    )
    n_data = A.shape[0]

    def fun(z):
        y = fitted.residuals(expand(z))
        return np.concatenate([y, z])

    def jac(z):
        _, J = fitted.residuals(expand(z), jacobian=True)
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
    if model == "rigid":
        quantity = "length"
        cols = slice(None)
    else:
        quantity = "orientation" if has_imu else "position"
        cols = slice(0, 3)

    def rms(rows, mask):
        return float(np.sqrt(np.mean(rows[mask][:, cols] ** 2))) if mask.any() else None

    status = "ok" if sol.status > 0 else "not-converged"
    unsettled = np.flatnonzero(~full.converged(x)) if model == "elastic" else np.array([], int)
    da, db, dr, _, phi = fitted.split(x)
    calibrated = robot.replace(
        exit_points=robot.exit_points + da,
        anchors=robot.anchors + db,
        drum_radius=robot.drum_radius + dr,
    )
    r0, r1 = rms(rows0, ~out), rms(rows1, ~out)
    unit, f = ("deg", float(np.degrees(1.0))) if quantity == "orientation" else ("mm", 1e3)
    what = f"RMS {quantity} mismatch"
    if status == "ok" and unsettled.size:
        status = "not-converged"
        msg = (
            f"no elastic equilibrium at the estimate for sample(s) "
            f"{', '.join(map(str, unsettled[:5].tolist()))}; {what} {f * r1:.4g} {unit}; "
            "no calibrated robot"
        )
    elif status == "ok":
        msg = (
            f"{nf} parameters from {fit_log.n_samples} samples ({model} model): {what} "
            f"{f * r0:.4g} -> {f * r1:.4g} {unit}"
        )
        if out.any():
            msg += f" ({f * rms(rows0, out):.4g} -> {f * rms(rows1, out):.4g} {unit} held out)"
        if unobservable:
            msg += "; " + _unobservable_message(unobservable, log.channels)
    else:
        msg = (
            f"the fit did not converge in {sol.nfev} evaluations ({sol.message}); {what} "
            f"{f * r1:.4g} {unit}; no calibrated robot"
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
        row_names=fitted.row_names,
        status=status,
        message=msg,
        evaluations=int(sol.nfev),
        robot=calibrated,
        imu_mount=exp_so3(phi),
        model=model,
        quantity=quantity,
    )


def _hint(v, A, P, extra, threshold, model) -> str:
    """What would make the combination ``v`` observable."""
    if extra is not None:
        seen = np.sqrt(np.sum((A @ v) ** 2) + np.sum((P @ v) ** 2) + np.sum((extra @ v) ** 2))
        if seen >= threshold:
            return "add positions (x, y, z)"
    if model == "elastic":
        return "poses that turn the platform differently (cablekit calibrate plan), or a prior"
    return "poses farther apart (cablekit calibrate plan), or a prior"


def _unobservable_message(unobservable, channels) -> str:
    seen = [c for c in channels if c in ("imu", "position")]
    sources = (" and ".join(seen) or "the encoders") + (" alone" if len(seen) < 2 else "")
    lead = []
    for u in unobservable:
        top = next(iter(u["combination"]))
        if top not in lead:
            lead.append(top)
    shown = ", ".join(lead[:4]) + (", ..." if len(lead) > 4 else "")
    with_pos = sum(u["hint"].startswith("add positions") for u in unobservable)
    text = (
        f"{len(unobservable)} combination(s) not observable from {sources}, held at "
        f"nominal by the prior (led by {shown})"
    )
    if with_pos:
        text += f"; adding positions (x, y, z) would make {with_pos} of them observable"
    return text


def _combination(v, names, s, keep: int = 6, hint: str = "") -> dict:
    """The largest coefficients of a singular vector, by parameter name, and the hint."""
    order = np.argsort(-np.abs(v))
    order = [k for k in order[:keep] if abs(v[k]) >= 0.1 * abs(v[order[0]])]
    sign = np.sign(v[order[0]])
    return {
        "singular_value": float(s),
        "combination": {names[k]: round(float(sign * v[k]), 4) for k in order},
        "hint": hint,
    }
