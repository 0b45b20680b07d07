"""Bounded fuzzing of the KeyValues reader and VMT evaluation: no crash, no hang, only clear errors.

CI runs a short bounded search. A longer run:
    SOURCE_PHONG_FUZZ_EXAMPLES=20000 .venv-5.0/bin/python -m pytest tests/core/test_fuzz_vmt.py -m slow -q
"""

from __future__ import annotations

import os

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from source_phong_addon.core.keyvalues import VMTSyntaxError, decode, parse
from source_phong_addon.core.resolve import resolve
from source_phong_addon.core.vmt import read_vmt

FEW = settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
MANY = settings(
    max_examples=int(os.environ.get("SOURCE_PHONG_FUZZ_EXAMPLES", "3000")),
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow],
)

# pieces that exercise every branch of the reader
PIECES = st.sampled_from(
    [
        '"',
        "{",
        "}",
        "[",
        "]",
        "[$X360]",
        "[!$WIN32]",
        "//",
        "/*",
        "*/",
        "\n",
        "\r\n",
        " ",
        "\t",
        "\\",
        "$phong",
        "$bumpmap",
        "1",
        "0.9",
        "[1 2 3]",
        "{255 0 0}",
        "[.5 x]",
        "hdr?",
        "!srgb?",
        "%k",
        "#base",
        "#include",
        "patch",
        "include",
        "insert",
        "replace",
        ">=dx90",
        "Proxies",
        "VertexLitGeneric",
        "\x00",
        "\ufeff",
        "é",
        "?",
    ]
)
TEXT = st.lists(st.one_of(PIECES, st.text(max_size=6)), max_size=60).map("".join)


def _check(text: str) -> None:
    try:
        doc = parse(text, "fuzz.vmt")
    except VMTSyntaxError as exc:
        assert str(exc).startswith("fuzz.vmt:")
        return
    for d in doc.diagnostics:
        assert str(d).startswith("fuzz.vmt:") and d.line >= 1 and d.column >= 1
    try:
        m = read_vmt("fuzz.vmt", data=text.encode("utf-8", "surrogatepass"))
    except VMTSyntaxError as exc:  # includes VMTIncludeError
        assert str(exc).split(":", 1)[0] in ("fuzz.vmt", "materials")
        return
    resolve(m)


@FEW
@given(TEXT)
def test_reader_and_resolver_never_crash(text):
    _check(text)


@FEW
@given(st.binary(max_size=300))
def test_arbitrary_bytes(data):
    _check(decode(data))


def _work(text: str) -> int:
    """The calls (Python and C) that checking ``text`` makes: a measure of work that, unlike a
    clock, is the same on every machine."""
    import sys

    calls = [0]

    def count(frame, event, arg):
        calls[0] += 1

    sys.setprofile(count)
    try:
        _check(text)
    finally:
        sys.setprofile(None)
    return calls[0]


@pytest.mark.parametrize(
    "make",
    [
        lambda k: '"' * k,
        lambda k: "{" * k,
        lambda k: "A {" + " $a 1" * (k // 2) + " }",
        lambda k: "/*" * k,
        lambda k: "x" * (4 * k),
        lambda k: "A { " + "B { " * 63 + "}" * 64,  # the deepest nesting allowed, any size
    ],
    ids=["quotes", "braces", "many-keys", "comments", "one-token", "deep"],
)
def test_pathological_inputs_stay_linear(make):
    """Work grows linearly with the size of a pathological input: doubling it at most doubles
    the calls (plus a constant), where a per-character rescan would quadruple them."""
    small, large = _work(make(10_000)), _work(make(20_000))
    assert large <= 2.1 * small + 1000, (small, large)


@pytest.mark.slow
@MANY
@given(TEXT)
def test_reader_long_run(text):
    _check(text)
