"""KeyValues text as the engine's ``KeyValues::LoadFromBuffer`` reads it, with line and column.

Why not srctools' ``Keyvalues.parse`` (checked with srctools 2.7): it reports lines but no
columns; it refuses input the engine accepts (``/* */`` comments, several keys on one line, a
``#include`` directive, the anonymous ``{`` block of ``l12gmetal.vmt``) with an exception instead
of the engine's best effort; it replaces an earlier key by a flagged duplicate (the engine keeps
both, and the material system then takes the *first*); and it reads an unquoted ``[...]`` as a
flag where the engine splits it at whitespace. The reader below is small (one regular
expression and the engine's two loops) and follows ``tier1/KeyValues.cpp`` (SDK 2013 [MP]):

- ``ReadToken``: whitespace and ``//`` comments are skipped; ``"..."`` is a quoted token (no
  escape sequences: VMTs are loaded without them, so ``\\`` stays literal); ``{`` and ``}`` are
  one-character tokens; anything else runs to whitespace, ``"``, ``{`` or ``}``. An unquoted token
  holding ``[`` then ``]`` is a *conditional* (``[$X360]``). Tokens longer than 4095 characters are
  cut (the engine's buffer). ``/* */`` comments are accepted too (other VMT tools write
  them, and refusing them would lose the whole material), though the 2013 reader does not know them.
- ``RecursiveLoadFromBuffer``: ``name value [cond]`` or ``name [cond] { ... }``; errors end the
  current block, as in the engine: end of file, an empty key name, ``}`` where a value belongs,
  a conditional between key and value.
- ``LoadFromBuffer``: root keys ``name [cond] { ... }``, ``#include`` / ``#base`` directives.
- A UTF-8 BOM is dropped; a UTF-16 LE BOM decodes the file as UTF-16 (as the engine does);
  the text ends at a NUL byte (the engine's buffer is NUL-terminated).
- Not in the engine: data that is not text (mostly control bytes or undecodable, e.g. a VTF or
  random bytes) is refused; LF, CRLF and CR alone all end a line; and the budgets below
  (``MAX_TOKENS``, ``MAX_KEYS``, ``MAX_DIAGNOSTICS``) bound time and memory per file.

Conditions are *kept* on the nodes, not evaluated here: ``vmt.evaluate_conditional`` does that
for a profile. Every problem becomes a ``VMTSyntaxError`` in ``KVDocument.diagnostics`` (the
engine prints a warning and goes on); ``parse(..., strict=True)`` raises the first one instead.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field

from .errors import SourcePhongError

__all__ = ["MAX_DIAGNOSTICS", "MAX_KEYS", "MAX_TOKENS", "KVDocument", "KVNode", "VMTSyntaxError", "decode", "parse"]

TOKEN_LIMIT = 4095  # KEYVALUES_TOKEN_SIZE - 1
MAX_DEPTH = 64  # deeper nesting is refused outright (no VMT needs more than ~4)
# Budgets per file. Real materials hold tens of keys and hundreds of tokens; the limits are far
# above that and keep time and memory linear in, and bounded by, the file (a megabyte of ``{}``
# pairs or of duplicate keys is refused in well under a second instead of costing gigabytes).
MAX_TOKENS = 1 << 18  # tokens read before the file is refused
MAX_KEYS = 1 << 15  # keys and blocks (every level together) before the file is refused
MAX_DIAGNOSTICS = 100  # problems listed per file; the rest are counted in one summary line
_BINARY_SAMPLE = 4096  # characters looked at to tell text from binary data
_CONTROL = re.compile("[\x00-\x08\x0e-\x1f\x7f]")  # not whitespace, never in a text file

_TOKEN = re.compile(
    r"""
      (?P<ws>\s+)
    | (?P<lc>//[^\n]*)
    | (?P<bc>/\*.*?(?:\*/|\Z))
    | (?P<q>"[^"]*"?)
    | (?P<br>[{}])
    | (?P<bare>[^\s"{}]+)
    """,
    re.S | re.X,
)

_OPEN, _CLOSE, _STR = 1, 2, 3


class VMTSyntaxError(SourcePhongError):
    """A malformed VMT: ``file:line:col: expected ...``."""

    def __init__(self, path: str, line: int, column: int, expected: str, found: str | None = None):
        self.expected = expected
        self.found = found
        msg = f"expected {expected}"
        if found is not None:
            msg += f", found {found}"
        super().__init__(msg, path, line, column)


@dataclass(slots=True)
class KVNode:
    """One key: a leaf (``value`` is a str) or a block (``value`` is a list of KVNode)."""

    key: str
    value: str | list[KVNode]
    line: int
    column: int
    file: str = ""
    condition: str | None = None  # "[$X360]"-style conditional on the key, kept for evaluation
    origin: str = ""  # e.g. "patch insert" when a patch put it there

    @property
    def is_block(self) -> bool:
        return isinstance(self.value, list)

    @property
    def name(self) -> str:
        """The case-folded key (``FindKey`` is case-insensitive)."""
        return self.key.lower()

    @property
    def children(self) -> list[KVNode]:
        return self.value if isinstance(self.value, list) else []

    @property
    def text(self) -> str | None:
        """A leaf's value, None for a block (the counterpart of ``children``)."""
        return self.value if isinstance(self.value, str) else None

    def find(self, name: str) -> KVNode | None:
        """First child called ``name`` (case-insensitive), as ``KeyValues::FindKey``."""
        name = name.lower()
        for child in self.children:
            if child.key.lower() == name:
                return child
        return None

    def copy(self) -> KVNode:
        value = [c.copy() for c in self.value] if isinstance(self.value, list) else self.value
        return KVNode(self.key, value, self.line, self.column, self.file, self.condition, self.origin)

    @property
    def where(self) -> str:
        return f"{self.file}:{self.line}"


@dataclass
class KVDocument:
    path: str
    roots: list[KVNode] = field(default_factory=list)
    directives: list[tuple[str, str, int, int]] = field(default_factory=list)  # (#base|#include, path, l, c)
    diagnostics: list[VMTSyntaxError] = field(default_factory=list)


def decode(data: bytes) -> str:
    """Bytes of a KeyValues file to text: BOMs handled, undecodable bytes replaced. ``parse``
    ends the text at the first NUL (after looking past it for binary data)."""
    if data[:2] == b"\xff\xfe":
        return data[2:].decode("utf-16-le", errors="replace")
    if data[:3] == b"\xef\xbb\xbf":
        data = data[3:]
    return data.decode("utf-8", errors="replace")


class _Tokens:
    """The token stream of one text, read lazily, with line/column lookup.

    Memory stays proportional to the text, not to its token or line count: tokens are produced
    one at a time (one of look-ahead), and line numbers are counted from a cursor that follows
    the parser (``text.count`` between the last position asked for and this one), so a file of
    blank lines or of ``{}`` pairs costs no Python object per line or per token.
    """

    __slots__ = ("text", "path", "diagnostics", "_it", "_ahead", "count", "last_end", "_pos", "_line",
                 "_start", "suppressed", "keys")

    def __init__(self, text: str, path: str, diagnostics: list[VMTSyntaxError]):
        self.text = text
        self.path = path
        self.diagnostics = diagnostics
        self._it = self._scan()
        self._ahead: list[tuple[int, str, int, bool, bool]] = []  # pushed back / peeked
        self.count = 0
        self.last_end = 0
        self._pos = 0
        self._line = 1
        self._start = 0
        self.suppressed = 0
        self.keys = 0

    def _scan(self):
        text = self.text
        for m in _TOKEN.finditer(text):
            kind = m.lastgroup
            if kind == "ws" or kind == "lc":
                continue
            tok = m.group()
            pos = m.start()
            self.last_end = m.end()
            if kind == "bc":
                if not tok.endswith("*/") or len(tok) < 4:
                    self.error(pos, "'*/' to close the comment", "end of file")
                continue
            self.count += 1
            if self.count > MAX_TOKENS:
                line, col = self.linecol(pos)
                raise VMTSyntaxError(self.path, line, col, f"at most {MAX_TOKENS} tokens in one file (the limit)")
            if kind == "br":
                yield (_OPEN if tok == "{" else _CLOSE, tok, pos, False, False)
            elif kind == "q":
                if len(tok) < 2 or not tok.endswith('"'):
                    self.error(pos, "a closing '\"' for the string opened here", "end of file")
                    body = tok[1:]
                else:
                    body = tok[1:-1]
                yield (_STR, self._limit(body, pos), pos, True, False)
            else:
                b = tok.find("[")
                cond = b >= 0 and "]" in tok[b + 1 :]
                yield (_STR, self._limit(tok, pos), pos, False, cond)

    def _limit(self, tok: str, pos: int) -> str:
        if len(tok) > TOKEN_LIMIT:
            self.error(pos, f"a token of at most {TOKEN_LIMIT} characters", f"{len(tok)} (cut)")
            return tok[:TOKEN_LIMIT]
        return tok

    def linecol(self, pos: int) -> tuple[int, int]:
        """1-based (line, column) of ``pos``; linear over a pass that moves mostly forwards."""
        text = self.text
        if pos >= self._pos:
            n = text.count("\n", self._pos, pos)
            if n:
                self._line += n
                self._start = text.rfind("\n", self._pos, pos) + 1
        else:
            n = text.count("\n", pos, self._pos)
            if n:
                self._line -= n
                self._start = text.rfind("\n", 0, pos) + 1
        self._pos = pos
        return self._line, pos - self._start + 1

    def error(self, pos: int, expected: str, found: str | None = None) -> None:
        if len(self.diagnostics) >= MAX_DIAGNOSTICS:
            self.suppressed += 1  # counted, summarised once at the end (``parse``)
            return
        line, col = self.linecol(pos)
        self.diagnostics.append(VMTSyntaxError(self.path, line, col, expected, found))

    def next(self):
        if self._ahead:
            return self._ahead.pop()
        return next(self._it, None)

    def peek(self):
        if not self._ahead:
            tok = next(self._it, None)
            if tok is None:
                return None
            self._ahead.append(tok)
        return self._ahead[-1]

    def push_back(self, tok) -> None:
        self._ahead.append(tok)

    @property
    def end(self) -> int:
        return self.last_end


def _describe(tok) -> str:
    if tok is None:
        return "end of file"
    text = tok[1] if len(tok[1]) <= 40 else tok[1][:37] + "..."
    return f"'{text}'" if not tok[3] else f'"{text}"'


def _count_key(toks: _Tokens, pos: int) -> None:
    toks.keys += 1
    if toks.keys > MAX_KEYS:
        line, col = toks.linecol(pos)
        raise VMTSyntaxError(toks.path, line, col, f"at most {MAX_KEYS} keys in one file (the limit)")


class _Summary(VMTSyntaxError):
    """The one line that stands for the problems not listed (``MAX_DIAGNOSTICS``)."""

    def __init__(self, path: str, count: int) -> None:
        self.expected, self.found = "", None
        SourcePhongError.__init__(
            self, f"{count} more problem(s) not listed (at most {MAX_DIAGNOSTICS} per file)", path, None, None
        )
        self.line, self.column = 1, 1  # numbered for consumers that sort or print by line


def _refuse_binary(text: str, path: str) -> None:
    """A KeyValues file is text: refuse data whose start holds control bytes (NUL included, but
    not NUL padding at the end) in more than 3 of 100 characters (two at least), control bytes
    among a quarter of undecodable ones, or is mostly undecodable. A VTF, a PNG, UTF-16 without
    its BOM or random bytes (about 11% control bytes, half undecodable) are refused; a VMT with a
    stray control character, a NUL before trailing junk, or comments in a legacy code page (each
    byte of which decodes to U+FFFD) is not."""
    sample = text.rstrip("\x00")[:_BINARY_SAMPLE]
    n = len(sample)
    controls = len(_CONTROL.findall(sample))
    undecodable = sample.count("\ufffd")
    if (controls >= 2 and controls * 100 > 3 * n) or (controls and undecodable * 4 > n) or undecodable * 100 > 60 * n:
        m = _CONTROL.search(sample)
        first = m.start() if m is not None else sample.find("\ufffd")
        line = sample.count("\n", 0, first) + 1
        col = first - (sample.rfind("\n", 0, first) + 1) + 1
        raise VMTSyntaxError(
            path, line, col, "text KeyValues",
            f"binary data ({controls} control and {undecodable} undecodable characters in the first {n})",
        )


def _parse_block(toks: _Tokens, owner: KVNode, open_pos: int, depth: int) -> None:
    """``RecursiveLoadFromBuffer``: fill ``owner.value`` until its ``}`` or an error."""
    children = owner.children  # owner.value itself: the caller made it a block ([])
    path = toks.path
    ol, oc = toks.linecol(open_pos)
    while True:
        name = toks.next()
        if name is None:
            toks.error(toks.end, f"'}}' to close '{owner.key}' opened at {ol}:{oc}", "end of file")
            return
        kind, text, pos, quoted, _ = name
        if kind == _CLOSE:
            return
        if quoted and not text:
            toks.error(pos, "a key name", 'an empty ""')
            return
        if kind == _OPEN:
            # The engine takes an unquoted '{' as a key *named* "{" (l12gmetal.vmt): say so, go on.
            toks.error(pos, "a key name", "'{'")
        value = toks.next()
        cond = None
        if value is not None and value[4]:
            cond = value[1]
            value = toks.next()
        if value is None:
            toks.error(toks.end, f"a value or '{{' after key '{text}'", "end of file")
            return
        if value[0] == _CLOSE:
            toks.error(value[2], f"a value or '{{' after key '{text}'", "'}'")
            return
        line, col = toks.linecol(pos)
        if value[0] == _OPEN:
            if depth >= MAX_DEPTH:
                raise VMTSyntaxError(path, line, col, f"at most {MAX_DEPTH} nested blocks")
            node = KVNode(text, [], line, col, path, cond)
            _count_key(toks, pos)
            children.append(node)
            _parse_block(toks, node, value[2], depth + 1)
            continue
        if cond is not None:
            toks.error(value[2], f"a value right after key '{text}'", f"the conditional {cond}")
            return
        peek = toks.peek()
        if peek is not None and peek[4]:
            cond = peek[1]
            toks.next()
        _count_key(toks, pos)
        children.append(KVNode(text, value[1], line, col, path, cond))


def parse(text: str, path: str = "<string>", *, strict: bool = False) -> KVDocument:
    """Parse KeyValues text (``str``; use ``decode`` for bytes) the engine's way.

    Line ends may be LF, CRLF or CR alone (old Mac editors): each counts as one line. Binary
    data and files beyond the budgets above raise ``VMTSyntaxError``.
    """
    _refuse_binary(text, path)
    nul = text.find("\x00")  # the engine's buffer is NUL-terminated
    if nul >= 0:
        text = text[:nul]
    if "\r" in text:
        text = text.replace("\r\n", "\n").replace("\r", "\n")
    doc = KVDocument(path)
    toks = _Tokens(text, path, doc.diagnostics)
    while True:
        tok = toks.next()
        if tok is None:
            break
        kind, name, pos, quoted, _ = tok
        if quoted and not name:
            toks.error(pos, "a root key name", 'an empty ""')
            break
        if kind == _STR and not quoted and name.lower() in ("#include", "#base"):
            target = toks.next()
            if target is None or target[0] != _STR or not target[1]:
                toks.error(pos, f"a file name after {name}", _describe(target))
                if target is not None and target[0] != _STR:
                    toks.push_back(target)
                continue
            line, col = toks.linecol(pos)
            doc.directives.append((name.lower(), target[1], line, col))
            continue
        line, col = toks.linecol(pos)
        root = KVNode(name, [], line, col, path)
        _count_key(toks, pos)
        brace = toks.next()
        if brace is not None and brace[4]:
            root.condition = brace[1]
            brace = toks.next()
        doc.roots.append(root)
        if brace is not None and brace[0] == _OPEN:
            _parse_block(toks, root, brace[2], 1)
        else:
            toks.error(brace[2] if brace else toks.end, f"'{{' after '{name}'", _describe(brace))
    if toks.suppressed:
        doc.diagnostics.append(_Summary(path, toks.suppressed))
    if strict and doc.diagnostics:
        raise doc.diagnostics[0]
    return doc
