"""Robots in and out: CASPR and WireX (WCRFX) models in, MuJoCo (MJCF) and WCRFX out.

- :mod:`.caspr`: :func:`import_caspr` (``*_bodies.xml`` + ``*_cables.xml``);
- :mod:`.wcrfx`: :func:`import_wcrfx` and the WCRFX writer;
- :mod:`.mjcf`: the MuJoCo model of a robot;
- :mod:`.mujoco_sim`: the exported model checked in MuJoCo (static equilibrium, driven
  trajectories against cablekit's elastic simulation); needs the ``mujoco`` extra;
- :mod:`.files`: the writers (:func:`export_mjcf`, :func:`export_wcrfx`,
  :func:`write_robot_file`), atomic and behind cablekit's output checks.

``docs/interop.md`` has the mapping tables, the conventions and what each format loses.
"""

from .caspr import import_caspr
from .files import export_mjcf, export_wcrfx, write_robot_file
from .mjcf import mjcf_text
from .wcrfx import import_wcrfx, wcrfx_text

__all__ = [
    "export_mjcf",
    "export_wcrfx",
    "import_caspr",
    "import_wcrfx",
    "mjcf_text",
    "wcrfx_text",
    "write_robot_file",
]
