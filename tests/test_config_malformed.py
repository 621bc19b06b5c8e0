"""Every malformed scenario file or override fails with one clear ConfigError:
a key naming what is wrong, one line, naming the file (no simulator here)."""

from __future__ import annotations

import os
import pickle
import random
import time

import pytest

from conftest import SCENARIOS
from coord_common.config import ConfigError, load_scenario
from coord_common.config.scenario import MAX_STEPS
from coord_common.config.yaml_io import MAX_DEPTH, MAX_FILE_BYTES
from coord_common.scenario_checks import check_feasible, load_checked_scenario

TRANSPORT = os.path.join(SCENARIOS, "two_arm_transport.yaml")
ROBOTS = os.path.abspath(os.path.join(SCENARIOS, "..", "robots", "robots.yaml"))


def transport_text() -> str:
    # robots_file defaults relative to the scenario's folder: point it back at the real one.
    with open(TRANSPORT, encoding="utf-8") as f:
        return f.read() + f"\nrobots_file: {ROBOTS}\n"


def edit(old: str, new: str):
    def fn(text: str) -> str:
        assert old in text, old
        return text.replace(old, new, 1)

    return fn


def text_file(content):
    """A scenario file in tmp_path: `content` is a str, bytes, or an edit of the transport text."""

    def make(tmp_path) -> str:
        data = content(transport_text()) if callable(content) else content
        p = tmp_path / "scenario.yaml"
        p.write_bytes(data if isinstance(data, bytes) else data.encode("utf-8"))
        return str(p)

    return make


TRANSPORT_COPY = text_file(lambda t: t)


def missing(tmp_path) -> str:
    return str(tmp_path / "none.yaml")


def directory(tmp_path) -> str:
    return str(tmp_path)


def sparse_100_mb(tmp_path) -> str:
    p = tmp_path / "huge.yaml"
    with open(p, "wb") as f:
        f.truncate(100 * 2**20)  # sparse: instant to make; the loader must not read it
    return str(p)


def bad_registry(tmp_path) -> str:
    reg = tmp_path / "robots.yaml"
    reg.write_text("iiwa14: {urdf: nowhere.urdf, tool_link: x, torque_limits: [1.0]}\n")
    return text_file(edit(f"robots_file: {ROBOTS}", f"robots_file: {reg}"))(tmp_path)


def duplicate_in_registry(tmp_path) -> str:
    reg = tmp_path / "robots.yaml"
    with open(ROBOTS, encoding="utf-8") as f:
        reg.write_text(f.read().replace("  joint_damping: 0.0\n", "  joint_damping: 0.0\n  joint_damping: 0.1\n", 1))
    return text_file(edit(f"robots_file: {ROBOTS}", f"robots_file: {reg}"))(tmp_path)


garbage = bytes(random.Random(0).randrange(256) for _ in range(4096))

# (make the file, overrides, expected key, a text the message must contain, the feasibility checks too)
CASES = [
    # The file itself.
    pytest.param(text_file("name: [unclosed\n"), [], "<file>", "line 2, column 1", False, id="yaml-syntax"),
    pytest.param(text_file(edit("\n  mass: 4.0", "\n\tmass: 4.0")), [], "<file>", "tabs", False, id="tab-indent"),
    pytest.param(text_file(""), [], "<file>", "empty", False, id="empty"),
    pytest.param(text_file("# nothing\n\n# here\n"), [], "<file>", "only comments", False, id="comments-only"),
    pytest.param(text_file("- name\n- dt\n"), [], "<root>", "got a list", False, id="list-root"),
    pytest.param(text_file("two_arm_transport\n"), [], "<root>", "got a str", False, id="scalar-root"),
    pytest.param(text_file(garbage), [], "<file>", "text", False, id="binary"),
    pytest.param(text_file(b"name: \x80\x81\xfe\n"), [], "<file>", "not UTF-8", False, id="not-utf8"),
    pytest.param(text_file(b"name: caf\xe9\n"), [], "<file>", "not UTF-8", False, id="latin-1"),
    pytest.param(text_file("name: \x07bell\n"), [], "<file>", "line 1, column 7", False, id="control-char"),
    pytest.param(text_file(lambda t: t.encode("utf-16")), [], "<file>", "UTF-16", False, id="utf-16"),
    pytest.param(text_file(lambda t: t.encode("utf-16-le")), [], "<file>", "NUL", False, id="utf-16-no-bom"),
    pytest.param(missing, [], "<file>", "no such scenario file", False, id="no-such-file"),
    pytest.param(directory, [], "<file>", "is a directory", False, id="directory"),
    pytest.param(sparse_100_mb, [], "<file>", f"more than the {MAX_FILE_BYTES}", False, id="too-large"),
    pytest.param(
        text_file(edit("dt: 0.001", "dt: 0.001\ndt: 0.002")), [], "<file>", "given twice", False, id="duplicate-key"
    ),
    pytest.param(
        text_file(edit("  mass: 4.0", "  mass: 4.0\n  mass: 5.0")),
        [],
        "<file>",
        "line 11",
        False,
        id="duplicate-nested-key",
    ),
    pytest.param(
        text_file("name: " + "[" * 200 + "]" * 200 + "\n"), [], "<file>", "nested", False, id="too-deep-for-yaml"
    ),
    pytest.param(
        text_file(edit("sim:", "extra: " + "[" * MAX_DEPTH + "]" * MAX_DEPTH + "\nsim:")),
        [],
        "<file>",
        f"deeper than {MAX_DEPTH}",
        False,
        id="too-deep",
    ),
    pytest.param(
        text_file(edit("sim:", "loop: &a [*a]\nsim:")), [], "<file>", "contains itself", False, id="alias-loop"
    ),
    pytest.param(text_file(edit("dt: 0.001", "dt: " + "9" * 5000)), [], "<file>", "too long", False, id="huge-int"),
    pytest.param(text_file(edit("name: two_arm_transport\n", "")), [], "name", "missing", False, id="no-name"),
    pytest.param(
        text_file(edit("name: two_arm_transport", "name: ../../../somewhere")),
        [],
        "name",
        "output folder",
        False,
        id="name-escapes",
    ),
    pytest.param(TRANSPORT_COPY, ["name=/tmp/x"], "name", "file name", False, id="name-absolute"),
    pytest.param(TRANSPORT_COPY, ["name=a..b"], "name", "file name", False, id="name-dotdot"),
    pytest.param(TRANSPORT_COPY, ["name='two arms'"], "name", "file name", False, id="name-space"),
    pytest.param(bad_registry, [], "robots.iiwa14.urdf", "no such file", False, id="registry-value"),
    pytest.param(duplicate_in_registry, [], "<file>", "given twice", False, id="registry-duplicate"),
    # The run's length.
    pytest.param(TRANSPORT_COPY, ["dt=1.0e-9"], "duration", f"{MAX_STEPS:,}", False, id="dt-tiny"),
    pytest.param(TRANSPORT_COPY, ["duration=1.0e+5"], "duration", f"{MAX_STEPS:,}", False, id="duration-long"),
    pytest.param(TRANSPORT_COPY, ["duration=0.0005"], "duration", "one step", False, id="shorter-than-a-step"),
    pytest.param(TRANSPORT_COPY, ["dt=1e-3"], "dt", "1.0e-3", False, id="exponent-as-text"),
    pytest.param(
        TRANSPORT_COPY,
        ["object.grasps.right_face.position=[-0.2, 0, 0]"],
        "controller.squeeze[0].between",
        "coincide",
        False,
        id="squeeze-no-direction",
    ),
    # Overrides.
    pytest.param(TRANSPORT_COPY, ["object.mass"], "--set object.mass", "key=value", False, id="set-no-equals"),
    pytest.param(TRANSPORT_COPY, ["object.mass=[1,"], "--set object.mass", "not valid YAML", False, id="set-bad-yaml"),
    pytest.param(TRANSPORT_COPY, ["object.mass=\x00\xff"], "--set object.mass", "not allowed", False, id="set-binary"),
    pytest.param(
        TRANSPORT_COPY, ["object.mass=\udcff\udcfe"], "--set object.mass", "not allowed", False, id="set-undecodable"
    ),
    pytest.param(TRANSPORT_COPY, ["object.mass={a: 1, a: 2}"], "--set object.mass", "twice", False, id="set-dup"),
    pytest.param(TRANSPORT_COPY, ["object.mass.x=1"], "--set object.mass.x", "not a mapping", False, id="set-below"),
    pytest.param(TRANSPORT_COPY, ["object..mass=1"], "--set object..mass", "dotted", False, id="set-empty-part"),
    pytest.param(TRANSPORT_COPY, ["object.colour=red"], "object.colour", "unknown key", False, id="set-unknown"),
    # Feasibility (scenario_checks, Pinocchio only).
    pytest.param(
        TRANSPORT_COPY, ["arms.left.base.position=[-3, 0, 0]"], "arms.left.grasp", "reach", True, id="out-of-reach"
    ),
    pytest.param(
        TRANSPORT_COPY,
        ["arms.left.seed=[0, 2, 0, 2, 0, 2, 0]"],
        "arms.left.seed",
        "try another seed",
        True,
        id="bad-seed",
    ),
    pytest.param(
        TRANSPORT_COPY, ["arms.left.seed=[3, -2, 3, 2, 3, 2, 3]"], "arms.left.seed[0]", "limits", True, id="seed-limits"
    ),
    pytest.param(
        TRANSPORT_COPY,
        ["arms.left.base.position=[0, -0.15, 0.45]"],
        "arms.left.base",
        "inside the object",
        True,
        id="base-in-object",
    ),
    pytest.param(
        TRANSPORT_COPY,
        ["arms.right.base={position: [-0.86, 0.01, 0.0]}"],
        "arms.right.base",
        "arm left's base",
        True,
        id="bases-together",
    ),
    pytest.param(
        TRANSPORT_COPY,
        ["controller.squeeze=[{between: [left, right], force: 5000}]"],
        "controller.squeeze[0].force",
        "can push",
        True,
        id="squeeze-too-large",
    ),
]


@pytest.mark.parametrize("make, overrides, key, text, checked", CASES)
def test_malformed_scenario_fails_clearly(tmp_path, make, overrides, key, text, checked):
    path = make(tmp_path)
    load = load_checked_scenario if checked else load_scenario
    t0 = time.perf_counter()
    with pytest.raises(ConfigError) as info:
        load(path, overrides)
    if make is sparse_100_mb:
        assert time.perf_counter() - t0 < 1.0  # refused before it is read
    err = info.value
    assert err.key == key, err.one_line()
    assert text in err.message, err.one_line()
    assert str(err) == f"{key}: {err.message}"
    assert "\n" not in str(err) and "\n" not in err.one_line() and len(err.one_line()) < 400
    assert err.file == (str(tmp_path / "robots.yaml") if make in (bad_registry, duplicate_in_registry) else path)
    assert err.file in err.one_line()
    assert pickle.loads(pickle.dumps(err)).one_line() == err.one_line()


def test_the_unedited_copy_is_valid(tmp_path):
    """So each case above fails for its edit alone."""
    check_feasible(load_scenario(TRANSPORT_COPY(tmp_path)))


def test_a_parsing_error_never_escapes_as_another_type(tmp_path):
    """Random edits of the transport text: a Scenario or a ConfigError, nothing else."""
    text = transport_text()
    rng = random.Random(1)
    alphabet = "\t\n :-[]{},&*!|>'\"#%@`0123456789.eE+-abcxyz\x00\x7f\u00e9"
    p = tmp_path / "s.yaml"
    for _ in range(150):
        chars = list(text)
        for _ in range(rng.randint(1, 4)):
            i = rng.randrange(len(chars))
            op = rng.random()
            if op < 0.4:
                chars[i] = rng.choice(alphabet)
            elif op < 0.7:
                del chars[i]
            else:
                chars.insert(i, rng.choice(alphabet))
        p.write_text("".join(chars), encoding="utf-8")
        try:
            load_scenario(str(p))
        except ConfigError as exc:
            assert "\n" not in exc.one_line()
