"""Scenario validation: every bad value fails at load time, naming its key."""

from __future__ import annotations

import os

import numpy as np
import pytest
import yaml

from conftest import REPO, SCENARIOS, scenario_path
from coord_common.config import ConfigError, box_inertia, load_scenario
from coord_common.config.docs import current_block, keys_markdown, rows
from coord_common.config.robots import ROBOT
from coord_common.config.scenario import ROOT


def test_shipped_scenarios_load():
    names = [f for f in os.listdir(SCENARIOS) if f.endswith(".yaml")]
    assert names
    for f in names:
        scn = load_scenario(os.path.join(SCENARIOS, f))
        assert scn.arms and scn.waypoints


@pytest.mark.parametrize(
    "override, key",
    [
        ("dt=-0.001", "dt"),
        ("dt=fast", "dt"),
        ("object.mass=0", "object.mass"),
        ("object.size=[0.4, 0.2]", "object.size"),
        ("object.inertia=[[1, 0, 0], [0, -1, 0], [0, 0, 1]]", "object.inertia"),
        ("object.inertia=[[1, 0.5, 0], [0, 1, 0], [0, 0, 1]]", "object.inertia"),
        ("arms.left.robot=ur10", "arms.left.robot"),
        ("arms.left.grasp=top_face", "arms.left.grasp"),
        ("arms.right.grasp=left_face", "arms.right.grasp"),
        ("arms.left.seed=[0, 0, 0]", "arms.left.seed"),
        ("arms.left.base.position=[0, nan, 0]", "arms.left.base.position[1]"),
        ("arms.left.wheels=4", "arms.left.wheels"),
        ("controller.kp=[1, 2, 3]", "controller.kp"),
        ("controller.weights.left=[1, 1, 1, 1, 1, -1]", "controller.weights.left"),
        ("controller.weights.middle=1.0", "controller.weights.middle"),
        ("controller.squeeze=[{between: [left, left], force: 20}]", "controller.squeeze[0].between"),
        ("controller.squeeze=[{between: [left, thumb], force: 20}]", "controller.squeeze[0].between"),
        ("controller.object_mass_scale=-1", "controller.object_mass_scale"),
        ("trajectory.waypoints=[{time: 1.0, position: [0, 0, 0]}]", "trajectory.waypoints[0].time"),
        (
            "trajectory.waypoints=[{time: 0.0, position: [0, 0, 0]}, {time: 0.0, position: [0, 0, 1]}]",
            "trajectory.waypoints[1].time",
        ),
        ("sim.solver_iterations=0", "sim.solver_iterations"),
        ("distribution.method=lp", "distribution.method"),
        ("distribution={method: joint_space, weights: capacity}", "distribution.weights"),
        ("distribution={weights: capacity, complement_q: -1}", "distribution.complement_q"),
        ("colour=red", "colour"),
    ],
)
def test_bad_values_name_their_key(override, key):
    with pytest.raises(ConfigError) as info:
        load_scenario(scenario_path("two_arm_transport"), [override])
    assert info.value.key == key, str(info.value)
    assert str(info.value).startswith(key)
    assert info.value.file == scenario_path("two_arm_transport")


@pytest.mark.parametrize(
    "override, read, expected",
    [
        ("distribution.weights=capacity_complement", lambda s: s.distribution.weights, "capacity_complement"),
        ("distribution={method: qp, friction_mu: 0.5}", lambda s: s.distribution.friction_mu, 0.5),
        ("controller.weights.left=2.0", lambda s: s.controller.weights["left"][5, 5], 2.0),
        ("arms.left.base.position=[-0.8, 0, 0]", lambda s: s.arms["left"].base.position[0], -0.8),
    ],
)
def test_good_values_take_effect(override, read, expected):
    assert read(load_scenario(scenario_path("two_arm_transport"), [override])) == expected


def test_defaults_come_from_the_declarations():
    scn = load_scenario(scenario_path("handover"))  # gives no posture gains, damping, sim or distribution
    c = scn.controller
    assert (c.posture_kp, c.posture_kv, c.damping, c.object_mass_scale) == (25.0, 10.0, 1e-6, 1.0)
    assert list(c.weights) == ["left", "right", "front"]
    assert np.array_equal(c.weights["front"], np.eye(6))
    assert (scn.sim.solver_iterations, scn.sim.gui) == (50, False)
    assert scn.distribution.method == "weighted" and scn.distribution.complement_q is None
    assert scn.modes.grasp_tolerance_m == 0.005
    transport = load_scenario(scenario_path("two_arm_transport"))
    assert np.array_equal(transport.object.inertia, box_inertia(4.0, np.array([0.4, 0.2, 0.2])))


def test_every_key_is_documented():
    for row in rows(ROOT) + rows(ROBOT):
        key, type_, default, meaning = (c.strip() for c in row.strip("|").split(" | "))
        assert type_ and default and meaning, row


def test_docs_table_is_generated_from_the_declarations():
    with open(os.path.join(REPO, "docs", "scenarios.md"), encoding="utf-8") as f:
        text = f.read()
    assert current_block(text) == keys_markdown(), (
        "docs/scenarios.md is out of date: run python -m coord_common.config.docs --write docs/scenarios.md"
    )


def test_missing_key_is_named(tmp_path):
    with open(scenario_path("two_arm_transport")) as f:
        raw = yaml.safe_load(f)
    del raw["object"]["grasps"]
    p = tmp_path / "bad.yaml"
    # robots_file is relative to the scenario's folder: point it back at the real one.
    raw["robots_file"] = os.path.join(SCENARIOS, "..", "robots", "robots.yaml")
    p.write_text(yaml.safe_dump(raw))
    with pytest.raises(ConfigError, match=r"^object\.grasps: missing required key"):
        load_scenario(str(p))


def test_unreadable_files_fail_clearly(tmp_path):
    with pytest.raises(ConfigError, match="no such scenario file"):
        load_scenario(str(tmp_path / "none.yaml"))
    p = tmp_path / "bad.yaml"
    p.write_text("name: [unclosed\n")
    with pytest.raises(ConfigError, match="not valid YAML"):
        load_scenario(str(p))


def test_overrides_reach_the_scenario():
    scn = load_scenario(scenario_path("two_arm_transport"), ["object.mass=6.0", "controller.kp=[1, 2, 3, 4, 5, 6]"])
    assert scn.object.mass == 6.0
    assert list(scn.controller.kp) == [1, 2, 3, 4, 5, 6]
    with pytest.raises(ConfigError, match="key=value"):
        load_scenario(scenario_path("two_arm_transport"), ["object.mass"])
