"""scripts/launch_graph.sh on its `ros2 run` path, which CI cannot take with the real
CLI (not installed here): a stand-in `ros2` on PATH runs the installed executable the
way ros2run does, as a child it waits for, ignoring SIGINT like a Python process
started in the background. Ctrl-C must stop every node, wrapper and child alike."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import pytest

from conftest import REPO, scenario_path

pytestmark = pytest.mark.slow

# ros2run's run_executable: the executable as a child process, waited for; an
# interrupt only makes it wait on (the child gets the signal too, in a terminal).
STAND_IN = """#!{python}
import os, subprocess, sys
from ament_index_python.packages import get_package_prefix

if len(sys.argv) < 4 or sys.argv[1] != "run":
    sys.exit("stand-in ros2: only 'ros2 run PKG EXE ARGS...'")
pkg, exe, argv = sys.argv[2], sys.argv[3], sys.argv[4:]
path = os.path.join(get_package_prefix(pkg), "lib", pkg, exe)
# Tests only: STAND_IN_REPLACE="pkg/exe=PATH" runs PATH instead.
for swap in filter(None, os.environ.get("STAND_IN_REPLACE", "").split(":")):
    key, _, other = swap.partition("=")
    if key == f"{{pkg}}/{{exe}}":
        path = other
with open(os.environ["STAND_IN_LOG"], "a") as f:
    f.write(f"{{os.getpid()}} {{pkg}} {{exe}}\\n")
process = subprocess.Popen([path] + argv)
while process.returncode is None:
    try:
        process.communicate()
    except KeyboardInterrupt:
        pass
sys.exit(process.returncode)
"""


def _stand_in(tmp_path):
    bin_dir = tmp_path / "bin"
    bin_dir.mkdir()
    ros2 = bin_dir / "ros2"
    ros2.write_text(STAND_IN.format(python=sys.executable))
    ros2.chmod(0o755)
    env = dict(os.environ, PATH=f"{bin_dir}{os.pathsep}{os.environ['PATH']}", STAND_IN_LOG=str(tmp_path / "ros2.log"))
    return env


def _processes_of(out) -> list[str]:
    ps = subprocess.run(["pgrep", "-a", "-f", str(out)], capture_output=True, text=True)
    return [line for line in ps.stdout.splitlines() if "pgrep" not in line]


@pytest.mark.parametrize(
    "stop, code",
    [
        # Ctrl-C: the terminal signals its foreground group, the script and not the nodes' own groups.
        (lambda pid: os.killpg(pid, signal.SIGINT), 130),
        # kill, timeout or a CI cancel: the script alone; before, this orphaned every node.
        (lambda pid: os.kill(pid, signal.SIGTERM), 143),
    ],
    ids=["ctrl-c", "sigterm-to-the-script"],
)
def test_stopping_the_script_through_ros2_run_stops_every_node(tmp_path, stop, code):
    out = tmp_path / "interrupted"
    env = _stand_in(tmp_path)
    proc = subprocess.Popen(
        [
            "bash",
            os.path.join(REPO, "scripts", "launch_graph.sh"),
            scenario_path("two_arm_transport"),
            "--out",
            str(out),
        ],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
        start_new_session=True,
        # As a terminal would: SIGINT at its default (a background CI job inherits it ignored).
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    bridge_log = out / "logs" / "sim_bridge.log"
    deadline = time.monotonic() + 90
    while time.monotonic() < deadline and not (bridge_log.exists() and "stepping" in bridge_log.read_text()):
        time.sleep(0.2)
    assert "stepping" in bridge_log.read_text()
    started = (tmp_path / "ros2.log").read_text().split("\n")
    assert sorted(line.split()[2] for line in started if line) == sorted(
        ["coordinator", "arm_module", "arm_module", "sim_bridge"]
    )
    # Each wrapper leads a process group of its own, its node inside it.
    for line in filter(None, started):
        pid = int(line.split()[0])
        assert os.getpgid(pid) == pid
    wrappers_and_nodes = _processes_of(out)
    assert len(wrappers_and_nodes) >= 8, wrappers_and_nodes  # 4 wrappers and their 4 nodes
    stop(proc.pid)
    _, err = proc.communicate(timeout=30)
    assert proc.returncode == code, err
    assert "SIGTERM" not in err and "SIGKILL" not in err, err  # SIGINT alone stopped them
    time.sleep(0.5)
    assert _processes_of(out) == []
    for log in (out / "logs").iterdir():
        assert "Traceback" not in log.read_text(), log.name


def test_the_stop_escalates_to_sigkill_for_a_node_that_ignores_signals(tmp_path):
    """A node stuck past SIGINT and SIGTERM: the script kills its whole group."""
    out = tmp_path / "stuck"
    env = _stand_in(tmp_path)
    # The stand-in runs a "node" that ignores INT and TERM instead of the bridge.
    stuck = tmp_path / "stuck_bridge"
    stuck.write_text(
        f"#!{sys.executable}\nimport signal, time\n"
        "signal.signal(signal.SIGINT, signal.SIG_IGN)\nsignal.signal(signal.SIGTERM, signal.SIG_IGN)\n"
        "print('stepping', flush=True)\ntime.sleep(600)\n"
    )
    stuck.chmod(0o755)
    env["STAND_IN_REPLACE"] = f"coord_sim_bridge/sim_bridge={stuck}"
    proc = subprocess.Popen(
        [
            "bash",
            os.path.join(REPO, "scripts", "launch_graph.sh"),
            scenario_path("two_arm_transport"),
            "--out",
            str(out),
            "--no-record",
        ],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
        start_new_session=True,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    bridge_log = out / "logs" / "sim_bridge.log"
    deadline = time.monotonic() + 90
    while time.monotonic() < deadline and not (bridge_log.exists() and "stepping" in bridge_log.read_text()):
        time.sleep(0.2)
    time.sleep(1.0)
    os.killpg(proc.pid, signal.SIGINT)
    _, err = proc.communicate(timeout=30)
    assert proc.returncode == 130, err
    assert "SIGTERM" in err and "SIGKILL" in err, err
    time.sleep(0.5)
    assert _processes_of(out) == []
