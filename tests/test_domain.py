"""Each run takes a ROS domain of its own (scripts/bootstrap.sh, coord_ros.domain):
never one another of this project's runs holds, and not one on which a participant
answers within the probe's wait (best effort: discovery on a loaded machine can take
longer)."""

from __future__ import annotations

import os
import subprocess

import pytest
import rclpy

from conftest import REPO
from coord_ros.domain import participants_on

pytestmark = pytest.mark.slow

PICK = 'source scripts/bootstrap.sh && coord_pick_domain && echo "$ROS_DOMAIN_ID" && sleep "${HOLD_S:-0}"'


def _pick(start: int, hold_s: float = 0.0) -> subprocess.Popen:
    env = {k: v for k, v in os.environ.items() if k != "ROS_DOMAIN_ID"}
    env.update(COORD_DOMAIN_START=str(start), HOLD_S=str(hold_s))
    return subprocess.Popen(["bash", "-c", PICK], cwd=REPO, env=env, stdout=subprocess.PIPE, text=True)


def test_two_runs_never_share_a_domain():
    start = 40 + os.getpid() % 50  # domains start + 1, start + 2 for this test
    first = _pick(start, hold_s=30.0)
    try:
        assert int(first.stdout.readline()) == start + 1
        second = _pick(start)
        assert int(second.communicate(timeout=60)[0].strip()) == start + 2  # start + 1 is held
    finally:
        first.kill()
        first.wait(timeout=30)
    third = _pick(start)  # the first run is over: its domain is free again
    assert int(third.communicate(timeout=60)[0].strip()) == start + 1


def test_the_probe_sees_a_participant_on_a_domain():
    domain = 1 + (os.getpid() + 50) % 100
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=domain)
    try:
        node = rclpy.create_node("someone_else", context=ctx)
        assert "someone_else" in participants_on(domain, wait_s=20.0)  # returns once seen
        node.destroy_node()
    finally:
        rclpy.shutdown(context=ctx)
