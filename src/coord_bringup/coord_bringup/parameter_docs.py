"""docs/interfaces.md's parameter tables, generated from the nodes' own tables
(each node module's PARAMETERS); tests/test_params.py fails when they drift.

    python -m coord_bringup.parameter_docs --write docs/interfaces.md

Each table sits between `<!-- parameters: NODE -->` and `<!-- /parameters -->`.
"""

from __future__ import annotations

import argparse
import re
import sys

from coord_ros.params import NodeParameters, markdown_table

BLOCK = re.compile(r"(<!-- parameters: (\w+) -->\n)(.*?)(<!-- /parameters -->)", re.S)


def tables() -> dict[str, NodeParameters]:
    """Every node's parameter table, by node name."""
    from coord_arm_module.arm_node import PARAMETERS as ARM
    from coord_bringup.sequencer_node import PARAMETERS as SEQUENCER
    from coord_coordinator.coordinator_node import PARAMETERS as COORDINATOR
    from coord_sim_bridge.bridge_node import PARAMETERS as BRIDGE

    return {t.node: t for t in (BRIDGE, ARM, COORDINATOR, SEQUENCER)}


def render(text: str) -> str:
    """`text` with every parameter block regenerated; KeyError for an unknown node."""
    known = tables()
    return BLOCK.sub(lambda m: m.group(1) + markdown_table(known[m.group(2)]) + "\n" + m.group(4), text)


def blocks(text: str) -> set[str]:
    return {m.group(2) for m in BLOCK.finditer(text)}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--write", metavar="FILE", help="rewrite FILE's parameter blocks in place")
    args = ap.parse_args(argv)
    if args.write:
        with open(args.write, encoding="utf-8") as f:
            text = f.read()
        with open(args.write, "w", encoding="utf-8") as f:
            f.write(render(text))
    else:
        for t in tables().values():
            print(f"### {t.node}\n\n{markdown_table(t)}\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
