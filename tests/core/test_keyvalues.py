"""The KeyValues reader: tokens, comments, encodings, conditionals, errors with line/column."""

from __future__ import annotations

import pytest

from source_phong_addon.core.keyvalues import VMTSyntaxError, decode, parse


def leaves(node):
    return [(c.key, c.value, c.condition) for c in node.children if not c.is_block]


def test_quoted_unquoted_and_positions():
    doc = parse('VertexLitGeneric\n{\n\t"$basetexture" "a b"\n  $phong 1\n}\n', "m.vmt")
    root = doc.roots[0]
    assert root.key == "VertexLitGeneric"
    assert leaves(root) == [("$basetexture", "a b", None), ("$phong", "1", None)]
    assert (root.children[0].line, root.children[0].column) == (3, 2)
    assert (root.children[1].line, root.children[1].column) == (4, 3)
    assert doc.diagnostics == []


def test_comments_line_and_block_and_crlf():
    text = 'A // c\r\n{\r\n/* x\r\n y */ $a 1 // t\r\n$b "2"\r\n}\r\n'
    doc = parse(text, "c.vmt")
    assert leaves(doc.roots[0]) == [("$a", "1", None), ("$b", "2", None)]
    assert doc.roots[0].children[1].line == 5


def test_double_slash_inside_a_bare_token_is_kept():
    doc = parse("A\n{\n$basetexture models//x\n}", "p.vmt")
    assert doc.roots[0].children[0].value == "models//x"


def test_utf8_bom_and_utf16():
    doc = parse(decode(b'\xef\xbb\xbf"A"\n{\n"$a" "1"\n}\n'), "bom.vmt")
    assert doc.roots[0].key == "A"
    assert leaves(doc.roots[0]) == [("$a", "1", None)]
    doc16 = parse(decode(b"\xff\xfe" + "A { $a 1 }".encode("utf-16-le")), "u16.vmt")
    assert leaves(doc16.roots[0]) == [("$a", "1", None)]


def test_nul_ends_the_text():
    doc = parse(decode(b"A { $a 1 }\x00 garbage {{{"), "x.vmt")
    assert [(r.key, [(c.key, c.value) for c in r.children]) for r in doc.roots] == [("A", [("$a", "1")])]
    assert not doc.diagnostics


def test_several_keys_on_one_line_and_brace_on_the_name_line():
    doc = parse("A { $a 1 $b 2 Proxies { Sine { resultVar $x } } }", "one.vmt")
    root = doc.roots[0]
    assert [c.key for c in root.children] == ["$a", "$b", "Proxies"]
    assert root.find("proxies").find("sine").children[0].value == "$x"


def test_backslashes_are_literal_in_quotes():
    doc = parse('A\n{\n"$basetexture" "models\\x\\y"\n}', "b.vmt")
    assert doc.roots[0].children[0].value == "models\\x\\y"


def test_value_and_block_suffix_conditionals_are_kept():
    doc = parse('A\n{\n"$a" "1" [$X360]\n"$a" "2" [!$X360]\nProxies [$WIN32]\n{\n}\n}', "c.vmt")
    root = doc.roots[0]
    assert leaves(root) == [("$a", "1", "[$X360]"), ("$a", "2", "[!$X360]")]
    assert root.children[2].condition == "[$WIN32]" and root.children[2].is_block


def test_unquoted_brackets_split_at_whitespace_like_the_engine():
    # ReadToken stops at whitespace: "[1" is a value, "1" a key with value "1]"
    doc = parse("A\n{\n$color [1 1 1]\n}", "v.vmt")
    assert leaves(doc.roots[0]) == [("$color", "[1", None), ("1", "1]", None)]


def test_directives():
    doc = parse('#base "base.vmt"\n#include "inc.vmt"\nA\n{\n}\n', "d.vmt")
    assert [(k, p) for k, p, _, _ in doc.directives] == [("#base", "base.vmt"), ("#include", "inc.vmt")]
    assert doc.roots[0].key == "A"


@pytest.mark.parametrize(
    ("text", "line", "col", "expected"),
    [
        ('A\n{\n  $a "1\n', 3, 6, "a closing '\"'"),
        ("A\n{\n $a 1\n", 3, 6, "'}' to close 'A' opened at 2:1"),
        ("A\n{\n $a }\n", 3, 5, "a value or '{' after key '$a'"),
        ("A $a 1", 1, 3, "'{' after 'A'"),
        ("A\n{\n $a [$X360] 1\n}", 3, 13, "a value right after key '$a'"),
        ("A\n{\n /* open\n}", 3, 2, "'*/'"),
    ],
)
def test_errors_name_file_line_column_and_what_was_expected(text, line, col, expected):
    doc = parse(text, "bad.vmt")
    assert doc.diagnostics, "a diagnostic was expected"
    err = doc.diagnostics[0]
    assert (err.line, err.column) == (line, col)
    assert err.expected.startswith(expected)
    assert str(err).startswith(f"bad.vmt:{line}:{col}: expected {expected}")
    with pytest.raises(VMTSyntaxError):
        parse(text, "bad.vmt", strict=True)


def test_anonymous_block_is_read_as_the_engine_does():
    # l12gmetal.vmt: '{' where a proxy name belongs; the engine makes a key named "{" and goes on
    text = 'A\n{\n$a 1\nProxies\n{\n{\n"TextureVar" "$basetexture"\n}\n"Equals"\n{\n}\n}\n$b 2\n}\n'
    doc = parse(text, "l12.vmt")
    root = doc.roots[0]
    assert [d.expected for d in doc.diagnostics][:1] == ["a key name"]
    assert root.find("$a").value == "1"
    assert root.find("proxies").children[0].key == "{"


def test_deep_nesting_is_refused_not_recursed():
    with pytest.raises(VMTSyntaxError, match="nested blocks"):
        parse("A {" + " b {" * 200 + " }" * 201, "deep.vmt")


def test_agrees_with_srctools_on_the_corpus(any_corpus):
    """Differential check: where srctools parses a corpus file, the trees agree key for key."""
    from srctools.keyvalues import Keyvalues

    def flat(kv):
        out = []
        for c in kv:
            if c.has_children():
                out.append((c.real_name.lower(), flat(c)))
            else:
                out.append((c.real_name.lower(), c.value))
        return out

    def flat_ours(node):
        return [(c.key.lower(), flat_ours(c) if c.is_block else c.value) for c in node.children]

    compared = 0
    for path in sorted(any_corpus.rglob("*.vmt")):
        text = decode(path.read_bytes())
        try:
            theirs = Keyvalues.parse(text, str(path), allow_escapes=False)
        except Exception:  # broad on purpose: srctools refuses some files with its own error types
            continue
        ours = parse(text, str(path))
        assert [(r.key.lower(), flat_ours(r)) for r in ours.roots] == [
            (r.real_name.lower(), flat(r)) for r in theirs
        ], path
        compared += 1
    # srctools parses all but 5 of the full corpus's 135 files, and all 97 of the shipped subset
    assert compared >= min(130, len(list(any_corpus.rglob("*.vmt"))))
