"""Robot descriptions: the file format (spec), the compiled robot, loading and built-ins."""

from .io import builtin_names, builtin_text, load_robot, load_spec, parse_spec, spec_to_yaml
from .robot import MOTIONS, TWIST, Parallelogram, Pulley, Robot
from .spec import RobotSpec, json_schema

__all__ = [
    "MOTIONS",
    "TWIST",
    "Parallelogram",
    "Pulley",
    "Robot",
    "RobotSpec",
    "builtin_names",
    "builtin_text",
    "json_schema",
    "load_robot",
    "load_spec",
    "parse_spec",
    "spec_to_yaml",
]
