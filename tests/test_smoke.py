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
