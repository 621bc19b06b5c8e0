"""The linters, as ros2/examples packages run them: ruff over all project code."""

import os
import shutil
import subprocess

from conftest import REPO


def test_ruff_clean():
    ruff = shutil.which("ruff") or os.path.join(os.path.dirname(os.__file__), "..", "..", "bin", "ruff")
    res = subprocess.run([ruff, "check", "src", "tests", "scripts"], cwd=REPO, capture_output=True, text=True)
    assert res.returncode == 0, res.stdout + res.stderr
