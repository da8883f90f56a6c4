"""Elastic-cable simulation: a digital twin of the CDSMG's tilt experiment.

- :mod:`.dynamics`: the model (6-DOF platform, embedded pulley, elastic unilateral
  Kelvin-Voigt cables, gravity) and its NumPy right-hand side;
- :mod:`.kernels`: the compiled right-hand side and fixed-step RK4 integrator (Numba);
- :mod:`.catenary`, :mod:`.catenary_kernels`: catenary cables (``cable_model="catenary"``):
  their forces, energy and tangent stiffness, and their compiled integrator;
- :mod:`.stiffness`: stiffness and mass matrices, natural frequencies;
- :mod:`.equilibrium`: static equilibrium by minimum potential energy, tilt compliance;
- :mod:`.simulator`: drums driven by motor angles through the transmission, :func:`simulate`;
- :mod:`.errors_model`: seeded set-up errors, Monte Carlo on all cores;
- :mod:`.sensors`: a simulated IMU;
- :mod:`.experiment`: the paper's tilt experiment (Fig. 12 analogue);
- :mod:`.result`: :class:`SimulationResult` with ``.plot()`` and ``.save()``.

See ``docs/simulation.md`` for the derivation and the comparison with the paper.
"""

from .dynamics import Drive, DynamicsModel, dynamics_model, energy, rhs, state_from_pose
from .equilibrium import (
    EquilibriumResult,
    TiltCompliance,
    equilibrium_from_motor_angles,
    potential_energy,
    static_equilibrium,
    tilt_compliance,
)
from .errors_model import ErrorModel, ErrorSample, MonteCarloResult, monte_carlo, perturb_robot
from .experiment import DEFAULT_ERRORS, TiltExperiment, run_tilt_experiment
from .result import SUMMARY_KEYS, SimulationResult
from .sensors import ImuReading, imu_angles
from .simulator import SimulationOptions, default_step, drive_from_trajectory, simulate
from .stiffness import (
    ModalResult,
    generalized_forces,
    mass_matrix,
    modal_analysis,
    stiffness_matrix,
)

__all__ = [
    "DEFAULT_ERRORS",
    "SUMMARY_KEYS",
    "Drive",
    "DynamicsModel",
    "EquilibriumResult",
    "ErrorModel",
    "ErrorSample",
    "ImuReading",
    "ModalResult",
    "MonteCarloResult",
    "SimulationResult",
    "TiltCompliance",
    "TiltExperiment",
    "default_step",
    "drive_from_trajectory",
    "dynamics_model",
    "energy",
    "equilibrium_from_motor_angles",
    "generalized_forces",
    "imu_angles",
    "mass_matrix",
    "modal_analysis",
    "monte_carlo",
    "perturb_robot",
    "potential_energy",
    "rhs",
    "run_tilt_experiment",
    "SimulationOptions",
    "simulate",
    "state_from_pose",
    "static_equilibrium",
    "stiffness_matrix",
    "tilt_compliance",
]
