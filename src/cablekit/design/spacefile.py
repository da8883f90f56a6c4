"""The design-space file format: a validated mapping of regions, fixed parts and symmetry.

See :mod:`cablekit.design.space` for what the regions mean and how a space is compiled
over a base robot. Every key is optional and unknown keys are refused; errors name the
field (``exits.x``, ``cables.5.anchor``), what was expected and what was given.
"""

from __future__ import annotations

from pathlib import Path
from typing import Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, ValidationError, field_validator

from ..errors import InputError
from ..inputs import path_kind, read_yaml

__all__ = [
    "Box",
    "CableRegions",
    "DesignSpaceSpec",
    "REGION_WORDS",
    "Region",
    "Symmetry",
    "load_space",
    "parse_space",
    "space_to_yaml",
]

AXES = "xyz"


class Box(BaseModel):
    """An axis-aligned box ``{x: [lo, hi], y: [lo, hi], z: [lo, hi]}`` (m)."""

    model_config = ConfigDict(extra="forbid", frozen=True)
    x: tuple[float, float]
    y: tuple[float, float]
    z: tuple[float, float]

    @field_validator("x", "y", "z")
    @classmethod
    def _interval(cls, v):
        lo, hi = v
        if not (np.isfinite(lo) and np.isfinite(hi)):
            raise ValueError(f"expected finite numbers, got [{lo}, {hi}]")
        if lo > hi:
            raise ValueError(f"empty interval [{lo}, {hi}]: expected lo <= hi")
        return (float(lo), float(hi))

    def array(self) -> np.ndarray:
        return np.array([self.x, self.y, self.z], dtype=float)


Region = Box | Literal["fixed", "default"]


class CableRegions(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)
    exit: Region | None = None
    anchor: Region | None = None


class Symmetry(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)
    plane: Literal["yz", "xz"]
    mirror: dict[str, str]


class DesignSpaceSpec(BaseModel):
    """The design-space file, validated (see the module docstring for the format)."""

    model_config = ConfigDict(extra="forbid", frozen=True)
    exits: Region = "default"
    anchors: Region = "default"
    cables: dict[str, CableRegions] = {}
    fixed: list[str] = []
    symmetry: Symmetry | None = None


REGION_WORDS = "a box {x: [lo, hi], y: [lo, hi], z: [lo, hi]} (m), 'fixed' or 'default'"


def _problems(err: ValidationError, prefix: str = "") -> list[str]:
    """One line per field: ``field: what was expected (given ...)``.

    A region is a box or a word (a union), and pydantic reports every alternative. A mapping
    was meant as a box, so only the box's own problems are shown; anything else gets one
    line saying what a region may be.
    """
    lines: dict[str, str] = {}
    regions: dict[str, str] = {}  # field -> "expected a region" line
    detailed: set[str] = set()  # regions given as a mapping with a bad field
    for e in err.errors():
        loc = [str(p) for p in e["loc"]]
        given = e.get("input")
        shown = f" (given {given!r})" if given is not None else ""
        tags = [i for i, p in enumerate(loc) if p == "Box" or p.startswith("literal[")]
        if tags:
            j = tags[0]
            top = ".".join(loc[:j])
            if loc[j] == "Box" and len(loc) > j + 1:
                detailed.add(top)
                loc = loc[:j] + loc[j + 1 :]
            else:
                regions.setdefault(top, f"{prefix}{top}: expected {REGION_WORDS}{shown}")
                continue
        where = ".".join(loc)
        msg = e["msg"].removeprefix("Value error, ")
        if e["type"] == "extra_forbidden":
            msg = "unknown key"
        elif e["type"] == "missing":
            msg = "missing" + (" (expected [lo, hi], m)" if loc[-1] in AXES else "")
            shown = ""
        lines.setdefault(where, f"{prefix}{where}: {msg}{shown}")
    for top, line in regions.items():
        if top not in detailed:
            lines.setdefault(top, line)
    return list(lines.values())


def parse_space(data, source: str = "design space") -> DesignSpaceSpec:
    """Validate a design-space mapping; errors name the field.

    Parameters
    ----------
    data : dict or None
        The parsed file (None: every default).
    source : str
        Where it came from, named in errors.

    Returns
    -------
    DesignSpaceSpec
    """
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise InputError(
            f"{source}: expected a mapping with keys among exits, anchors, cables, fixed, "
            f"symmetry, got a {type(data).__name__}"
        )
    try:
        return DesignSpaceSpec.model_validate(data)
    except ValidationError as err:
        lines = _problems(err)
        raise InputError(f"{source}: " + "; ".join(lines)) from None


def load_space(path) -> DesignSpaceSpec:
    """Read a design-space file (YAML or JSON).

    Parameters
    ----------
    path : path-like
        A design-space file.

    Returns
    -------
    DesignSpaceSpec
    """

    p = Path(path)
    if path_kind(p) == "missing":
        raise InputError(f"--space: no such design-space file {str(path)!r}")
    data = read_yaml(p, what="design-space file")  # regular file, no tags, bounded aliases
    return parse_space(data, str(p))


def space_to_yaml(spec: DesignSpaceSpec) -> str:
    """A design-space file for a spec (loading it gives the same spec).

    Parameters
    ----------
    spec : DesignSpaceSpec
        A validated design space.

    Returns
    -------
    str
    """
    import yaml

    data = spec.model_dump(mode="json", exclude_defaults=True)
    return yaml.safe_dump(data, sort_keys=False, default_flow_style=None, width=100)
