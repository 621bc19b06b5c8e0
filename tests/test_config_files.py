"""The installed config, resolved through the ament index: scenarios by name from
any folder, and the installed robot registry as the default of a scenario kept
elsewhere."""

from __future__ import annotations

import os
import shutil
import subprocess

import pytest
import yaml

from conftest import REPO, SCENARIOS, scenario_path
from coord_common.config import ConfigError, load_scenario
from coord_ros.config_files import (
    config_dir,
    installed_robots_file,
    load_resolved_scenario,
    resolve_scenario,
    scenario_names,
)

INSTALL = os.path.join(REPO, "install")


def test_every_scenario_and_robot_file_is_installed():
    d = config_dir()
    assert d == os.path.join(INSTALL, "share", "coord_bringup", "config")
    shipped = sorted(f[:-5] for f in os.listdir(SCENARIOS) if f.endswith(".yaml"))
    assert scenario_names() == shipped
    robots = os.path.join(REPO, "config", "robots")
    for f in os.listdir(robots):
        with open(os.path.join(robots, f), "rb") as a, open(os.path.join(d, "robots", f), "rb") as b:
            assert a.read() == b.read(), f"{f}: the installed copy is stale (rebuild)"


def test_a_shipped_scenario_resolves_by_name_from_anywhere(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    for arg in ("two_arm_transport", "two_arm_transport.yaml"):
        p = resolve_scenario(arg)
        assert p == os.path.join(config_dir(), "scenarios", "two_arm_transport.yaml")
    scn = load_resolved_scenario("handover")
    assert scn.name == "handover" and len(scn.arms) == 3
    # Its robots_file default (../robots/robots.yaml) is the installed registry next to it.
    assert scn.arms["left"].robot.urdf == os.path.join(config_dir(), "robots", "iiwa14.urdf")


def test_a_file_wins_over_a_name_and_unknown_names_are_refused(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert resolve_scenario(scenario_path("two_arm_transport")) == scenario_path("two_arm_transport")
    shutil.copy(scenario_path("two_arm_transport"), tmp_path / "two_arm_transport.yaml")
    assert resolve_scenario("two_arm_transport.yaml") == str(tmp_path / "two_arm_transport.yaml")
    with pytest.raises(ConfigError, match="no such scenario file or name: 'nowhere'.*installed: .*handover") as info:
        resolve_scenario("nowhere")
    assert info.value.key == "<file>"
    assert resolve_scenario(str(tmp_path / "none.yaml")) == str(tmp_path / "none.yaml")  # a path: the loader says


def test_a_scenario_outside_config_needs_no_robots_file(tmp_path, monkeypatch):
    with open(scenario_path("two_arm_transport")) as f:
        raw = yaml.safe_load(f)
    assert "robots_file" not in raw
    (tmp_path / "scenarios").mkdir()
    p = tmp_path / "scenarios" / "mine.yaml"
    p.write_text(yaml.safe_dump(raw))
    monkeypatch.chdir(tmp_path)
    scn = load_resolved_scenario(str(p))
    assert scn.arms["left"].robot.urdf == os.path.join(config_dir(), "robots", "iiwa14.urdf")
    # The core alone has no installed registry: it names the key.
    with pytest.raises(ConfigError, match="no such file") as info:
        load_scenario(str(p))
    assert info.value.key == "robots_file"
    # The caller's default, injected; a registry at ../robots/robots.yaml still comes first.
    assert load_scenario(str(p), default_robots_file=installed_robots_file()).arms["right"].robot.name == "iiwa14"
    shutil.copytree(os.path.join(REPO, "config", "robots"), tmp_path / "robots")
    scn = load_scenario(str(p), default_robots_file=installed_robots_file())
    assert scn.arms["left"].robot.urdf == str(tmp_path / "robots" / "iiwa14.urdf")


def test_the_installed_graph_plans_a_named_scenario_from_another_folder(tmp_path):
    exe = os.path.join(INSTALL, "lib", "coord_bringup", "graph")
    res = subprocess.run(
        [exe, "plan", "two_arm_transport", "--out", "o"], cwd=tmp_path, capture_output=True, text=True, timeout=120
    )
    assert res.returncode == 0, res.stderr
    params = yaml.safe_load((tmp_path / "o" / "params.yaml").read_text())
    installed = os.path.join(config_dir(), "scenarios", "two_arm_transport.yaml")
    assert params["/**"]["ros__parameters"]["scenario_file"] == installed
    res = subprocess.run([exe, "plan", "nowhere"], cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert res.returncode == 2 and "no such scenario file or name: 'nowhere'" in res.stderr
    assert "Traceback" not in res.stderr
