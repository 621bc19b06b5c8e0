"""Cell namespaces: the name given, and the ROS arguments that move a whole graph
(every node, and its /clock) into it. The two cells side by side run in test_graph."""

from __future__ import annotations

import pytest

from conftest import scenario_path
from coord_bringup.graph import cell_namespace, main, namespace_ros_args


def test_a_cell_namespace_is_absolute_and_checked():
    assert cell_namespace("cell1") == cell_namespace("/cell1/") == "/cell1"
    assert cell_namespace("") == cell_namespace("/") == ""
    assert cell_namespace("site/cell_2") == "/site/cell_2"
    with pytest.raises(ValueError, match="namespace '1cell'"):
        cell_namespace("1cell")  # a name token must not start with a digit


def test_the_namespace_moves_every_node_and_its_clock():
    assert namespace_ros_args("/cell1") == ["-r", "__ns:=/cell1", "-r", "/clock:=/cell1/clock"]
    assert namespace_ros_args("") == []


def test_graph_plan_gives_the_launch_script_its_ros_args(tmp_path, capsys):
    out = tmp_path / "plan"
    args = ["plan", scenario_path("two_arm_transport"), "--out", str(out)]
    assert main([*args, "--namespace", "cell1"]) == 0
    assert "ros_args=-r __ns:=/cell1 -r /clock:=/cell1/clock" in capsys.readouterr().out.splitlines()
    assert main([*args, "--namespace", "bad name"]) == 2
    assert "error: namespace 'bad name'" in capsys.readouterr().err
