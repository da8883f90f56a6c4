"""Where cablekit imports its own modules.

Intra-package imports belong at the top of a module. An import inside a function is kept only
where a top-level one cannot work (a cycle: the other module imports this one at its top) or
costs every user something (Numba's import, paid by the first compiled call rather than by
``import cablekit``); each such import carries a comment saying which. The command-line
package imports lazily as a whole, so that ``cablekit --help`` starts fast (its package
docstring says so).
"""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import cablekit

SRC = Path(cablekit.__file__).resolve().parent
LAZY_PACKAGES = {"cli"}


def _own_import(node: ast.AST) -> bool:
    if isinstance(node, ast.ImportFrom):
        return node.level > 0 or (node.module or "").split(".")[0] == "cablekit"
    if isinstance(node, ast.Import):
        return any(a.name.split(".")[0] == "cablekit" for a in node.names)
    return False


def function_level_imports(path: Path) -> list[tuple[int, bool]]:
    """(line, explained) for each import of cablekit inside a function of ``path``."""
    text = path.read_text(encoding="utf-8")
    lines = text.splitlines()
    found = []
    for node in ast.walk(ast.parse(text)):
        if not isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
            continue
        for inner in ast.walk(node):
            if _own_import(inner):
                above = lines[max(0, inner.lineno - 4) : inner.lineno - 1]
                found.append((inner.lineno, any(s.strip().startswith("#") for s in above)))
    return found


def test_function_level_imports_are_explained():
    unexplained = []
    for path in sorted(SRC.rglob("*.py")):
        if path.relative_to(SRC).parts[0] in LAZY_PACKAGES:
            continue
        for line, explained in function_level_imports(path):
            if not explained:
                unexplained.append(f"{path.relative_to(SRC)}:{line}")
    assert not unexplained, (
        "imports of cablekit inside functions without a comment saying why they cannot be at "
        f"the top: {unexplained}"
    )


def test_the_checker_finds_an_unexplained_import(tmp_path):
    # The rule above must be able to fail: an unexplained import is found, an explained one
    # is accepted, and a top-level import is not counted.
    src = tmp_path / "m.py"
    src.write_text(
        "from cablekit import errors\n"
        "def f():\n"
        "    from cablekit.spatial import planar_angle\n"
        "    return planar_angle\n"
        "def g():\n"
        "    # spatial imports this module at its top.\n"
        "    from .spatial import planar_angle\n"
        "    return planar_angle\n",
        encoding="utf-8",
    )
    assert function_level_imports(src) == [(3, False), (7, True)]


def test_import_cablekit_stays_light():
    # The core's documented promise: importing cablekit loads neither Numba nor the plotting
    # and storage stacks; they are paid by the calls that use them.
    code = (
        "import sys, cablekit\n"
        "heavy = [m for m in ('numba', 'matplotlib', 'plotly', 'xarray', 'zarr', 'dask', "
        "'optuna') if m in sys.modules]\n"
        "print(','.join(heavy))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == ""
