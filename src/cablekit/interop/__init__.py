"""Robots in and out: CASPR and WireX (WCRFX) models in, MuJoCo (MJCF) and WCRFX out.

- :mod:`.caspr`: :func:`import_caspr` (``*_bodies.xml`` + ``*_cables.xml``);
- :mod:`.wcrfx`: :func:`import_wcrfx` and the WCRFX writer;
- :mod:`.files`: :func:`write_robot_file`, atomic and behind cablekit's output checks.

``docs/interop.md`` has the mapping tables, the conventions and what each format loses.
"""

from .caspr import import_caspr
from .files import write_robot_file
from .wcrfx import import_wcrfx, wcrfx_text

__all__ = [
    "import_caspr",
    "import_wcrfx",
    "wcrfx_text",
    "write_robot_file",
]
