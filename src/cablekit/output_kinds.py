"""The kinds of output cablekit writes, and how an existing one is recognised.

:func:`cablekit.fileio.check_output` replaces an existing file or folder only when it is a
cablekit output of the same kind. Folders carry a manifest (:data:`MANIFEST`); single files
carry a mark of their format: the ``cablekit_workspace`` attribute of a workspace store or
NetCDF file, a ``cablekit`` variable in a MAT file, a leading ``"cablekit"`` entry in a JSON
table, a ``generator`` meta tag in a view, a first comment line in an imported robot file,
and for CSV
tables their header (the column names cablekit writes, with the columns only cablekit
writes).
"""

from __future__ import annotations

import json
import re
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from .errors import InputError

__all__ = ["KINDS", "MANIFEST", "OutputKind", "kind", "read_manifest"]

MANIFEST = "cablekit-output.json"
"""The manifest of every output folder cablekit writes (see the module docstring)."""


def read_manifest(folder) -> dict | None:
    """The :data:`MANIFEST` of an output folder, or None when it has none (or not readable)."""
    try:
        doc = json.loads((Path(folder) / MANIFEST).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    return doc if isinstance(doc, dict) and "cablekit_output" in doc else None


@dataclass(frozen=True)
class OutputKind:
    """A kind of output cablekit writes, and how to recognise one it wrote earlier.

    Attributes
    ----------
    name : str
        The key in :data:`KINDS` (``"reproduction"``); for folders, the ``cablekit_output``
        entry of their :data:`MANIFEST`.
    what : str
        For messages: ``"a reproduction folder"``.
    folder : bool
        A folder (written into), or a single file.
    recognise : callable (Path) -> bool, optional
        Whether an existing file (or folder) is one cablekit wrote as this kind; by default
        a folder whose manifest names this kind.
    resumable : bool
        An existing one may be continued (``resume``) instead of replaced.
    """

    name: str
    what: str
    folder: bool
    recognise: Callable[[Path], bool] | None = None
    resumable: bool = False

    def owns(self, path: Path) -> bool:
        """Whether ``path`` (an existing file or folder) is a cablekit output of this kind."""
        if self.recognise is not None:
            try:
                return bool(self.recognise(path))
            except (OSError, ValueError):
                return False
        return self.folder and (read_manifest(path) or {}).get("cablekit_output") == self.name


def _head(path: Path, n: int) -> bytes:
    with open(path, "rb") as f:
        return f.read(n)


def _zarr_store(path: Path) -> bool:
    # Zarr v3 keeps the group's attributes in zarr.json; no zarr import needed to look.
    doc = json.loads((path / "zarr.json").read_text(encoding="utf-8"))
    return "cablekit_workspace" in doc.get("attributes", {})


def _netcdf(path: Path) -> bool:
    # NetCDF-3 classic or 64-bit offset; the global attributes sit in the header.
    head = _head(path, 1 << 20)
    return head[:4] in (b"CDF\x01", b"CDF\x02") and b"cablekit_workspace" in head


def _mat(path: Path) -> bool:
    from scipy.io import whosmat

    if not _head(path, 20).startswith(b"MATLAB 5.0 MAT-file"):
        return False
    return any(name == "cablekit" for name, _, _ in whosmat(str(path)))


def _json_mark(kind: str) -> Callable[[Path], bool]:
    mark = b'{"cablekit": {"kind": "' + kind.encode() + b'"'
    return lambda path: _head(path, len(mark)) == mark


def _html(path: Path) -> bool:
    return b'<meta name="generator" content="cablekit' in _head(path, 4096)


def _robot_file(path: Path) -> bool:
    return _head(path, 64).startswith(b"# robot file written by cablekit")


# The column names the CSV tables carry: a table is cablekit's when its header is made of
# these only and has the columns that only cablekit writes.
_CSV_NAMES = re.compile(
    r"(t|x|y|z|alpha|roll|pitch|yaw|vx|vy|vz|ax|ay|az|alpha_rate|alpha_acceleration|"
    r"equilibrium|success|residual|(motor|rho|tension|torque|slack)_.+)"
)


def _csv_table(*required_prefixes: str) -> Callable[[Path], bool]:
    def recognise(path: Path) -> bool:
        line = _head(path, 1 << 16).split(b"\n", 1)[0].decode("utf-8").strip()
        names = line.split(",")
        return (
            names[0] == "t"
            and all(_CSV_NAMES.fullmatch(n) for n in names)
            and all(any(n.startswith(p) for n in names) for p in required_prefixes)
        )

    return recognise


def _design_study(path: Path) -> bool:
    if (read_manifest(path) or {}).get("cablekit_output") == "design-study":
        return True
    # Study folders of earlier versions: their design.json names the study's storage.
    doc = json.loads((path / "design.json").read_text(encoding="utf-8"))
    return isinstance(doc, dict) and "storage" in doc and "study" in doc


KINDS: dict[str, OutputKind] = {
    k.name: k
    for k in (
        OutputKind("reproduction", "a reproduction folder", True),
        OutputKind("trajectory", "a trajectory output folder", True),
        OutputKind("simulation", "a simulation output folder", True),
        OutputKind("monte-carlo", "a Monte Carlo output folder", True),
        OutputKind("tilt-experiment", "a tilt-experiment folder", True),
        OutputKind("workspace-figures", "a workspace figure folder", True),
        OutputKind("figures", "a figure folder", True),
        OutputKind("design-report", "a design report folder", True),
        OutputKind("design-study", "a design-study folder", True, _design_study, resumable=True),
        OutputKind(
            "workspace-store", "a workspace store (Zarr)", True, _zarr_store, resumable=True
        ),
        OutputKind("workspace-netcdf", "a workspace NetCDF file", False, _netcdf),
        OutputKind(
            "trajectory-csv", "a trajectory table (CSV)", False, _csv_table("motor_", "rho_")
        ),
        OutputKind("trajectory-mat", "a trajectory table (MAT)", False, _mat),
        OutputKind("trajectory-json", "a trajectory table (JSON)", False, _json_mark("trajectory")),
        OutputKind(
            "reconstruction-csv",
            "a reconstruction table (CSV)",
            False,
            _csv_table("success", "residual"),
        ),
        OutputKind("view-html", "a cablekit view (HTML)", False, _html),
        OutputKind("robot-file", "an imported robot file", False, _robot_file),
    )
}
"""Every kind of output cablekit writes, by name."""


def kind(kind) -> OutputKind:
    """The :class:`OutputKind` named ``kind`` (or ``kind`` itself)."""
    if isinstance(kind, OutputKind):
        return kind
    try:
        return KINDS[kind]
    except KeyError:
        raise InputError(f"kind: expected one of {sorted(KINDS)}, got {kind!r}") from None
