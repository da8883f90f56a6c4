"""Robot files of other tools: import CASPR and WireX models, export MuJoCo and WireX files.

The functions of :mod:`cablekit.interop`, under a short name::

    from cablekit.io import import_caspr, import_wcrfx, export_mjcf, export_wcrfx

See ``docs/interop.md``.
"""

from .interop import (
    export_mjcf,
    export_wcrfx,
    import_caspr,
    import_wcrfx,
    mjcf_text,
    wcrfx_text,
    write_robot_file,
)

__all__ = [
    "export_mjcf",
    "export_wcrfx",
    "import_caspr",
    "import_wcrfx",
    "mjcf_text",
    "wcrfx_text",
    "write_robot_file",
]
