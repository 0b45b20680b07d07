"""Hostile VMTs, generated here (no big files in the repository): each kind ends as a
``VMTSyntaxError`` / ``SourcePhongError`` naming file:line:col and what was expected, or as a
best-effort material whose warnings name file:line; never a traceback, never unbounded cost.

The subprocess cases measure the child's peak RSS (``getrusage(RUSAGE_CHILDREN)`` in a fresh
parent, so earlier children do not count) against the budget: 20 bytes per input byte above
the interpreter's own footprint (an ``inspect`` of a one-line VMT), plus 16 MiB for allocator
arenas the interpreter keeps once touched.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from source_phong_addon.core import keyvalues, proxies, vmt
from source_phong_addon.core.errors import SourcePhongError
from source_phong_addon.core.keyvalues import MAX_DIAGNOSTICS, MAX_KEYS, MAX_TOKENS, VMTSyntaxError, decode, parse
from source_phong_addon.core.resolve import resolve
from source_phong_addon.core.vmt import read_vmt

REPO = Path(__file__).resolve().parents[2]
PATH = "materials/hostile.vmt"


def _rand(n: int, seed: int = 0) -> bytes:
    return np.random.default_rng(seed).integers(0, 256, n, np.uint8).tobytes()


def _proxy(index: str) -> bytes:
    return (b'VertexLitGeneric\n{\n "$color2" "[1 1 1]"\n Proxies\n {\n  Sine\n  {\n'
            b'   resultVar "$color2[' + index.encode() + b']"\n   sinePeriod 1\n  }\n }\n}\n')


# kind -> (bytes, expected): ("error", line, text) the file is refused there; ("warn", line, text)
# a warning names that line; ("ok", None, None) it reads cleanly.
KINDS: dict[str, tuple[bytes, tuple]] = {
    "empty": (b"", ("error", 1, "a shader name")),
    "whitespace_only": (b" \n\t\n  \n", ("error", 1, "a shader name")),
    "comment_only": (b"// nothing\n/* here */\n", ("error", 1, "a shader name")),
    "shader_without_block": (b"VertexLitGeneric\n", ("warn", 1, "'{' after 'VertexLitGeneric'")),
    "block_without_shader": (b"{\n$basetexture x\n}\n", ("warn", 1, "")),
    "unclosed_block": (b"VertexLitGeneric\n{\n$phong 1\n", ("warn", 3, "'}' to close 'VertexLitGeneric'")),
    "extra_close": (b"VertexLitGeneric\n{\n}\n}\n", ("warn", 4, "'{' after '}'")),
    "unterminated_key_quote": (b'VertexLitGeneric\n{\n"$phong 1\n}\n', ("warn", 3, "closing '\"'")),
    "unterminated_value_quote": (b'VertexLitGeneric\n{\n$phong "1\n}\n', ("warn", 3, "closing '\"'")),
    "unterminated_comment": (b"VertexLitGeneric\n{\n/* open\n$phong 1\n}\n", ("warn", 3, "'*/'")),
    "close_as_value": (b"VertexLitGeneric\n{\n$phong\n}\n", ("warn", 4, "a value or '{' after key '$phong'")),
    "empty_key": (b'VertexLitGeneric\n{\n"" 1\n}\n', ("warn", 3, "a key name")),
    "key_at_eof": (b"VertexLitGeneric\n{\n$phong", ("warn", 3, "a value or '{'")),
    "conditional_before_value": (b"VertexLitGeneric\n{\n$a [$X360] 1\n}\n", ("warn", 3, "a value right after")),
    "open_brace_as_key": (b"VertexLitGeneric\n{\n{ 1\n}\n", ("warn", 3, "a key name")),
    "too_deep": (b"A {\n" + b"b {\n" * 70 + b"}\n" * 71, ("error", 65, "at most 64 nested blocks")),
    "long_token": (b"VertexLitGeneric\n{\n$a " + b"x" * 5000 + b"\n}\n", ("warn", 3, "at most 4095 characters")),
    "random_300": (_rand(300), ("error", None, "binary data")),
    "random_300_seed2": (_rand(300, 2), ("error", None, "binary data")),
    "random_4k": (_rand(4096, 3), ("error", None, "binary data")),
    "png_header": (b"\x89PNG\r\n\x1a\n" + _rand(200, 4), ("error", None, "binary data")),
    "vtf_as_vmt": (b"VTF\x00\x07\x00\x00\x00" + bytes(80), ("error", 1, "binary")),
    "control_chars": (b"VertexLitGeneric\x01\x02\x03\x04 {}", ("error", 1, "binary data")),
    "nul_then_garbage": (b"VertexLitGeneric { $phong 1 }\x00" + _rand(100, 5), ("error", 1, "binary data")),
    "nul_padding": (b"VertexLitGeneric { $phong 1 }" + b"\x00" * 5000, ("ok", None, None)),
    "utf16_bom": (b"\xff\xfe" + "VertexLitGeneric { $phong 1 }".encode("utf-16-le"), ("ok", None, None)),
    "utf16_no_bom": ("VertexLitGeneric { $phong 1 }".encode("utf-16-le"), ("error", 1, "binary data")),
    "latin1_comment": (b"VertexLitGeneric\n{\n// caf\xe9 cr\xe8me\n$phong 1\n}\n", ("ok", None, None)),
    "cr_only_error_line_4": (b"VertexLitGeneric\r{\r$phong 1\r$bad\r}\r", ("warn", 5, "after key '$bad'")),
    "crlf_error_line_4": (b"VertexLitGeneric\r\n{\r\n$phong 1\r\n$bad\r\n}\r\n", ("warn", 5, "after key '$bad'")),
    "mixed_line_ends": (b"VertexLitGeneric\r{\n$phong 1\r\n$bad\r}\n", ("warn", 5, "after key '$bad'")),
    "blank_lines_50k": (b"VertexLitGeneric\n{\n" + b"\n" * 50_000 + b"$bad\n}\n", ("warn", 50_004, "$bad")),
    "include_without_name": (b"VertexLitGeneric { }\n#include", ("warn", 2, "a file name after #include")),
    "base_missing": (b'#base "nothere.vmt"\nVertexLitGeneric { }\n', ("error", 1, "no such file")),
    "patch_without_include": (b"patch\n{\ninsert { $phong 1 }\n}\n", ("error", 1, "an 'include' key")),
    "patch_missing_target": (b'patch\n{\ninclude "materials/x.vmt"\n}\n', ("error", 3, "no such file")),
    "patch_escape": (b'patch\n{\ninclude "../../etc/passwd"\n}\n', ("error", 3, "inside the search roots")),
    "only_rejected_condition": (b"VertexLitGeneric [$X360]\n{\n}\n", ("error", 1, "only rejected")),
    "vector_not_number": (b'VertexLitGeneric\n{\n$color2 "[1 x 2]"\n}\n', ("warn", 3, "not a number")),
    "vector_unterminated": (b'VertexLitGeneric\n{\n$color2 "[1 2 3"\n}\n', ("warn", 3, "no ']'")),
    "number_infinite": (b"VertexLitGeneric\n{\n$phongboost 1e999\n}\n", ("warn", 3, "beyond float range")),
    "vector_infinite": (b'VertexLitGeneric\n{\n$color2 "[1e999 0 0]"\n}\n', ("warn", 3, "beyond float range")),
    "unknown_skip_condition": (b"VertexLitGeneric\n{\nfoo?$phong 1\n}\n", ("warn", 3, "unrecognised conditional")),
    "duplicate_keys_10k": (b"VertexLitGeneric\n{\n" + b"$phong 1\n" * 10_000 + b"}\n",
                           ("warn", 4, "more warning(s) not listed")),
    "braces_200k": (b"{}" * 200_000, ("error", 1, f"at most {MAX_KEYS} keys")),
    "keys_over_limit": (b"A {\n" + b"k v\n" * (MAX_KEYS + 1) + b"}\n", ("error", MAX_KEYS + 1, "keys in one file")),
    "tokens_over_limit": (b"#base x\n" * (MAX_TOKENS // 2 + 1) + b"A { }", ("error", MAX_TOKENS // 2 + 1, "tokens")),
    "errors_over_limit": (b"A {\n" + b"}\n" * (4 * MAX_DIAGNOSTICS), ("warn", 1, "more problem(s) not listed")),
    "long_line_columns": (b"VertexLitGeneric { " + b"$k v " * 20_000 + b"$bad }", ("warn", 1, "after key '$bad'")),
    "includes_100k": (b"#include x\n" * 100_000 + b"VertexLitGeneric { }", ("warn", 9, "more #include directives")),
    "bases_over_limit": (b'#base "b.vmt"\n' * 20 + b"VertexLitGeneric { }", ("error", 17, "at most 16 #base files")),
    "proxy_index_1e8": (_proxy("100000000"), ("proxy", 6, "[100000000]: component index outside 0..3")),
    "proxy_index_2_31": (_proxy("2147483648"), ("proxy", 6, "[2147483648]: component index outside 0..3")),
    "proxy_index_huge": (_proxy("9" * 40), ("proxy", 6, "component index outside 0..3")),
    "proxy_index_negative": (_proxy("-1"), ("proxy", 6, "[-1]: component index outside 0..3")),
    "proxy_index_4": (_proxy("4"), ("proxy", 6, "[4]: component index outside 0..3")),
    "proxy_index_ok": (_proxy("2"), ("ok", None, None)),
}


def test_the_suite_is_big_enough():
    assert len([k for k, (_, e) in KINDS.items() if e[0] != "ok"]) >= 40


def _where(text: str) -> tuple[int, int] | None:
    """(line, column) from 'materials/hostile.vmt:L[:C]: ...'."""
    if not text.startswith(PATH + ":"):
        return None
    rest = text[len(PATH) + 1 :].split(":")
    if not rest[0].isdigit():
        return None
    return int(rest[0]), int(rest[1]) if rest[1].strip().isdigit() else 0


@pytest.mark.parametrize("kind", sorted(KINDS))
def test_hostile_vmt(kind):
    data, (outcome, line, text) = KINDS[kind]
    try:
        mat = read_vmt(PATH, data=data)
    except SourcePhongError as exc:
        assert outcome == "error", f"refused: {exc}"
        assert text in str(exc)
        where = _where(str(exc))
        assert where is not None and (line is None or where[0] == line), str(exc)  # None: wherever it starts
        return
    assert outcome != "error", f"accepted, expected an error at line {line}"
    assert len(mat.warnings) <= vmt.MAX_WARNINGS + 1 + MAX_DIAGNOSTICS + 1
    if outcome == "warn":
        hits = [w for w in mat.warnings if text in w]
        assert hits, mat.warnings[:5]
        if line is not None and text:
            located = [_where(w.removeprefix("syntax: ")) for w in hits]
            assert "not listed" in text or any(loc is not None and loc[0] == line for loc in located), hits
    source = resolve(mat)
    if outcome == "proxy":
        with pytest.raises(SourcePhongError) as err:
            proxies.translate(source, 24.0)
        assert str(err.value).startswith(f"{PATH}:{line}: ") and text in str(err.value)
    elif outcome == "ok":
        proxies.translate(source, 24.0)


@pytest.mark.parametrize("ending", ["\n", "\r\n", "\r"])
def test_line_and_column_with_every_line_end(ending):
    text = ending.join(["A", "{", "  $a 1", "  /* c", "  */ $b", "}", ""])
    doc = parse(text, "x.vmt")
    assert [(n.key, n.line, n.column) for n in doc.roots[0].children] == [("$a", 3, 3)]
    (diag,) = doc.diagnostics
    assert (diag.line, diag.column) == (6, 1) and "after key '$b'" in str(diag)


def test_line_numbers_do_not_cost_an_object_per_line():
    """A file of newlines: the reader keeps no per-line table (tracemalloc sees the peak)."""
    import tracemalloc

    text = "A\n{\n" + "\n" * 2_000_000 + "$bad\n}\n"
    tracemalloc.start()
    doc = parse(text, "x.vmt")
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    assert doc.diagnostics[0].line == 2_000_004
    assert peak < len(text) // 4  # a list of int offsets alone would be 28+8 bytes a line


def test_problems_are_capped_with_one_summary():
    doc = parse("A {\n" + "}\n" * 10_000, "x.vmt")
    assert len(doc.diagnostics) == MAX_DIAGNOSTICS + 1
    # the first '}' closes A; then each root takes two: a name '}' and a '}' where '{' belongs
    errors = (10_000 - 1) // 2 + 1
    assert str(doc.diagnostics[-1]) == (
        f"x.vmt: {errors - MAX_DIAGNOSTICS} more problem(s) not listed (at most {MAX_DIAGNOSTICS} per file)"
    )


def test_file_size_cap(monkeypatch):
    monkeypatch.setattr(vmt, "MAX_FILE_BYTES", 100)
    with pytest.raises(VMTSyntaxError, match=r"hostile.vmt:1:1: expected a file of at most 0 MiB"):
        read_vmt(PATH, data=b"A { }" + b" " * 100)


def test_decode_is_not_a_refusal_of_legitimate_bytes():
    """A UTF-8 VMT with a few accented letters and a trailing NUL pad is text."""
    data = "VertexLitGeneric { $basetexture \"é/à\" }".encode() + b"\x00" * 64
    assert parse(decode(data), "x.vmt").roots[0].children[0].value == "é/à"


def test_budgets_are_documented_constants():
    assert keyvalues.MAX_TOKENS >= 10 * keyvalues.MAX_KEYS // 2  # tokens are not the first cap for key pairs
    assert vmt.MAX_WARNINGS == MAX_DIAGNOSTICS


# --- the CLI on hostile input: exit status, message, the child's peak memory --------------------


MEASURE = """
import resource, subprocess, sys
r = subprocess.run(sys.argv[1:], capture_output=True, text=True)
sys.stdout.write(r.stdout)
sys.stderr.write(r.stderr)
print("PEAK_KB", resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss, r.returncode, file=sys.stderr)
"""


def measured(args: list[str]) -> tuple[int, str, str, int]:
    """Run ``python -m source_phong_addon ARGS`` under a fresh parent: (rc, stdout, stderr, peak bytes)."""
    run = subprocess.run([sys.executable, "-c", MEASURE, sys.executable, "-m", "source_phong_addon", *args],
                         capture_output=True, text=True, cwd=REPO, timeout=300,
                         env={**os.environ, "PYTHONPATH": str(REPO)})
    last = [ln for ln in run.stderr.splitlines() if ln.startswith("PEAK_KB")][-1].split()
    return int(last[2]), run.stdout, run.stderr.rsplit("PEAK_KB", 1)[0], int(last[1]) * 1024


@pytest.fixture(scope="module")
def baseline_peak(tmp_path_factory) -> int:
    p = tmp_path_factory.mktemp("base") / "materials" / "one.vmt"
    p.parent.mkdir()
    p.write_bytes(b"VertexLitGeneric { $phong 1 }")
    rc, _, _, peak = measured(["inspect", str(p), "--json"])
    assert rc == 0
    return peak


GROWTH = {
    "braces": lambda n: b"{}" * (n // 2),
    "blank_lines": lambda n: b"VertexLitGeneric\n{\n" + b"\n" * n + b"$phong 1\n}\n",
    "duplicate_keys": lambda n: b"VertexLitGeneric\n{\n" + b"$phong 1\n" * (n // 9) + b"}\n",
    "comment": lambda n: b"VertexLitGeneric\n{\n// " + b"x" * n + b"\n}\n",
}


def _growth_case(tmp_path, baseline_peak, case: str, size: int) -> None:
    path = tmp_path / "materials" / f"{case}.vmt"
    path.parent.mkdir(exist_ok=True)
    path.write_bytes(GROWTH[case](size))
    rc, out, err, peak = measured(["inspect", str(path), "--json"])
    assert "Traceback" not in err
    assert rc in (0, 1)
    payload = json.loads(out)  # strict JSON either way
    if rc == 1:
        assert payload["error"].startswith(f"{path}:") and "the limit" in payload["error"]
    else:
        assert len(payload["warnings"]) <= vmt.MAX_WARNINGS + MAX_DIAGNOSTICS + 2
    assert peak - baseline_peak <= 20 * path.stat().st_size + (16 << 20), (peak, baseline_peak)


@pytest.mark.parametrize("case", sorted(GROWTH))
def test_growth_5mb_is_bounded(tmp_path, baseline_peak, case):
    _growth_case(tmp_path, baseline_peak, case, 5 << 20)


@pytest.mark.slow
@pytest.mark.parametrize("case", sorted(GROWTH))
def test_growth_50mb_is_bounded(tmp_path, baseline_peak, case):
    _growth_case(tmp_path, baseline_peak, case, 50 << 20)


def test_legacy_code_page_comments_are_text():
    """CP1251 / GBK comments decode to U+FFFD byte by byte: still a text file."""
    comment = "// текстура для модели персонажа, не трогать\n".encode("cp1251")
    data = comment * 3 + b'VertexLitGeneric\n{\n "$basetexture" "models/x"\n}\n'
    assert parse(decode(data), "x.vmt").roots[0].key == "VertexLitGeneric"
    chinese = "// 角色模型的材质\n".encode("gbk") * 5 + b"VertexLitGeneric { $phong 1 }"
    assert parse(decode(chinese), "x.vmt").roots[0].key == "VertexLitGeneric"


@pytest.mark.parametrize("seed", range(20))
def test_random_bytes_are_always_refused(seed):
    for n in (64, 300, 5000):
        with pytest.raises(VMTSyntaxError, match="binary data"):
            parse(decode(_rand(n, 100 + seed)), "x.vmt")
