"""The demo and launch scripts refuse a malformed scenario or command line at once:
exit 2, one error line that names the key (or the YAML line and column), no
traceback, and no node started (issue: every malformed input gets a clear error)."""

from __future__ import annotations

import os
import subprocess

import pytest

from conftest import REPO, SCENARIOS

pytestmark = pytest.mark.slow

TRANSPORT = os.path.join(SCENARIOS, "two_arm_transport.yaml")
ROBOTS = os.path.abspath(os.path.join(SCENARIOS, "..", "robots", "robots.yaml"))


def variant(tmp_path, old: str | None = None, new: str = "", raw: bytes | None = None) -> str:
    p = tmp_path / "scenario.yaml"
    if raw is not None:
        p.write_bytes(raw)
        return str(p)
    text = open(TRANSPORT).read() + f"\nrobots_file: {ROBOTS}\n"
    if old is not None:
        assert old in text
        text = text.replace(old, new, 1)
    p.write_text(text)
    return str(p)


CASES = [
    # (id, how to make the scenario path, extra args, text the one error line must contain)
    ("yaml-syntax", lambda t: variant(t, "name: two_arm_transport", "name: [unclosed"), [], "line"),
    ("tab-indent", lambda t: variant(t, "  mass: 4.0", "\tmass: 4.0"), [], "tab"),
    ("empty-file", lambda t: variant(t, raw=b""), [], "<file>"),
    ("binary", lambda t: variant(t, raw=bytes(range(256)) * 4), [], "<file>"),
    ("no-such-file", lambda t: str(t / "none.yaml"), [], "<file>"),
    ("directory", lambda t: str(t), [], "<file>"),
    ("missing-name", lambda t: variant(t, "name: two_arm_transport\n", ""), [], "name"),
    ("unsafe-name", lambda t: variant(t, "name: two_arm_transport", "name: ../../../somewhere"), [], "name"),
    ("duplicate-key", lambda t: variant(t, "dt: 0.001", "dt: 0.001\ndt: 0.002"), [], "<file>"),
    ("too-many-steps", lambda t: variant(t, "duration: 8.0", "duration: 1.0e+12"), [], "duration"),
    ("bad-override", lambda t: TRANSPORT, ["--set", "object.mass=[unclosed"], "--set object.mass"),
    ("huge-squeeze", lambda t: TRANSPORT, ["--set", "controller.squeeze=[{between: [left, right], force: 1.0e+9}]"],
     "controller.squeeze[0].force"),
    ("unreachable", lambda t: TRANSPORT, ["--set", "arms.left.base.position=[-3.0, 0.0, 0.0]"], "arms.left"),
    ("bases-together", lambda t: TRANSPORT, ["--set", "arms.right.base.position=[-0.85, 0.0, 0.0]"], "arms.right.base"),
]


def node_processes() -> set[str]:
    ps = subprocess.run(["pgrep", "-f", os.path.join(REPO, "install", "lib")], capture_output=True, text=True)
    return set(ps.stdout.split())


@pytest.mark.parametrize("script", ["demo.sh", "launch_graph.sh", "demo.sh --direct"])
@pytest.mark.parametrize("case", CASES, ids=[c[0] for c in CASES])
def test_a_malformed_input_is_refused_at_once(case, script, tmp_path):
    _, make, extra, expected = case
    name, *flags = script.split()
    before = node_processes()
    res = subprocess.run(
        ["bash", os.path.join(REPO, "scripts", name), make(tmp_path), *flags, *extra],
        capture_output=True,
        text=True,
        timeout=120,
        cwd=tmp_path,
    )
    errors = [line for line in res.stderr.splitlines() if not line.startswith("[bootstrap]")]
    assert res.returncode == 2, res.stderr
    assert "Traceback" not in res.stderr
    assert len(errors) == 1 and expected in errors[0], errors
    assert node_processes() <= before  # nothing started, nothing left running
    assert not (tmp_path / "out").exists() and not os.path.exists(os.path.join(REPO, "..", "somewhere"))
