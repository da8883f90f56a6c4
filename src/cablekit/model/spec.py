"""The robot description format: what a robot file says, validated with pydantic.

A robot file (YAML or JSON, SI units) is parsed into a :class:`RobotSpec`. Field-level
checks (types, shapes, signs, finiteness, unknown keys) happen here; cross-field checks
(names that refer to each other, the parallelogram geometry, the transmission's shape)
happen when the spec is compiled into a :class:`cablekit.model.robot.Robot`.

``cablekit schema`` prints the JSON Schema generated from these classes.
"""

from __future__ import annotations

import math
import numbers
import sys
from typing import Annotated, Any, Literal

from pydantic import BaseModel, BeforeValidator, ConfigDict, Field, WithJsonSchema

from ..inputs import printable, text_problem

__all__ = [
    "RobotSpec",
    "PlatformSpec",
    "CableSpec",
    "LoopSpec",
    "PulleySpec",
    "DrumSpec",
    "MotorSpec",
    "DirectPart",
    "ShaftPart",
    "DifferentialPart",
    "ParallelogramSpec",
    "StaticsSpec",
    "HomeSpec",
    "CableDefaults",
    "ExitPulleySpec",
]


MAX_MAGNITUDE = 1e12
"""Largest magnitude of any number in a robot file, in SI units (m, kg, N, rad, ...).

Far beyond any cable robot (1e12 m is seven times the Sun's distance), and small enough
that products and squares of such numbers (weights, moments, norms) stay finite.
"""

MIN_POSITIVE = 1e-12
"""Smallest value of a quantity that must be positive (a radius, a mass, a stiffness)."""

MAX_CABLES = 64
"""Most cable branches a robot may have (and most drums, motors, transmission parts and
parallelograms). Real robots have up to about 16; statics and the transmission's inverse
grow steeply with the count."""


def _number(x: Any, what: str = "a number", bound: float | None = MAX_MAGNITUDE) -> float:
    if isinstance(x, bool) or not isinstance(x, numbers.Real):
        raise ValueError(f"expected {what}, got {type(x).__name__} {_shown(x)}")
    try:
        v = float(x)
    except OverflowError:  # an int beyond the float range
        raise ValueError(
            f"expected a number of magnitude at most {bound or sys.float_info.max:g}, got "
            f"{_shown(x)}"
        ) from None
    if not math.isfinite(v):
        raise ValueError(f"expected a finite number, got {_shown(x)}")
    if bound is not None and abs(v) > bound:
        raise ValueError(
            f"expected a number of magnitude at most {bound:g} (SI units), got {_shown(x)}"
        )
    return v


def _shown(x: Any) -> str:
    if isinstance(x, int) and not isinstance(x, bool) and x.bit_length() > 1000:
        return f"an integer of about {int(x.bit_length() * 0.30103) + 1} digits"
    return printable(repr(x), 60)


def _check_vector(x: Any, n: int, bound: float | None = MAX_MAGNITUDE) -> list[float]:
    if not isinstance(x, list | tuple):
        raise ValueError(f"expected {n} numbers, got {type(x).__name__} {_shown(x)}")
    if len(x) != n:
        raise ValueError(f"expected {n} numbers, got {len(x)}")
    return [_number(v, bound=bound) for v in x]


_NUMBER_SCHEMA = {"type": "number", "minimum": -MAX_MAGNITUDE, "maximum": MAX_MAGNITUDE}


def _vector(n: int):
    return Annotated[
        list[float],
        BeforeValidator(lambda x: _check_vector(x, n)),
        WithJsonSchema({"type": "array", "items": _NUMBER_SCHEMA, "minItems": n, "maxItems": n}),
    ]


def _direction(x: Any) -> list[float]:
    # A direction has no unit and no size limit: it is normalised (scaled first) on load.
    return _check_vector(x, 3, bound=None)


def _finite(x: Any) -> float:
    return _number(x)


Vec3 = _vector(3)
Vec2 = _vector(2)
Vec4 = _vector(4)
Direction = Annotated[
    list[float],
    BeforeValidator(_direction),
    WithJsonSchema({"type": "array", "items": {"type": "number"}, "minItems": 3, "maxItems": 3}),
]
Finite = Annotated[float, BeforeValidator(_finite), WithJsonSchema(_NUMBER_SCHEMA)]


def _positive(x: Any) -> float:
    v = _number(x)
    if v < MIN_POSITIVE:
        raise ValueError(f"expected a positive number >= {MIN_POSITIVE:g}, got {_shown(x)}")
    return v


def _non_negative(x: Any) -> float:
    v = _number(x)
    if v < 0:
        raise ValueError(f"expected a number >= 0, got {_shown(x)}")
    return v


def _non_zero(x: Any) -> float:
    v = _number(x)
    if abs(v) < MIN_POSITIVE:
        raise ValueError(
            f"expected a non-zero number (magnitude >= {MIN_POSITIVE:g}), got {_shown(x)}"
        )
    return v


NonZero = Annotated[
    float,
    BeforeValidator(_non_zero),
    WithJsonSchema(
        {
            **_NUMBER_SCHEMA,
            "not": {"exclusiveMinimum": -MIN_POSITIVE, "exclusiveMaximum": MIN_POSITIVE},
        }
    ),
]
Positive = Annotated[
    float,
    BeforeValidator(_positive),
    WithJsonSchema({"type": "number", "minimum": MIN_POSITIVE, "maximum": MAX_MAGNITUDE}),
]
NonNegative = Annotated[
    float,
    BeforeValidator(_non_negative),
    WithJsonSchema({"type": "number", "minimum": 0, "maximum": MAX_MAGNITUDE}),
]


def _limits(x: Any) -> list[float]:
    v = _check_vector(x, 2)
    if v[0] < 0:
        raise ValueError(f"tau_min must be >= 0 (cables cannot push), got {v[0]}")
    if v[0] > v[1]:
        raise ValueError(f"expected [tau_min, tau_max] with tau_min <= tau_max, got {v}")
    if v[1] <= 0:
        raise ValueError(f"tau_max must be > 0 (a cable that carries no load), got {v[1]}")
    return v


TensionLimits = Annotated[
    list[float],
    BeforeValidator(_limits),
    WithJsonSchema(
        {
            "type": "array",
            "items": {"type": "number", "minimum": 0, "maximum": MAX_MAGNITUDE},
            "minItems": 2,
            "maxItems": 2,
            "description": "[tau_min, tau_max] in N",
        }
    ),
]


MAX_NAME_LENGTH = 200
"""Longest name (of the robot, a cable, a drum, a motor ...), in characters."""


def _name(x: Any) -> str:
    # Names may be written as numbers in YAML (cable 1); keep them as strings.
    if isinstance(x, bool) or not isinstance(x, str | int):
        raise ValueError(f"expected a name (string), got {type(x).__name__} {_shown(x)}")
    if isinstance(x, int) and abs(x) >= 10**MAX_NAME_LENGTH:
        raise ValueError(
            f"expected a name of at most {MAX_NAME_LENGTH} characters, got {_shown(x)}"
        )
    s = str(x)
    if not s.strip():
        raise ValueError("expected a non-empty name")
    if len(s) > MAX_NAME_LENGTH:
        raise ValueError(f"expected a name of at most {MAX_NAME_LENGTH} characters, got {len(s)}")
    # Names reach terminals, logs and written files: no escapes or invisible characters.
    bad = text_problem(s, name=True)
    if bad:
        raise ValueError(f"a name may not contain a {bad}, got {_shown(s)}")
    return s


Name = Annotated[
    str,
    BeforeValidator(_name),
    WithJsonSchema(
        {
            "anyOf": [
                {"type": "string", "minLength": 1, "maxLength": MAX_NAME_LENGTH},
                {"type": "integer"},
            ]
        }
    ),
]


def _description(x: Any) -> str:
    if not isinstance(x, str):
        raise ValueError(f"expected text, got {type(x).__name__} {_shown(x)}")
    bad = text_problem(x)  # tabs and line breaks are fine in free text
    if bad:
        raise ValueError(f"the text may not contain a {bad}")
    return x


Description = Annotated[str, BeforeValidator(_description), WithJsonSchema({"type": "string"})]


def _at_most(n: int, what: str):
    def check(x: Any) -> Any:
        if isinstance(x, list | tuple) and len(x) > n:
            raise ValueError(f"at most {n} {what} are supported, got {len(x)}")
        return x

    return BeforeValidator(check)


def _inertia(x: Any) -> list[list[float]]:
    if isinstance(x, list | tuple) and len(x) == 3 and all(not isinstance(r, list) for r in x):
        d = [_non_negative(v) for v in x]
        return [[d[0], 0.0, 0.0], [0.0, d[1], 0.0], [0.0, 0.0, d[2]]]
    if not isinstance(x, list | tuple) or len(x) != 3:
        raise ValueError(f"expected 3 principal moments or a 3x3 matrix, got {_shown(x)}")
    rows = [_check_vector(r, 3) for r in x]
    for i in range(3):
        for j in range(3):
            if abs(rows[i][j] - rows[j][i]) > 1e-12 * (1 + abs(rows[i][j])):
                raise ValueError("expected a symmetric 3x3 inertia matrix")
    return rows


Inertia = Annotated[
    list[list[float]],
    BeforeValidator(_inertia),
    WithJsonSchema(
        {
            "description": "kg m^2 about the centre of mass in F1: 3 principal moments "
            "(diagonal) or a symmetric 3x3 matrix",
            "oneOf": [
                {"type": "array", "items": _NUMBER_SCHEMA, "minItems": 3, "maxItems": 3},
                {
                    "type": "array",
                    "minItems": 3,
                    "maxItems": 3,
                    "items": {
                        "type": "array",
                        "items": _NUMBER_SCHEMA,
                        "minItems": 3,
                        "maxItems": 3,
                    },
                },
            ],
        }
    ),
]


class _Spec(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, populate_by_name=True)


class PlatformSpec(_Spec):
    """The moving platform (MP)."""

    motion: Literal["spatial", "translational", "planar", "planar-point", "point"] = Field(
        description="spatial: 6 DOF; translational: orientation held at I by the mechanism "
        "(CDSMG); planar: a rigid body in a coordinate plane (see `plane`); planar-point: "
        "a point mass in a coordinate plane; point: a point mass in space."
    )
    plane: Literal["xy", "xz", "yz"] | None = Field(
        default=None,
        description="planar and planar-point robots only: the coordinate plane they live in "
        "(default xy). Coordinates: x, y, yaw (xy); x, z, pitch (xz); y, z, roll (yz); "
        "every exit point, anchor, home position and gravity has 0 along the normal axis.",
    )
    mass: Positive = Field(description="kg")
    center_of_mass: Vec3 = Field(default=[0.0, 0.0, 0.0], description="c in F1 (m)")
    inertia: Inertia | None = Field(
        default=None, description="kg m^2; default: uniform box of `size` and `mass`"
    )
    size: Vec3 = Field(default=[0.0, 0.0, 0.0], description="box edges along x1, y1, z1 (m)")


class ExitPulleySpec(_Spec):
    """A swivel (guide) pulley at a cable's exit point (docs/cable-models.md).

    The exit point is where the cable meets the wheel, on the swivel axis; the wheel turns
    about the axis so that its plane holds the anchor, and the cable wraps over it and
    leaves at the tangent point towards the anchor.
    """

    radius: Positive = Field(description="wheel radius r, to the cable's centre line (m)")
    axis: Direction = Field(
        description="swivel axis in F0, pointing the way the cable travels from its winch "
        "into the wheel (normalised on load)"
    )
    max_wrap: Positive = Field(
        default=math.pi,
        description="largest wrap angle the pulley allows (rad), at most 2 pi; default pi: "
        "beyond it the cable would leave back past the incoming cable",
    )


class CableDefaults(_Spec):
    """Values every cable inherits unless it gives its own."""

    tension_limits: TensionLimits | None = None
    stiffness: Positive | None = Field(default=None, description="axial stiffness EA (N)")
    damping: NonNegative = Field(
        default=0.0, description="Kelvin-Voigt damping c*L (N s); branch damping is this / L"
    )
    diameter: NonNegative = Field(default=0.0, description="m, for interference checks")
    linear_density: NonNegative = Field(default=0.0, description="kg/m")
    max_speed: Positive | None = Field(default=None, description="paid-out speed limit (m/s)")
    drum_radius: Positive | None = Field(
        default=None,
        description="radius of every drum when `drums` is not given (one drum per cable, m)",
    )
    exit_pulley: ExitPulleySpec | None = Field(
        default=None, description="a swivel pulley at every exit point; default: none"
    )


class CableSpec(_Spec):
    """One cable branch from its exit point A_i to its anchor B_i."""

    name: Name
    exit: Vec3 = Field(description="a_i in F0 (m)")
    anchor: Vec3 = Field(description="b_i in F1 (m)")
    drum: Name | None = Field(default=None, description="drum it winds on; default: its name")
    tension_limits: TensionLimits | None = None
    stiffness: Positive | None = None
    damping: NonNegative | None = None
    diameter: NonNegative | None = None
    linear_density: NonNegative | None = None
    max_speed: Positive | None = None
    exit_pulley: ExitPulleySpec | None = Field(
        default=None, description="a swivel pulley at the exit point; default: the defaults'"
    )


class PulleySpec(_Spec):
    """The pulley embedded in the platform."""

    center: Vec3 = Field(default=[0.0, 0.0, 0.0], description="in F1 (m)")
    axis: Direction = Field(
        default=[0.0, 0.0, 1.0], description="rotation axis in F1 (normalised on load)"
    )
    radius: Positive = Field(description="r_p (m)")
    inertia: NonNegative = Field(default=0.0, description="kg m^2 about the axis")
    friction: NonNegative = Field(default=0.0, description="viscous, N m s/rad")


class LoopSpec(_Spec):
    """A cable loop: two branches of one cable wrapped around the embedded pulley."""

    name: Name = "loop"
    branches: Annotated[list[Name], Field(min_length=2, max_length=2)]
    signs: Annotated[list[Literal[-1, 1]], Field(min_length=2, max_length=2)] = Field(
        default=[-1, 1],
        description="e_i: rho_i = l_i + e_i r_p alpha. [-1, 1]: a positive alpha reels the "
        "first branch in and pays the second out.",
    )
    pulley: PulleySpec


class DrumSpec(_Spec):
    name: Name
    radius: Positive = Field(description="r_w (m)")


class MotorSpec(_Spec):
    name: Name
    torque_limit: Positive | None = Field(default=None, description="N m")
    speed_limit: Positive | None = Field(default=None, description="rad/s")


class DirectPart(_Spec):
    """A drum driven directly (or through a belt of the given ratio) by a motor."""

    type: Literal["direct"]
    motor: Name
    drum: Name
    ratio: NonZero = Field(default=1.0, description="drum turns per motor turn (non-zero)")


class ShaftPart(_Spec):
    """Several drums on one motor's shaft (they turn together)."""

    type: Literal["shaft"]
    motor: Name
    drums: Annotated[list[Name], Field(min_length=1)]
    ratio: NonZero = Field(default=1.0, description="drum turns per motor turn (non-zero)")


class DifferentialPart(_Spec):
    """A differential: drum on one sun, carrier and other sun driven by motors.

    omega_carrier = (omega_sun + omega_output) / 2, so output = 2 carrier - sun.
    """

    type: Literal["differential"]
    carrier: Name
    sun: Name
    output: Name
    ratio: NonZero = Field(default=1.0, description="drum turns per motor turn (non-zero)")


TransmissionPart = Annotated[DirectPart | ShaftPart | DifferentialPart, Field(discriminator="type")]


class ParallelogramSpec(_Spec):
    """A declared parallelogram: two sides, each one branch or the mean of several."""

    name: Name | None = None
    sides: Annotated[
        list[Annotated[list[Name], Field(min_length=1)]], Field(min_length=2, max_length=2)
    ] = Field(description='e.g. [["1", "2"], ["3"]]: virtual cable 12 with cable 3')


class StaticsSpec(_Spec):
    model: Literal["full", "translational"] = Field(
        default="full",
        description="full: all platform rows + pulley; translational: force rows + pulley",
    )
    models: Annotated[list[Literal["full", "translational"]], Field(min_length=1)] = Field(
        default=["full", "translational"],
        description="the static models that are meaningful for this robot",
    )
    pulley_load: Literal["platform", "environment"] = Field(
        default="platform",
        description="platform: the paper's form (moment exchanged with the MP); "
        "environment: the load also acts on the MP moment rows",
    )
    cable_model: Literal["straight", "elastic", "catenary"] = Field(
        default="straight",
        description="straight: rigid massless segments; elastic: straight segments "
        "stretched by their tension (needs stiffness); catenary: the elastic catenary of "
        "cables with weight (linear_density) and stiffness (docs/cable-models.md)",
    )


class EulerSpec(_Spec):
    """Orientation as Euler angles in a sequence (docs/conventions.md)."""

    sequence: str = Field(description="e.g. xyz (extrinsic, roll-pitch-yaw) or ZYX (intrinsic)")
    angles: Vec3 = Field(description="the three angles, in the sequence's order")


class HomeSpec(_Spec):
    position: Vec3
    alpha: Finite = 0.0
    rpy: Vec3 = Field(default=[0.0, 0.0, 0.0], description="roll, pitch, yaw")
    quaternion: Vec4 | None = Field(default=None, description="[w, x, y, z], unit")
    rotation: Annotated[list[Vec3], Field(min_length=3, max_length=3)] | None = Field(
        default=None, description="rotation matrix F1 in F0, 3 rows"
    )
    euler: EulerSpec | None = None
    degrees: bool = Field(default=False, description="rpy and euler angles in degrees")


class BoundsSpec(_Spec):
    x: Vec2
    y: Vec2
    z: Vec2


class RobotSpec(_Spec):
    """A complete robot description."""

    name: Name
    description: Description = ""
    gravity: Vec3 = Field(default=[0.0, 0.0, -9.81], description="m/s^2 in F0")
    platform: PlatformSpec
    home: HomeSpec
    cable_defaults: CableDefaults = CableDefaults()
    cables: Annotated[
        list[CableSpec],
        _at_most(MAX_CABLES, "cable branches"),
        Field(min_length=1, max_length=MAX_CABLES),
    ]
    loops: Annotated[list[LoopSpec], Field(max_length=1)] = []
    drums: Annotated[
        list[DrumSpec], _at_most(MAX_CABLES, "drums"), Field(max_length=MAX_CABLES)
    ] = []
    motors: Annotated[
        list[MotorSpec], _at_most(MAX_CABLES, "motors"), Field(max_length=MAX_CABLES)
    ] = []
    transmission: Annotated[
        list[TransmissionPart],
        _at_most(MAX_CABLES, "transmission parts"),
        Field(max_length=MAX_CABLES),
    ] = []
    parallelograms: Annotated[
        list[ParallelogramSpec],
        _at_most(MAX_CABLES, "parallelograms"),
        Field(max_length=MAX_CABLES),
    ] = []
    parallelogram_tolerance: Positive = Field(default=1e-3, description="m")
    statics: StaticsSpec = StaticsSpec()
    frame: BoundsSpec | None = Field(default=None, description="frame box (m)")
    workspace: BoundsSpec | None = Field(default=None, description="default grid bounds (m)")


def json_schema() -> dict:
    """The JSON Schema of the robot description format."""
    schema = RobotSpec.model_json_schema()
    schema["$schema"] = "https://json-schema.org/draft/2020-12/schema"
    schema["title"] = "cablekit robot description"
    return schema
