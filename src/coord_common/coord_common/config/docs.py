"""The key tables of docs/scenarios.md, generated from the declarations.

python -m coord_common.config.docs                            # print them
python -m coord_common.config.docs --write docs/scenarios.md  # replace them between the markers
python -m coord_common.config.docs --check docs/scenarios.md  # exit 1 if they differ
"""

from __future__ import annotations

import argparse
import re
import sys
from typing import Any

from coord_common.config.pose import POSE
from coord_common.config.readers import fmt_number, join
from coord_common.config.robots import ROBOT
from coord_common.config.scenario import MAX_DT, MAX_STEPS, NAME_CHARS, ROOT
from coord_common.config.schema import ABSENT, REQUIRED, Computed, Key, Section
from coord_common.config.yaml_io import MAX_DEPTH, MAX_FILE_BYTES

BEGIN = "<!-- keys:begin -->"
END = "<!-- keys:end -->"


def _value(v: Any) -> str:
    if v is None:
        return "null"
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return fmt_number(v)
    if isinstance(v, str):
        return f"`{v}`"
    if isinstance(v, list):
        return "`[" + ", ".join(fmt_number(x) if isinstance(x, (int, float)) else str(x) for x in v) + "]`"
    if isinstance(v, dict) and not v:
        return "`{}`"
    return f"`{v}`"


def default_text(k: Key) -> str:
    if k.default_doc is not None:
        return k.default_doc
    if k.default is REQUIRED:
        return "—"
    if k.default is ABSENT:
        return "none"
    if isinstance(k.default, Computed):
        return k.default.doc
    return _value(k.default)


def _cell(text: str) -> str:
    return re.sub(r"(?<!\\)\|", r"\\|", text)


def rows(section: Section, prefix: str = "") -> list[str]:
    """One table row per key, and the rows of the mappings inside it."""
    out = []
    for name, k in section.keys.items():
        full = join(prefix, name)
        cells = (f"`{full}`", k.reader.describe(), default_text(k), k.doc)
        out.append("| " + " | ".join(_cell(c) for c in cells) + " |")
        for suffix, sub in k.reader.children():
            out += rows(sub, full + suffix)
    return out


def _table(section: Section, prefix: str = "") -> str:
    return "\n".join(["| key | type | default | meaning |", "|---|---|---|---|", *rows(section, prefix)])


def keys_markdown() -> str:
    """Everything between the markers, without them."""
    return "\n\n".join(
        [
            _table(ROOT),
            "Each `{position, rpy}` pose:",
            _table(POSE, "<pose>"),
            "The robot registry (`robots_file`) maps each robot name to:",
            _table(ROBOT, "<robot>"),
            "Limits: a scenario or registry file has at most "
            f"{MAX_FILE_BYTES:,} bytes ({MAX_FILE_BYTES / 2**20:g} MiB, refused before it is read) and at most "
            f"{MAX_DEPTH} levels of nesting; dt ≤ {fmt_number(MAX_DT)} s; a run has at least one step and at most "
            f"{MAX_STEPS:,} steps (duration / dt); `name` matches `{NAME_CHARS}` and has no `..`.",
        ]
    )


def replace_block(text: str, block: str) -> str:
    """`text` with what lies between the markers replaced by `block`."""
    start, end = text.find(BEGIN), text.find(END)
    if start < 0 or end < start:
        raise ValueError(f"the markers {BEGIN!r} ... {END!r} are missing")
    return text[: start + len(BEGIN)] + "\n" + block + "\n" + text[end:]


def current_block(text: str) -> str:
    """What lies between the markers of `text`."""
    start, end = text.find(BEGIN), text.find(END)
    if start < 0 or end < start:
        raise ValueError(f"the markers {BEGIN!r} ... {END!r} are missing")
    return text[start + len(BEGIN) : end].strip("\n")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    group = ap.add_mutually_exclusive_group()
    group.add_argument("--write", metavar="MARKDOWN", help="replace the tables between the markers of this file")
    group.add_argument("--check", metavar="MARKDOWN", help="exit 1 if this file's tables differ from the generated")
    args = ap.parse_args(argv)
    block = keys_markdown()
    path = args.write or args.check
    if path is None:
        print(block)
        return 0
    with open(path, encoding="utf-8") as f:
        text = f.read()
    try:
        if args.check:
            same = current_block(text) == block
            if not same:
                print(f"{path}: the key tables differ from the declarations; run --write {path}", file=sys.stderr)
            return 0 if same else 1
        new = replace_block(text, block)
    except ValueError as exc:
        print(f"{path}: {exc}", file=sys.stderr)
        return 2
    if new != text:
        with open(path, "w", encoding="utf-8") as f:
            f.write(new)
    return 0


if __name__ == "__main__":
    sys.exit(main())
