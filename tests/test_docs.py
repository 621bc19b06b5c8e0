"""docs/equations.md names only code that exists, and covers the memo's equations."""

from __future__ import annotations

import importlib
import os
import re

from conftest import REPO

DOC = os.path.join(REPO, "docs", "equations.md")


def _resolve(dotted: str):
    parts = dotted.split(".")
    for i in range(len(parts), 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:i]))
        except ImportError:
            continue
        for attr in parts[i:]:
            obj = getattr(obj, attr)
        return obj
    raise ImportError(dotted)


def test_every_function_in_the_table_exists():
    text = open(DOC).read()
    names = set(re.findall(r"`(coord_[a-z_]+(?:\.[A-Za-z_]+)+)`", text))
    assert len(names) > 15
    for name in sorted(names):
        assert callable(_resolve(name)), name


def test_the_table_covers_the_required_equations():
    text = open(DOC).read()
    rows = [line for line in text.splitlines() if line.startswith("| (")]
    covered = set()
    for row in rows:
        head = row.split("|")[1]
        for a, b in re.findall(r"\((\d+)\)(?:[–-]\((\d+)\))?", head):
            covered.update(range(int(a), int(b or a) + 1))
    required = {4, 15, 16, 17, *range(30, 36), *range(39, 47)}
    assert required <= covered, sorted(required - covered)
