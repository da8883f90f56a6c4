"""The design reference's self-check (section 8) through the public API and the CLI."""

import json

import numpy as np

import cablekit as ck
from cablekit.cli import main

# Design reference section 8: arrangement b, home pose, gamma_e = +0.5 N m, pulley-load
# form of the paper.
SELF_CHECK = [6.26, 18.76, 27.14, 18.12, 14.21, 19.14, 20.11]


def test_self_check_tensions(cdsmg_b):
    res = ck.solve_tensions(cdsmg_b, [0.0, 0.0, 1.2], gamma=0.5)
    assert res.feasible
    np.testing.assert_allclose(res.tensions, SELF_CHECK, atol=0.006)


def test_cli_statics_self_check(capsys):
    assert (
        main(["statics", "cdsmg-b", "--position", "0", "0", "1.2", "--gamma", "0.5", "--json"]) == 0
    )
    out = json.loads(capsys.readouterr().out)
    np.testing.assert_allclose(out["tensions"], SELF_CHECK, atol=0.006)
    assert out["feasible"] is True


def test_readme_quickstart_has_exactly_two_commands():
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    text = (root / "README.md").read_text()
    quick = text.split("## Quickstart", 1)[1].split("\n## ", 1)[0]
    block = quick.split("```bash", 1)[1].split("```", 1)[0]
    commands = [line for line in block.strip().splitlines() if line.strip()]
    assert commands == [
        "pip install -e '.[all]' && cablekit reproduce --out results",
        "bash scripts/test.sh",
    ]
    ci = (root / ".ci" / "run").read_text()
    assert "bash scripts/test.sh" in ci.splitlines()
    assert "python -m pytest -n 2" in (root / "scripts" / "test.sh").read_text()


def test_atomic_write_follows_umask(tmp_path):
    import os

    from cablekit.fileio import atomic_write

    umask = os.umask(0o022)
    try:
        p = atomic_write(tmp_path / "out.txt", "x")
    finally:
        os.umask(umask)
    assert p.read_text() == "x"
    assert (p.stat().st_mode & 0o777) == 0o644
    assert [q.name for q in tmp_path.iterdir()] == ["out.txt"]
