"""Shared fixtures: the built-in robots and seeded random generators."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import cablekit as ck

ROOT = Path(__file__).resolve().parents[1]
SHARED = ROOT.parent / "shared"
EXAMPLES = ROOT / "examples"


@pytest.fixture(scope="session")
def cdsmg_a():
    return ck.load_robot("cdsmg-a")


@pytest.fixture(scope="session")
def cdsmg_b():
    return ck.load_robot("cdsmg-b")


@pytest.fixture(scope="session")
def cdsmg_c():
    return ck.load_robot("cdsmg-c")


@pytest.fixture
def rng():
    return np.random.default_rng(20221)
