"""The TOML reader's limits: size, nesting (measured without recursion), long values.

`protocol.config_file.value_nesting` scans the raw text for the nesting of
arrays and inline tables before the parser (which recurses once per level)
sees it. It is cross-checked against the parsed documents' own depth on
generated documents whose strings and comments are full of brackets,
quotes and escapes.
"""

import json
import math
import os
import sys
import tomllib

import pytest
from fuzz_missions import dumps
from hypothesis import given, settings
from hypothesis import strategies as st

from protocol.config_file import (
    InputError,
    TableReader,
    document_depth,
    read_toml,
    shown,
    value_nesting,
)


def _container_depth(value) -> int:
    """How deep arrays and tables nest in ``value`` (a scalar: 0)."""
    if isinstance(value, dict):
        return 1 + max((_container_depth(v) for v in value.values()), default=0)
    if isinstance(value, list):
        return 1 + max((_container_depth(v) for v in value), default=0)
    return 0


TRICKY = st.text(alphabet="[]{}\"'\\#=\n\tab\u00e9", max_size=12)
"""Strings full of what the scan must not count."""
SCALARS = st.one_of(
    TRICKY, st.integers(-10, 10), st.floats(allow_nan=True), st.booleans()
)
VALUES = st.recursive(
    SCALARS,
    lambda inner: st.one_of(
        st.lists(inner, max_size=3),
        st.dictionaries(st.sampled_from(["a", "b c", "[d]", "e.f"]), inner, max_size=3),
    ),
    max_leaves=12,
)


@settings(max_examples=20, deadline=None, derandomize=True, database=None)
@given(doc=st.dictionaries(st.sampled_from(["x", "y z", "w[0]"]), VALUES, max_size=3))
def test_value_nesting_equals_the_parsed_depth(doc):
    """On any document of inline values: the scan's depth is the parser's."""
    text = dumps(doc)
    assert tomllib.loads(text) == doc or any(
        isinstance(v, float) and math.isnan(v) for v in _leaves(doc)
    )
    depth, where = value_nesting(text)
    assert depth == max((_container_depth(v) for v in doc.values()), default=0)
    assert bool(where) == (depth > 0)


def _leaves(value):
    if isinstance(value, dict):
        for v in value.values():
            yield from _leaves(v)
    elif isinstance(value, list):
        for v in value:
            yield from _leaves(v)
    else:
        yield value


@pytest.mark.parametrize(
    ("text", "depth"),
    [
        ('a = "[[[["\n', 0),
        ("a = '[[{{'  # [[[ \n", 0),
        ('a = """\n[[[\n"""\nb = [1]\n', 1),
        ("a = '''\n{{{ ''' \nb = [[2]]\n", 2),
        ('a = "\\"[["\nb = [[[3]]]\n', 3),
        ('a = """x\\"""[[""" \n', 0),
        ("[table]\nb = [ # a comment ]]]]\n  1 ]\n", 1),
        ("[[tables]]\nb = 1\n[[tables]]\nc = [{d = [1]}]\n", 3),
        ('a = """ends with quotes"""""\nb = [[1]]\n', 2),
    ],
)
def test_value_nesting_of_tricky_text(text, depth):
    tomllib.loads(text)  # valid TOML
    assert value_nesting(text)[0] == depth


def test_value_nesting_names_the_key_and_line():
    text = "[a]\nx = 1\n\n[[b]]\n[[b]]\ny = [[[1]]]\n"
    assert value_nesting(text) == (3, "[[b]][1].y (line 6)")


def test_a_deep_file_is_refused_before_the_parser_recurses(tmp_path):
    """50 000 nested arrays: an error, no RecursionError, however deep."""
    path = tmp_path / "deep.toml"
    depth = 50_000
    path.write_text("x = " + "[" * depth + "]" * depth + "\n")
    assert depth > sys.getrecursionlimit()
    with pytest.raises(InputError) as info:
        read_toml(path, max_bytes=4 << 20)
    assert info.value.key == "x (line 1)"
    assert "50000 deep" in str(info.value) and "at most 16 levels" in str(info.value)


def test_nesting_at_the_limit_is_read(tmp_path):
    path = tmp_path / "ok.toml"
    path.write_text("x = " + "[" * 16 + "]" * 16 + "\n")
    assert _container_depth(read_toml(path)["x"]) == 16
    path.write_text("x = " + "[" * 17 + "]" * 17 + "\n")
    with pytest.raises(InputError, match="nested 17 deep"):
        read_toml(path)


def test_document_depth_counts_tables_and_dotted_keys_without_recursion():
    doc = tomllib.loads("[a.b.c]\nd.e = [[1]]\n")
    assert document_depth(doc, 16) == (6, "")
    assert document_depth(doc, 4) == (6, "a.b.c.d.e")
    deep: dict = {}
    node = deep
    for _ in range(5_000):  # deeper than the interpreter could recurse
        node["k"] = {}
        node = node["k"]
    depth, where = document_depth(deep, 16)
    assert depth == 5_000 and where == ".".join(["k"] * 17)


def test_size_limit_reads_at_most_one_byte_more(tmp_path):
    path = tmp_path / "big.toml"
    path.write_text("a = 1\n" + "#" * 94)
    assert len(path.read_bytes()) == 100
    assert read_toml(path, max_bytes=100) == {"a": 1}
    with pytest.raises(InputError) as info:
        read_toml(path, max_bytes=99)
    assert info.value.key == "(file)" and "more than 99 bytes" in str(info.value)


def test_an_endless_device_is_refused_not_read_forever():
    with pytest.raises(InputError, match="more than 1048576 bytes"):
        read_toml("/dev/zero")


def test_a_pipe_nobody_writes_to_reads_as_empty_instead_of_blocking(tmp_path):
    fifo = tmp_path / "m.toml"
    os.mkfifo(fifo)
    assert read_toml(fifo) == {}  # a mission reader then asks for its sections


def test_a_directory_is_an_unreadable_file(tmp_path):
    with pytest.raises(InputError) as info:
        read_toml(tmp_path)
    assert info.value.key == "(file)" and "a readable file" in str(info.value)


def test_long_values_are_shortened_in_messages():
    assert shown([1, 2]) == "[1, 2]"
    text = shown(list(range(10_000)))
    assert len(text) < 200 and "(10000 items, 58890 characters)" in text
    assert shown("x" * 500).endswith("(502 characters)")
    err = InputError("k", "y" * 10_000, "short")
    assert len(str(err)) < 250 and str(err).endswith("expected short")


def test_tables_count_is_checked_before_the_tables():
    reader = TableReader({"t": [{"a": 1}] * 5})
    assert len(reader.tables("t", max_count=5)) == 5
    with pytest.raises(InputError) as info:
        reader.tables("t", max_count=4, why="(docs/x.md)")
    assert str(info.value).endswith("at most 4 tables (it has 5) (docs/x.md)")
    assert json.dumps(info.value.key) == '"[[t]]"'
