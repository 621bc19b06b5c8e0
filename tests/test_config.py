"""Scenario validation: every bad value fails at load time, naming its key."""

from __future__ import annotations

import os

import pytest
import yaml

from conftest import SCENARIOS, scenario_path
from coord_common.config import ConfigError, load_scenario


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
        ("distribution.weights=capacity_complement", None),
        ("distribution={method: joint_space, weights: capacity}", "distribution.weights"),
        ("distribution={weights: capacity, complement_q: -1}", "distribution.complement_q"),
        ("colour=red", "colour"),
    ],
)
def test_bad_values_name_their_key(override, key):
    if key is None:  # a valid value, for contrast
        load_scenario(scenario_path("two_arm_transport"), [override])
        return
    with pytest.raises(ConfigError) as info:
        load_scenario(scenario_path("two_arm_transport"), [override])
    assert info.value.key == key, str(info.value)
    assert str(info.value).startswith(key)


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
