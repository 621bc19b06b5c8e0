"""Declaring a YAML section once: each key's reader, default, check and meaning.

A scenario dataclass declares its YAML keys on its fields::

    @dataclass(frozen=True)
    class SimSpec:
        solver_iterations: int = key(Integer(minimum=1), 50, "PyBullet constraint solver iterations")
        gui: bool = key(Bool(), False, "PyBullet GUI")

    SIM = Section.of(SimSpec)

`Section.read` then rejects unknown keys (naming the dotted key and the allowed
ones), fills defaults, reads each value naming its dotted key in errors, runs
each key's check and the section's cross-field checks, and builds the
dataclass. A section whose keys are not a dataclass's fields lists its keys
itself: ``Section({"waypoints": Key(...)})``. docs.py renders the same
declarations as the key table of docs/scenarios.md.
"""

from __future__ import annotations

import copy
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, fields, replace
from typing import Any

from coord_common.config.errors import ConfigError
from coord_common.config.readers import Context, Reader, join


class _Marker:
    def __init__(self, name: str):
        self.name = name

    def __repr__(self) -> str:
        return self.name


REQUIRED = _Marker("REQUIRED")  # no default: the key must be given
ABSENT = _Marker("ABSENT")  # no default: a key not given has no value (for keys that exclude each other)


@dataclass(frozen=True)
class Computed:
    """A default computed from the section's values read before it."""

    fn: Callable[[Mapping[str, Any], Context], Any]
    doc: str


# A check raises ConfigError; it gets the value (or the section's values), the dotted key and the context.
KeyCheck = Callable[[Any, str, Context], None]
SectionCheck = Callable[[dict[str, Any], str, Context], None]


@dataclass(frozen=True)
class Key:
    """One YAML key. `default` is a YAML value read like a given one, None
    (the value is None), REQUIRED, ABSENT or Computed."""

    reader: Reader
    default: Any = REQUIRED
    doc: str = ""
    check: KeyCheck | None = None  # runs once every key of the section is read
    default_doc: str | None = None  # the docs' default column, when the default is not a plain value


def key(
    reader: Reader,
    default: Any = REQUIRED,
    doc: str = "",
    *,
    check: KeyCheck | None = None,
    default_doc: str | None = None,
    init_default: bool = False,
) -> Any:
    """A dataclass field that is a YAML key. With `init_default` the dataclass
    takes the same (immutable) default when built in code."""
    k = Key(reader, default, doc, check, default_doc)
    if init_default:
        return field(default=default, metadata={"key": k})
    return field(metadata={"key": k})


class Section(Reader):
    """A YAML mapping of declared keys, read into `build(values, ctx)` (a dict without `build`)."""

    def __init__(
        self,
        keys: Mapping[str, Key],
        *,
        build: Callable[[dict[str, Any], Context], Any] | None = None,
        checks: tuple[SectionCheck, ...] = (),
        root: bool = False,
        expand: bool = True,
        doc_type: str | None = None,
    ):
        self.keys = dict(keys)
        self.build = build
        self.checks = checks
        self.root = root  # its values are the context's `scenario` for everything inside
        self.expand = expand  # the docs list its keys (else it is one type, e.g. a pose)
        self.doc_type = doc_type

    @classmethod
    def of(cls, spec: type, *, named: bool = False, **kw: Any) -> Section:
        """The section of a dataclass whose `key(...)` fields are its YAML keys;
        `named`: its `name` field is the entry's name in a MappingOf."""
        keys = {f.name: f.metadata["key"] for f in fields(spec) if "key" in f.metadata}
        if "build" not in kw:
            kw["build"] = (lambda v, ctx: spec(name=ctx.name, **v)) if named else (lambda v, ctx: spec(**v))
        return cls(keys, **kw)

    def read(self, v: Any, path: str, ctx: Context) -> Any:
        if not isinstance(v, dict):
            raise ConfigError(path or "<root>", f"expected a mapping, got {type(v).__name__}")
        for k in v:
            if k not in self.keys:
                raise ConfigError(join(path, str(k)), f"unknown key (allowed: {', '.join(sorted(self.keys))})")
        values: dict[str, Any] = {}
        inner = replace(
            ctx,
            section=values,
            given=frozenset(k for k in self.keys if k in v),
            scenario=values if self.root else ctx.scenario,
        )
        for name, k in self.keys.items():
            p = join(path, name)
            if name in v:
                values[name] = k.reader.read(v[name], p, inner)
            elif k.default is REQUIRED:
                raise ConfigError(p, "missing required key")
            elif k.default is ABSENT:
                continue
            elif isinstance(k.default, Computed):
                values[name] = k.default.fn(values, inner)
            elif k.default is None:
                values[name] = None
            else:
                values[name] = k.reader.read(copy.deepcopy(k.default), p, inner)
        for name, k in self.keys.items():
            if k.check is not None and name in values:
                k.check(values[name], join(path, name), inner)
        for check in self.checks:
            check(values, path, inner)
        return values if self.build is None else self.build(values, ctx)

    def describe(self) -> str:
        return self.doc_type or "`{" + ", ".join(self.keys) + "}`"

    def children(self) -> list[tuple[str, Any]]:
        return [("", self)] if self.expand else []
