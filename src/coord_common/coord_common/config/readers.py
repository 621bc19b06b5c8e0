"""Typed value readers: each checks one YAML value, names its dotted key in the
error, and describes its type for the docs table (docs/scenarios.md)."""

from __future__ import annotations

import math
import re
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from coord_common.config.errors import ConfigError, show


def join(path: str, key: str) -> str:
    return f"{path}.{key}" if path else key


@dataclass(frozen=True)
class Context:
    """What a reader may depend on beyond its own value."""

    base_dir: str = "."  # relative paths start here (the file's folder)
    # The registry a scenario without `robots_file` and without ../robots/robots.yaml
    # uses: the caller's (the installed one, found through the ament index by coord_ros).
    default_robots_file: str | None = None
    scenario: Mapping[str, Any] = field(default_factory=dict)  # top-level values read so far
    section: Mapping[str, Any] = field(default_factory=dict)  # the enclosing mapping's values read so far
    given: frozenset[str] = frozenset()  # the keys that mapping gives (not defaulted)
    name: str = ""  # this entry's name in a MappingOf
    earlier: Mapping[str, Any] | Sequence[Any] = ()  # the MappingOf's or ListOf's entries read before this one


class Reader:
    """Reads one value: `read` returns it typed or raises ConfigError(path, ...)."""

    def read(self, v: Any, path: str, ctx: Context) -> Any:
        raise NotImplementedError

    def describe(self) -> str:
        """The type column of the docs table."""
        raise NotImplementedError

    def children(self) -> list[tuple[str, Any]]:
        """(key suffix, Section) of the mappings inside, for the docs table."""
        return []


def fmt_number(x: float) -> str:
    """A number as the docs write it: 400, 0.3, 1e-6."""
    s = f"{x:g}"
    return re.sub(r"e([-+])0*(\d)", lambda m: f"e{m.group(1).replace('+', '')}{m.group(2)}", s)


_NUMBER_TEXT = re.compile(r"[-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?")


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def read_float(
    v: Any, path: str, *, positive: bool = False, nonneg: bool = False, maximum: float | None = None
) -> float:
    if not _is_number(v):
        hint = ""
        if isinstance(v, str) and _NUMBER_TEXT.fullmatch(v.strip()):
            hint = " (YAML 1.1 reads an exponent without a dot as text: write e.g. 1.0e-3)"
        raise ConfigError(path, f"expected a number, got {show(v)}{hint}")
    try:
        x = float(v)
    except OverflowError:
        raise ConfigError(path, f"must be finite, got {show(v)}") from None
    if not math.isfinite(x):
        raise ConfigError(path, f"must be finite, got {show(v)}")
    if positive and x <= 0.0:
        raise ConfigError(path, f"must be > 0, got {show(v)}")
    if nonneg and x < 0.0:
        raise ConfigError(path, f"must be >= 0, got {show(v)}")
    if maximum is not None and x > maximum:
        raise ConfigError(path, f"must be <= {fmt_number(maximum)}, got {show(v)}")
    return x


def read_list(v: Any, n: int | None, path: str, what: str = "numbers") -> Sequence[Any]:
    if not isinstance(v, (list, tuple)):
        raise ConfigError(path, f"expected a list of {n if n else 'some'} {what}, got {show(v)}")
    if n is not None and len(v) != n:
        raise ConfigError(path, f"expected {n} {what}, got {len(v)}")
    return v


class Number(Reader):
    """A finite float, optionally > 0 (positive), >= 0 (nonneg), <= maximum."""

    def __init__(self, unit: str = "", *, positive: bool = False, nonneg: bool = False, maximum: float | None = None):
        self.unit, self.positive, self.nonneg, self.maximum = unit, positive, nonneg, maximum

    def read(self, v: Any, path: str, ctx: Context | None = None) -> float:
        return read_float(v, path, positive=self.positive, nonneg=self.nonneg, maximum=self.maximum)

    def range_text(self) -> str:
        if self.maximum is not None:
            m = fmt_number(self.maximum)
            return f"(0, {m}]" if self.positive else f"[0, {m}]" if self.nonneg else f"≤ {m}"
        return "> 0" if self.positive else "≥ 0" if self.nonneg else ""

    def describe(self) -> str:
        rng = self.range_text()
        if self.unit and rng:
            return f"{self.unit} {rng}" if rng[0] in ">≥" else f"{self.unit}, {rng}"
        return self.unit or rng or "number"


class Integer(Reader):
    def __init__(self, minimum: int | None = None):
        self.minimum = minimum

    def read(self, v: Any, path: str, ctx: Context | None = None) -> int:
        if isinstance(v, bool) or not isinstance(v, int):
            raise ConfigError(path, f"expected an integer, got {show(v)}")
        if self.minimum is not None and v < self.minimum:
            raise ConfigError(path, f"must be >= {self.minimum}, got {show(v)}")
        return int(v)

    def describe(self) -> str:
        return "int" if self.minimum is None else f"int ≥ {self.minimum}"


class Bool(Reader):
    def read(self, v: Any, path: str, ctx: Context | None = None) -> bool:
        if not isinstance(v, bool):
            raise ConfigError(path, f"expected true or false, got {show(v)}")
        return v

    def describe(self) -> str:
        return "bool"


class String(Reader):
    """A non-empty string; with `choices`, one of them; with `pattern`, matching it in full."""

    def __init__(
        self,
        choices: tuple[str, ...] | None = None,
        *,
        pattern: str | None = None,
        rule: str = "",
        what: str = "string",
    ):
        self.choices, self.what, self.rule = choices, what, rule
        self.pattern = None if pattern is None else re.compile(pattern)

    def read(self, v: Any, path: str, ctx: Context | None = None) -> str:
        if not isinstance(v, str) or not v:
            raise ConfigError(path, f"expected a non-empty string, got {show(v)}")
        if self.choices is not None and v not in self.choices:
            raise ConfigError(path, f"must be one of {', '.join(self.choices)}, got {show(v)}")
        if self.pattern is not None and not self.pattern.fullmatch(v):
            raise ConfigError(path, f"{self.rule or 'must match ' + self.pattern.pattern}, got {show(v)}")
        return v

    def describe(self) -> str:
        if self.choices is not None:
            return " | ".join(f"`{c}`" for c in self.choices)
        return self.what


class Vector(Reader):
    """A list of numbers of length n: fixed, any (None), or from the context (a callable)."""

    def __init__(
        self,
        n: int | Callable[[Context], int] | None,
        unit: str = "",
        *,
        positive: bool = False,
        nonneg: bool = False,
        n_doc: str = "",
    ):
        self.n, self.unit, self.positive, self.nonneg, self.n_doc = n, unit, positive, nonneg, n_doc

    def read(self, v: Any, path: str, ctx: Context | None = None) -> np.ndarray:
        n = self.n(ctx) if callable(self.n) else self.n
        items = read_list(v, n, path)
        return np.array(
            [read_float(x, f"{path}[{i}]", positive=self.positive, nonneg=self.nonneg) for i, x in enumerate(items)]
        )

    def describe(self) -> str:
        n = self.n_doc or (str(self.n) if isinstance(self.n, int) else "list")
        rng = Number(positive=self.positive, nonneg=self.nonneg).range_text()
        elem = " ".join(s for s in (self.unit, rng) if s)
        return f"{n} × {elem}" if elem else n


class Gain(Reader):
    """A scalar (the same in every direction) or an n-vector; all >= 0."""

    def __init__(self, n: int):
        self.n = n

    def read(self, v: Any, path: str, ctx: Context | None = None) -> np.ndarray:
        if _is_number(v):
            return np.full(self.n, read_float(v, path, nonneg=True))
        return Vector(self.n, nonneg=True).read(v, path, ctx)

    def describe(self) -> str:
        return f"scalar or {self.n}, ≥ 0"


class SPD(Reader):
    """A symmetric positive-definite n x n matrix: a scalar (c I), an n-vector
    (diagonal) or an n x n nested list."""

    def __init__(self, n: int):
        self.n = n

    def read(self, v: Any, path: str, ctx: Context | None = None) -> np.ndarray:
        n = self.n
        if _is_number(v):
            M = read_float(v, path, positive=True) * np.eye(n)
        elif isinstance(v, (list, tuple)) and v and all(isinstance(r, (list, tuple)) for r in v):
            if len(v) != n:
                raise ConfigError(path, f"expected a {n}x{n} matrix, got {len(v)} rows")
            M = np.array([Vector(n).read(r, f"{path}[{i}]", ctx) for i, r in enumerate(v)])
        else:
            M = np.diag(Vector(n).read(v, path, ctx))
        if not np.allclose(M, M.T, rtol=0.0, atol=1e-12 * max(1.0, np.abs(M).max())):
            raise ConfigError(path, "must be symmetric")
        eig = np.linalg.eigvalsh(M)
        if not np.all(np.isfinite(eig)) or eig.min() <= 0.0:
            raise ConfigError(path, "must be positive definite")
        return M

    def describe(self) -> str:
        return f"SPD {self.n}×{self.n}, {self.n} (diagonal) or scalar"


class Ref(Reader):
    """The name of something the scenario defines elsewhere (a robot, a grasp
    frame, an arm): `lookup(ctx)` gives the known names; returns the name, or
    with `value=True` what it names."""

    def __init__(self, lookup: Callable[[Context], Mapping[str, Any]], what: str, known: str, *, value: bool = False):
        self.lookup, self.what, self.known, self.value = lookup, what, known, value

    def read(self, v: Any, path: str, ctx: Context) -> Any:
        name = String().read(v, path)
        table = self.lookup(ctx)
        if name not in table:
            raise ConfigError(path, f"unknown {self.what} {name!r} ({self.known}: {', '.join(table)})")
        return table[name] if self.value else name

    def describe(self) -> str:
        return f"{self.what} name"


class Nullable(Reader):
    """null, or what `item` reads."""

    def __init__(self, item: Reader):
        self.item = item

    def read(self, v: Any, path: str, ctx: Context) -> Any:
        return None if v is None else self.item.read(v, path, ctx)

    def describe(self) -> str:
        return f"{self.item.describe()} or null"

    def children(self) -> list[tuple[str, Any]]:
        return self.item.children()


class ListOf(Reader):
    """A list of `item`s, returned as a tuple."""

    def __init__(self, item: Reader, *, non_empty: bool = False):
        self.item, self.non_empty = item, non_empty

    def read(self, v: Any, path: str, ctx: Context) -> tuple:
        if not isinstance(v, (list, tuple)) or (self.non_empty and not v):
            raise ConfigError(path, f"expected a {self.describe()}")
        out: list[Any] = []
        for i, x in enumerate(v):
            out.append(self.item.read(x, f"{path}[{i}]", replace(ctx, earlier=out)))
        return tuple(out)

    def describe(self) -> str:
        return f"{'non-empty ' if self.non_empty else ''}list of {self.item.describe()}"

    def children(self) -> list[tuple[str, Any]]:
        return [("[i]" + s, sec) for s, sec in self.item.children()]


_NO_FILL = object()


class MappingOf(Reader):
    """A mapping of names to `item`s, returned as a dict with str keys.

    With `keys` (names from the context) other names are unknown keys, and with
    `fill` a missing name reads `fill`; the result is then in `keys` order.
    `name_rule(name)` returns why a name is refused, or None."""

    def __init__(
        self,
        item: Reader,
        *,
        placeholder: str = "name",
        keys: Callable[[Context], Iterable[str]] | None = None,
        fill: Any = _NO_FILL,
        non_empty: bool = False,
        name_rule: Callable[[str], str | None] | None = None,
    ):
        self.item, self.placeholder, self.keys, self.fill = item, placeholder, keys, fill
        self.non_empty, self.name_rule = non_empty, name_rule

    def read(self, v: Any, path: str, ctx: Context) -> dict[str, Any]:
        if not isinstance(v, dict) or (self.non_empty and not v):
            raise ConfigError(path, f"expected a {self.describe()}")
        out: dict[str, Any] = {}
        if self.keys is not None:
            allowed = list(self.keys(ctx))
            for k in v:
                if k not in allowed:
                    raise ConfigError(join(path, str(k)), f"unknown key (allowed: {', '.join(sorted(allowed))})")
            names = [k for k in allowed if k in v or self.fill is not _NO_FILL]
        else:
            names = list(v)
        for k in names:
            name = str(k)
            p = join(path, name)
            if self.name_rule is not None and (why := self.name_rule(name)) is not None:
                raise ConfigError(p, why)
            x = v[k] if k in v else self.fill
            out[name] = self.item.read(x, p, replace(ctx, name=name, earlier=out))
        return out

    def describe(self) -> str:
        return f"{'non-empty ' if self.non_empty else ''}mapping of {self.placeholder} → {self.item.describe()}"

    def children(self) -> list[tuple[str, Any]]:
        return [(f".<{self.placeholder}>" + s, sec) for s, sec in self.item.children()]
