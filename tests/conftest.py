"""Shared fixtures: scenario files and random states."""

from __future__ import annotations

import os

import numpy as np
import pytest

from coord_common.config import load_scenario

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SCENARIOS = os.path.join(REPO, "config", "scenarios")


def scenario_path(name: str) -> str:
    return os.path.join(SCENARIOS, f"{name}.yaml")


@pytest.fixture
def transport():
    return load_scenario(scenario_path("two_arm_transport"))


@pytest.fixture
def rng():
    return np.random.default_rng(12345)
