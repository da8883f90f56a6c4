"""The CLI says "compiling kernels" on stderr only when Numba really compiles.

Child processes with their own empty Numba cache (``NUMBA_CACHE_DIR``) compile a small
cached kernel: the first says so once, the second loads it and says nothing; a command
that compiles nothing does not even import Numba.
"""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

from cablekit.compile_notice import MESSAGE

SRC = Path(__file__).resolve().parents[1] / "src"

KERNEL = textwrap.dedent(
    """
    from numba import njit

    @njit(cache=True)
    def twice(x):
        return 2 * x
    """
)

CALLER = textwrap.dedent(
    """
    import sys
    sys.path.insert(0, sys.argv[1])
    from cablekit.compile_notice import compile_notice

    assert "numba" not in sys.modules  # the notice does not import it
    with compile_notice():
        import kernel

        print(kernel.twice(21), kernel.twice(2.5))
    """
)


def _run(code: str, *args, cache: Path):
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache))
    env["PYTHONPATH"] = str(SRC) + os.pathsep + env.get("PYTHONPATH", "")
    return subprocess.run(
        [sys.executable, "-c", code, *map(str, args)],
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )


def test_notice_only_when_compiling(tmp_path):
    (tmp_path / "kernel.py").write_text(KERNEL)
    cache = tmp_path / "cache"
    first = _run(CALLER, tmp_path, cache=cache)
    assert first.returncode == 0, first.stderr
    assert first.stdout.split() == ["42", "5.0"]
    # Two signatures compiled, one line.
    assert first.stderr.count(MESSAGE) == 1, first.stderr
    again = _run(CALLER, tmp_path, cache=cache)
    assert again.returncode == 0 and again.stdout == first.stdout
    assert MESSAGE not in again.stderr, again.stderr


def test_a_command_that_compiles_nothing_stays_light(tmp_path):
    code = (
        "import sys\n"
        "from cablekit.cli import main\n"
        "rc = main(['validate', 'cdsmg-b'])\n"
        "print(rc, 'numba' in sys.modules)\n"
    )
    r = _run(code, cache=tmp_path / "cache")
    assert r.stdout.split()[-2:] == ["0", "False"], (r.stdout, r.stderr)
    assert MESSAGE not in r.stderr
