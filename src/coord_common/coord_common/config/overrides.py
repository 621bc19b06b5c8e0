"""`--set key=value` overrides of a scenario's raw values (value parsed as YAML)."""

from __future__ import annotations

import copy
from collections.abc import Iterable

from coord_common.config.errors import ConfigError, show
from coord_common.config.yaml_io import parse_yaml


def _clip(text: str, n: int = 80) -> str:
    return text if len(text) <= n else text[: n - 3] + "..."


def apply_overrides(raw: dict, overrides: Iterable[str]) -> dict:
    """Apply ``key.sub=value`` overrides (value parsed as YAML) to a copy of a raw
    scenario. A bad override raises ConfigError keyed ``--set KEY``."""
    if not isinstance(raw, dict):
        raise ConfigError("<root>", f"expected a mapping, got {type(raw).__name__}")
    raw = copy.deepcopy(raw)
    for item in overrides:
        if not isinstance(item, str):
            raise ConfigError("--set", f"expected a key=value string, got {show(item)}")
        if "=" not in item:
            raise ConfigError(f"--set {_clip(item)}", "an override must read key=value, e.g. object.mass=6.0")
        key, text = item.split("=", 1)
        key = key.strip()
        name = f"--set {_clip(key or item)}"
        parts = key.split(".")
        if not all(parts):
            raise ConfigError(name, "an override's key is a dotted scenario key, e.g. object.mass")
        value = parse_yaml(text, name, "the value")
        node = raw
        for i, part in enumerate(parts[:-1]):
            nxt = node.get(part)
            if nxt is None:
                nxt = {}
                node[part] = nxt
            if not isinstance(nxt, dict):
                raise ConfigError(name, f"cannot set a key below {'.'.join(parts[: i + 1])}: it is not a mapping")
            node = nxt
        node[parts[-1]] = value
    return raw
