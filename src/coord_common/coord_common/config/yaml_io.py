"""Reading a scenario or registry file, and an override's value, as YAML that is safe to validate.

Everything that can go wrong before the schema sees the data becomes a
`ConfigError`: a missing or unreadable path, a file over `MAX_FILE_BYTES`
(refused before it is read), bytes that are not UTF-8 text, YAML syntax (with
its line and column), a key given twice in one mapping (PyYAML would keep the
second silently), an empty file, a root that is not a mapping, and nesting
deeper than `MAX_DEPTH` (or an alias that contains itself).
"""

from __future__ import annotations

import os
from typing import Any

import yaml

from coord_common.config.errors import ConfigError, show

MAX_FILE_BYTES = 1 << 20  # 1 MiB: the shipped scenarios are about 4 kB
MAX_DEPTH = 32  # mapping and list levels; a scenario needs 6

_BOMS = {
    b"\xff\xfe\x00\x00": "UTF-32",
    b"\x00\x00\xfe\xff": "UTF-32",
    b"\xff\xfe": "UTF-16",
    b"\xfe\xff": "UTF-16",
}


class StrictLoader(yaml.SafeLoader):
    """SafeLoader that refuses a key given twice in one mapping, and an integer
    too long for Python to convert (a ValueError, not a YAML error, in PyYAML)."""

    def construct_mapping(self, node: yaml.MappingNode, deep: bool = False) -> dict:
        if isinstance(node, yaml.MappingNode):
            seen: dict[Any, yaml.Mark] = {}
            for key_node, _ in node.value:  # own keys only: a merge (<<) may be overridden
                if key_node.tag == "tag:yaml.org,2002:merge":
                    continue
                k = self.construct_object(key_node, deep=True)
                try:
                    first = seen.get(k)
                except TypeError:  # unhashable: construct_mapping reports it
                    continue
                if first is not None:
                    raise yaml.constructor.ConstructorError(
                        None, None, f"key {show(k)} given twice (first on line {first.line + 1})", key_node.start_mark
                    )
                seen[k] = key_node.start_mark
        return super().construct_mapping(node, deep=deep)

    def construct_yaml_int(self, node: yaml.ScalarNode) -> int:
        try:
            return super().construct_yaml_int(node)
        except ValueError:  # more digits than Python converts (sys.get_int_max_str_digits)
            raise yaml.constructor.ConstructorError(
                None, None, f"an integer of {len(node.value)} characters is too long", node.start_mark
            ) from None


StrictLoader.add_constructor("tag:yaml.org,2002:int", StrictLoader.construct_yaml_int)


def _line_col(text: str, position: int) -> tuple[int, int]:
    line = text.count("\n", 0, position) + 1
    return line, position - (text.rfind("\n", 0, position) + 1) + 1


def _yaml_problem(exc: Exception, text: str) -> str:
    """'line L, column C: problem' of a PyYAML error, on one line."""
    if isinstance(exc, yaml.reader.ReaderError):
        line, col = _line_col(text, exc.position)
        return f"line {line}, column {col}: character {chr(exc.character)!r} is not allowed in YAML"
    if isinstance(exc, yaml.MarkedYAMLError) and exc.problem_mark is not None:
        mark = exc.problem_mark
        problem = exc.problem or "syntax error"
        if "'\\t'" in problem:
            problem += " (YAML indents with spaces, not tabs)"
        where = f"line {mark.line + 1}, column {mark.column + 1}: {problem}"
        if exc.context and exc.context_mark is not None:
            where += f" ({exc.context} on line {exc.context_mark.line + 1})"
        elif exc.context:
            where += f" ({exc.context})"
        return where
    return str(exc)


def _nesting_problem(value: Any) -> str | None:
    """Why a loaded value is too deep or cyclic to validate, or None. Shared
    aliases are measured once, so an alias bomb costs linear time."""
    heights: dict[int, int] = {}
    active: set[int] = set()

    def height(node: Any, depth: int) -> int:
        if not isinstance(node, (dict, list)):
            return 0
        i = id(node)
        if i in active:
            raise _TooDeep("an alias contains itself")
        if i not in heights:
            if depth >= MAX_DEPTH:
                raise _TooDeep(f"nested deeper than {MAX_DEPTH} levels")
            active.add(i)
            children = node.values() if isinstance(node, dict) else node
            heights[i] = 1 + max((height(c, depth + 1) for c in children), default=0)
            active.discard(i)
        if depth + heights[i] > MAX_DEPTH:
            raise _TooDeep(f"nested deeper than {MAX_DEPTH} levels")
        return heights[i]

    try:
        height(value, 0)
    except _TooDeep as exc:
        return str(exc)
    return None


class _TooDeep(Exception):
    pass


def parse_yaml(text: str, key: str, what: str) -> Any:
    """`text` as YAML (StrictLoader); ConfigError(key, '<what> is not valid YAML: line L, column C: ...')."""
    try:
        value = yaml.load(text, Loader=StrictLoader)  # StrictLoader is a SafeLoader
    except yaml.YAMLError as exc:
        raise ConfigError(key, f"{what} is not valid YAML: {_yaml_problem(exc, text)}") from None
    except RecursionError:
        raise ConfigError(key, f"{what} is nested too deeply to read (at most {MAX_DEPTH} levels)") from None
    problem = _nesting_problem(value)
    if problem is not None:
        raise ConfigError(key, f"{what}: {problem}")
    return value


def read_text_file(path: str, what: str = "scenario") -> str:
    """The UTF-8 text of a regular file of at most MAX_FILE_BYTES; ConfigError('<file>', ...) otherwise."""
    if not os.path.exists(path):
        raise ConfigError("<file>", f"no such {what} file: {path}", path)
    if os.path.isdir(path):
        raise ConfigError("<file>", f"{path} is a directory, not a {what} file", path)
    if not os.path.isfile(path):
        raise ConfigError("<file>", f"{path} is not a regular file", path)
    try:
        size = os.path.getsize(path)
        if size > MAX_FILE_BYTES:
            raise ConfigError(
                "<file>", f"{path} has {size} bytes, more than the {MAX_FILE_BYTES} a {what} file may have", path
            )
        with open(path, "rb") as f:
            data = f.read(MAX_FILE_BYTES + 1)  # the size may have changed since stat
    except OSError as exc:
        raise ConfigError("<file>", f"cannot read {path}: {exc.strerror or exc}", path) from None
    if len(data) > MAX_FILE_BYTES:
        raise ConfigError("<file>", f"{path} has more than the {MAX_FILE_BYTES} bytes a {what} file may have", path)
    for bom, name in _BOMS.items():
        if data.startswith(bom):
            raise ConfigError("<file>", f"{path} is {name} text: save it as UTF-8", path)
    if b"\x00" in data:
        line = data.count(b"\n", 0, data.index(b"\x00")) + 1
        raise ConfigError("<file>", f"{path} is not text: a NUL byte on line {line} (binary, or UTF-16?)", path)
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line = data.count(b"\n", 0, exc.start) + 1
        raise ConfigError(
            "<file>", f"{path} is not UTF-8 text: byte 0x{data[exc.start]:02x} on line {line} ({exc.reason})", path
        ) from None


def read_mapping_file(path: str, what: str = "scenario") -> dict:
    """A YAML file whose root is a mapping (see the module's docstring for what is refused)."""
    path = os.fspath(path)
    text = read_text_file(path, what)
    try:
        value = parse_yaml(text, "<file>", path)
    except ConfigError as exc:
        raise exc.in_file(path) from None
    if value is None:
        raise ConfigError("<file>", f"{path} is empty (or only comments): expected a mapping of {what} keys", path)
    if not isinstance(value, dict):
        raise ConfigError("<root>", f"expected a mapping of {what} keys, got a {type(value).__name__}", path)
    return value
