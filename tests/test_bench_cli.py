"""scripts/bench.sh refuses a selection that would run nothing (exit 2, one line), before
it starts any process."""

from __future__ import annotations

import pytest

from coord_bringup.bench import main


@pytest.mark.parametrize(
    "args, says",
    [
        (["--only", "scaling"], "--only scaling runs nothing alone"),
        (["--only", "floor,nope"], "--only takes floor"),
        (["--only", "realtime", "--repeat", "0"], "--repeat must be at least 1"),
    ],
)
def test_a_selection_that_runs_nothing_is_refused(args, says, tmp_path, capsys):
    assert main([*args, "--out", str(tmp_path / "bench")]) == 2
    err = capsys.readouterr().err
    assert says in err and len(err.strip().splitlines()) == 1, err
    assert not (tmp_path / "bench" / "bench.json").exists()
