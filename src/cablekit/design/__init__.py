"""Design optimisation of the cable arrangement (exit points and anchors).

The paper's open problem: choose the exit and anchor points "following a proper design
strategy, maximizing, for example, the workspace and the wrench capability". A
:mod:`design space <cablekit.design.space>` says where the points may move (parallelograms
kept by construction); :mod:`objectives <cablekit.design.objectives>` score a design with
the workspace engine; :func:`optimize_design` runs a persistent, resumable, parallel Optuna
study and writes the best design as a robot file.

Examples
--------
>>> from cablekit.design import optimize_design
>>> result = optimize_design("cdsmg-b", out="study", objectives="volume", trials=200)
>>> result.best_value, result.best_robot  # doctest: +SKIP
"""

from .objectives import (
    CONSTRAINTS,
    LOCK_MEASURES,
    OBJECTIVES,
    DaskClient,
    DesignEvaluation,
    DesignProblem,
    evaluate_design,
    lock_stiffness,
    make_problem,
)
from .optimize import DesignResult, load_result, optimize_design, pareto_front
from .space import (
    DesignSpace,
    DesignSpaceSpec,
    compile_space,
    default_regions,
    default_space,
    load_space,
    parse_space,
    space_to_yaml,
)
from .storage import open_storage
from .study import SAMPLERS

__all__ = [
    "CONSTRAINTS",
    "LOCK_MEASURES",
    "OBJECTIVES",
    "SAMPLERS",
    "DaskClient",
    "DesignEvaluation",
    "DesignProblem",
    "DesignResult",
    "DesignSpace",
    "DesignSpaceSpec",
    "compile_space",
    "default_regions",
    "default_space",
    "evaluate_design",
    "load_result",
    "load_space",
    "lock_stiffness",
    "make_problem",
    "open_storage",
    "optimize_design",
    "pareto_front",
    "parse_space",
    "space_to_yaml",
]
