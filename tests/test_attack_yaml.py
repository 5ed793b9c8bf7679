"""Attacks on scenario YAML (issue 20: High-3, Medium-1, Medium-2, Low-1): alias bombs under
any key (a sweep's values, a part's mass), nesting built from aliases, recursive aliases, huge
integer literals in every notation, and keys or file names with control characters. Each is
one line naming the file, exit status 2, never a traceback; a property test checks the
expanded size and depth the loader computes against a brute-force expansion."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scenario_texts import BLOCK_ON_FENCE

from stable_transport import limits
from stable_transport.cli import main
from stable_transport.errors import ScenarioError
from stable_transport.scenario import load_scenario

GOOD = BLOCK_ON_FENCE
SWEEP = """\
sweep:
  vary:
    - key: contact_mu
      values: {values}
  metrics: [translation_width]
  objective: translation_width
"""


def run(capsys, path, *argv):
    try:
        rc = main(["classify", str(path), "--translate", "90", *argv])
    except SystemExit as exc:
        rc = exc.code
    out, err = capsys.readouterr()
    return rc, out, err


def assert_one_line(rc, err, path, *words):
    assert rc == 2, err
    assert "Traceback" not in err and "internal error" not in err, err
    assert len(err.strip().splitlines()) == 1, err
    assert str(path) in err or repr(str(path)) in err, err
    for w in words:
        assert w in err, err


def _write(tmp_path, text, name="s.yaml") -> Path:
    p = tmp_path / name
    p.write_text(text)
    return p


def _laughs(levels: int = 9, fan: int = 10) -> list[str]:
    """Anchors a0..a{levels-1}: a0 is a list of ``fan`` ones, a{i} lists a{i-1} ``fan`` times,
    so a{i} expands to fan**(i+1) numbers."""
    out = ["&a0 [" + ", ".join(["1"] * fan) + "]"]
    out += [f"&a{i} [" + ", ".join([f"*a{i - 1}"] * fan) + "]" for i in range(1, levels)]
    return out


def test_alias_bomb_in_sweep_values_is_refused(tmp_path, capsys):
    """The reproducer of High-3: a 2 kB sweep file whose values expand to 10^9 numbers. Its
    variants were hashed fully expanded (sweep hung); now the loader refuses it."""
    text = GOOD + SWEEP.format(values="[" + ", ".join(_laughs()) + "]")
    assert len(text) < 2500
    p = _write(tmp_path, text)
    with pytest.raises(ScenarioError, match="MAX_YAML_NODES"):
        load_scenario(p)
    rc, out, err = run(capsys, p)
    assert_one_line(rc, err, p, "MAX_YAML_NODES", "line ")


def test_alias_bomb_under_a_number_key_is_refused(tmp_path, capsys):
    """The same bomb as ``parts[0].mass`` (its anchors under a list ahead of the parts)."""
    text = GOOD.replace("parts:\n", "parts:\n" + "".join(f"  - {a}\n" for a in _laughs())
                        ).replace("mass: 1.0", "mass: *a8")
    p = _write(tmp_path, text)
    rc, out, err = run(capsys, p)
    assert_one_line(rc, err, p, "MAX_YAML_NODES")


def test_a_large_file_without_aliases_is_not_a_bomb(tmp_path):
    """The size limit only bites through aliases: 270,000 nodes written out load."""
    p = _write(tmp_path, GOOD + SWEEP.format(values="[" + ",".join(["[1,1]"] * 90_000) + "]"))
    assert p.stat().st_size < limits.MAX_SCENARIO_BYTES
    sc = load_scenario(p)
    assert sc.sweep.vary[0].values[-1] == [1, 1] and len(sc.sweep.vary[0].values) == 90_000


def _alias_nesting(anchors: int = 60, levels: int = 25) -> str:
    lines, prev = [], "1"
    for i in range(anchors):
        lines.append(f"  k{i}: &n{i} " + "[" * levels + prev + "]" * levels)
        prev = f"*n{i}"
    return "description:\n" + "\n".join(lines) + "\n"


def test_alias_built_nesting_is_refused(tmp_path, capsys):
    """Medium-2: 60 anchors of 25 levels each nest 1,500 levels once expanded; every literal
    nesting is shallow, so the event-stream check passed it and a sweep's deepcopy/JSON ended
    in RecursionError. Refused at load now, naming the depth limit."""
    text = GOOD.replace("name: block against a flat fence\n", "name: deep\n") + _alias_nesting()
    text += SWEEP.format(values="[0.1, *n59]")
    p = _write(tmp_path, text)
    with pytest.raises(ScenarioError, match="MAX_YAML_DEPTH"):
        load_scenario(p)
    rc, out, err = run(capsys, p)
    assert_one_line(rc, err, p, "MAX_YAML_DEPTH")


def test_recursive_alias_is_refused(tmp_path, capsys):
    p = _write(tmp_path, GOOD + "description: &r [1, *r]\n")
    rc, out, err = run(capsys, p)
    assert_one_line(rc, err, p, "recursive")


@pytest.mark.parametrize(("literal", "key"), [
    ("9" * 5000, None),                 # beyond Python's int conversion limit
    ("0x" + "f" * 5000, None),          # hex converts, but cannot be printed
    ("0" + "7" * 5000, None),           # YAML 1.1 octal
    ("0b" + "1" * 5000, None),
    ("-0x" + "f" * 2000, None),
    ("1" + ":30" * 2000, None),         # YAML 1.1 sexagesimal
    ("0x" + "f" * 900, "gravity"),      # short enough to read: refused with its key
    ("9" * 400, "gravity"),
])
def test_huge_integer_literals(tmp_path, capsys, literal, key):
    """Medium-1: integers over 4,300 digits, or hex/octal literals of any length, were an
    internal error (ValueError: Exceeds the limit ...) with exit 1."""
    p = _write(tmp_path, GOOD.replace("gravity: 9810", f"gravity: {literal}"))
    rc, out, err = run(capsys, p)
    assert_one_line(rc, err, p, *([key] if key else ["line 3"]))
    assert len(err) < 400, err


def test_huge_integer_from_python(tmp_path):
    """The same through scenario_from_dict: a huge int is a keyed error, not a ValueError."""
    from stable_transport.scenario import scenario_from_dict

    data = yaml.safe_load(GOOD)
    data["gravity"] = 16 ** 5000
    with pytest.raises(ScenarioError, match=r"gravity: is too large \(about 6021 digits\)"):
        scenario_from_dict(data, file="x.yaml")


@pytest.mark.parametrize("key", ["bad\nkey", "\x1b[2Jclear", "tab\tkey", "bell\x07"])
def test_keys_with_control_characters_are_quoted(tmp_path, capsys, key):
    """Low-1: a newline in a key gave a two-line error, an escape sequence reached the
    terminal. Keys are quoted (a Python literal) when they hold a non-printable character."""
    p = _write(tmp_path, GOOD + yaml.safe_dump({key: 1}))
    rc, out, err = run(capsys, p)
    assert_one_line(rc, err, p, repr(key))
    assert not any(not c.isprintable() for c in err.rstrip("\n")), repr(err)


def test_file_names_with_control_characters_are_quoted(tmp_path, capsys):
    p = _write(tmp_path, "- not a mapping\n", name="a\nb\x1b[2J.yaml")
    rc, out, err = run(capsys, p)
    assert rc == 2 and len(err.strip().splitlines()) == 1, err
    assert repr(str(p)) in err and "\x1b" not in err


def test_long_text_values_are_shortened_in_messages(tmp_path, capsys):
    p = _write(tmp_path, GOOD.replace("gravity: 9810", "gravity: " + "x" * 100_000))
    rc, out, err = run(capsys, p)
    assert_one_line(rc, err, p, "gravity", "100000 characters")
    assert len(err) < 300


# --- property: the loader's expanded size and depth agree with a brute-force expansion -----


def _expanded(value) -> tuple[int, int]:
    """Nodes and nesting depth of a constructed YAML value, aliases expanded (brute force)."""
    if isinstance(value, dict):
        parts = [_expanded(x) for kv in value.items() for x in kv]
    elif isinstance(value, list):
        parts = [_expanded(x) for x in value]
    else:
        return 1, 0
    return 1 + sum(p[0] for p in parts), 1 + max((p[1] for p in parts), default=0)


@st.composite
def alias_documents(draw):
    """A document of anchors a0..a{n-1}, each a list (or mapping) of scalars and aliases to
    earlier anchors, and a ``top`` that refers to some of them."""
    n = draw(st.integers(1, 6))
    lines = []
    for i in range(n):
        items = draw(st.lists(st.one_of(st.just("1"), st.integers(0, max(0, i - 1)).map(
            lambda j: f"*a{j}")) if i else st.just("1"), min_size=0, max_size=4))
        if draw(st.booleans()):
            body = "[" + ", ".join(items) + "]"
        else:
            body = "{" + ", ".join(f"k{j}: {x}" for j, x in enumerate(items)) + "}"
        lines.append(f"a{i}: &a{i} {body}")
    refs = draw(st.lists(st.integers(0, n - 1), min_size=1, max_size=4))
    lines.append("top: [" + ", ".join(f"*a{j}" for j in refs) + "]")
    return "\n".join(lines) + "\n"


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(doc=alias_documents(), size_limit=st.integers(1, 60), depth_limit=st.integers(1, 6))
def test_expanded_limits_match_brute_force(doc, size_limit, depth_limit):
    from stable_transport import scenario as sc

    data = yaml.safe_load(doc)
    size, depth = _expanded(data)
    old = limits.MAX_YAML_NODES, limits.MAX_YAML_DEPTH
    limits.MAX_YAML_NODES, limits.MAX_YAML_DEPTH = size_limit, depth_limit
    try:
        if depth > depth_limit and size <= size_limit:  # the event stream may refuse it first
            with pytest.raises(ScenarioError, match="MAX_YAML_DEPTH"):
                sc._parse_yaml(doc, "x.yaml")
        elif size > size_limit or depth > depth_limit:
            with pytest.raises(ScenarioError, match="MAX_YAML_(NODES|DEPTH)"):
                sc._parse_yaml(doc, "x.yaml")
        else:
            assert sc._parse_yaml(doc, "x.yaml") == data
    finally:
        limits.MAX_YAML_NODES, limits.MAX_YAML_DEPTH = old


@st.composite
def alias_bombs(draw):
    """Anchors a0..a{n-1}, each listing the previous one ``fan`` times (or a mapping of it),
    used at a random key of a good scenario: from harmless to a billion laughs."""
    n = draw(st.integers(1, 9))
    fan = draw(st.integers(1, 12))
    anchors = ["&a0 [" + ", ".join(["1"] * fan) + "]"]
    for i in range(1, n):
        if draw(st.booleans()):
            anchors.append(f"&a{i} [" + ", ".join([f"*a{i - 1}"] * fan) + "]")
        else:
            anchors.append(f"&a{i} {{" + ", ".join(f"k{j}: *a{i - 1}" for j in range(fan)) + "}")
    where = draw(st.sampled_from(["description", "sweep", "mass", "polygon", "gravity"]))
    return anchors, where, n - 1


@settings(max_examples=40, deadline=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(bomb=alias_bombs())
def test_alias_bombs_at_any_key_are_one_line(tmp_path, capsys, bomb):
    """Fuzz: whatever the bomb and wherever it is used, ``classify`` answers or refuses in one
    line (exit 2), never a traceback, never a hang."""
    anchors, where, last = bomb
    text = GOOD.replace("parts:\n", "parts:\n" + "".join(f"  - {a}\n" for a in anchors))
    if where == "description":
        text += f"description: *a{last}\n"
    elif where == "sweep":
        text += SWEEP.format(values=f"[0.1, *a{last}]")
    elif where == "mass":
        text = text.replace("mass: 1.0", f"mass: *a{last}")
    elif where == "polygon":
        text = text.replace("polygon: [[0, 0], [400, 0], [400, 100], [0, 100]]",
                            f"polygon: *a{last}")
    else:
        text = text.replace("gravity: 9810", f"gravity: *a{last}")
    p = _write(tmp_path, text)
    rc, out, err = run(capsys, p)
    assert rc == 2, (rc, out, err)  # the anchors sit in the parts list: never a valid part
    assert "Traceback" not in err and "internal error" not in err, err
    assert len(err.strip().splitlines()) == 1 and len(err) < 600, err
