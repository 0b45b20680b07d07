"""VMT evaluation for a profile: which value of which parameter the material system ends up with.

Follows [LEAK] ``materialsystem/cmaterial.cpp`` (see ``reference/vmt_semantics.md``) and
[MP] ``tier1/KeyValues.cpp``:

- load: ``[$X360]``-style conditionals drop keys and blocks (``EvaluateConditional``), ``#base``
  merges a base file's keys under the material's own (``RecursiveMergeKeyValues``), ``#include``
  only appends extra root keys (never the material, which is the first root);
- ``patch`` materials: up to 10 chained includes; ``insert`` and ``replace`` sections are
  accumulated along the chain with *overwrite* (``AccumulatePatchKeyValues``: the deeper patch
  file overwrites the outer one), then ``insert`` adds or overwrites keys and ``replace`` only
  overwrites keys the base already has (``ApplyPatchKeyValues``); cycles are refused;
- ``ParseMaterialVars``: the *one* fallback block (``FindBuiltinFallbackBlock`` order) first, then
  the top level; a plain duplicate is ignored (first wins), a ``cond?$key`` whose condition holds
  replaces an earlier value (``ShouldSkipVar``); material flags (``$model``, ``$translucent``...)
  are first-wins even for ``cond?`` keys (``ParseMaterialFlag``); ``%`` keys are kept for tools
  but not used; an empty value or a vector that fails to parse creates no variable;
- values as ``CMaterialVar`` holds them: ``[...]`` and ``{...}`` (÷255) vectors
  (``ParseVectorFromKeyValueString``: up to 4 components, the closing bracket is not matched
  against the opening one, shorter vectors pad with 0), everything else a number through
  ``atof`` (a scalar fills every vector component) with the integer value ``(int)`` of it.
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from .errors import MissingFileError, UnreadableFileError
from .keyvalues import MAX_DIAGNOSTICS, KVDocument, KVNode, VMTSyntaxError, decode, parse
from .profiles import Profile, get_profile

__all__ = [
    "FALLBACK_ORDER",
    "MATERIAL_FLAGS",
    "EffectiveVar",
    "EvaluatedMaterial",
    "Proxy",
    "VMTIncludeError",
    "VarValue",
    "evaluate",
    "evaluate_conditional",
    "fallback_block",
    "normalise_texture_path",
    "parse_value",
    "read_vmt",
]

MAX_PATCH_DEPTH = 10  # AccumulateRecursiveVmtPatches: nCount < 10
MAX_BASE_DEPTH = 8
MAX_BASES = 16  # #base directives in one file (each reads and merges a file)
MAX_LISTED_INCLUDES = 8  # ignored #include directives listed one by one
MAX_FILE_BYTES = 64 << 20  # a VMT (or #base / patch file) larger than this is refused unread
MAX_WARNINGS = MAX_DIAGNOSTICS  # evaluation warnings listed per material; the rest are counted

# shadersystem.cpp s_pShaderStateString: keys that are material flags, not shader variables.
MATERIAL_FLAGS = frozenset(
    "$debug $no_fullbright $no_draw $use_in_fillrate_mode $vertexcolor $vertexalpha $selfillum "
    "$additive $alphatest $multipass $znearer $model $flat $nocull $nofog $ignorez $decal "
    "$envmapsphere $noalphamod $envmapcameraspace $basealphaenvmapmask $translucent "
    "$normalmapalphaenvmapmask $softwareskin $opaquetexture $envmapmode $nodecal $halflambert "
    "$wireframe $allowalphatocoverage".split()
)


class VMTIncludeError(VMTSyntaxError):
    """A ``patch`` or ``#base`` include that cannot be followed (missing, cycle, too deep, escape)."""


# --- conditionals --------------------------------------------------------------------------------


def evaluate_conditional(text: str, profile: Profile) -> bool:
    """KeyValues ``EvaluateConditional``: ``[$X360]``, ``[!$WIN32]``... substring tests in order."""
    s = text[1:] if text.startswith("[") else text
    negate = s.startswith("!")
    s = s.upper()
    tests = (
        ("$X360", profile.platform == "x360"),
        ("$WIN32", profile.is_pc),  # "for now WIN32 really means IsPC"
        ("$WINDOWS", profile.platform == "windows"),
        ("$OSX", profile.platform == "osx"),
        ("$LINUX", profile.platform == "linux"),
        ("$POSIX", profile.platform in ("linux", "osx")),
    )
    for needle, result in tests:
        if needle in s:
            return result != negate
    return False


def should_skip_var(condition: str, profile: Profile) -> bool | None:
    """``CMaterial::ShouldSkipVar`` for a ``cond?$key`` prefix; None for an unknown condition."""
    toggle = condition.startswith("!")
    cond = condition[1:] if toggle else condition
    cond = cond.lower()
    if cond == "lowfill":
        skip = not profile.reduce_particles
    elif cond == "hdr":
        skip = not profile.hdr
    elif cond == "srgb":
        skip = not profile.srgb
    elif cond == "ldr":
        skip = profile.hdr
    elif cond == "360":
        skip = profile.platform != "x360"
    else:
        return None  # the engine warns and skips (the toggle is applied to "skip" too)
    return skip != toggle


# fixed order of FindBuiltinFallbackBlock; each with its condition on the profile
FALLBACK_ORDER: tuple[tuple[str, Callable[[Profile], bool]], ...] = (
    ("<dx90", lambda p: p.dx_level < 90),
    ("<dx95", lambda p: p.dx_level < 95),
    ("<dx90_20b", lambda p: p.dx_level < 90 or not p.ps_2_b),
    (">=dx90_20b", lambda p: p.dx_level >= 90 and p.ps_2_b),
    ("<=dx90", lambda p: p.dx_level <= 90),
    (">=dx90", lambda p: p.dx_level >= 90),
    (">dx90", lambda p: p.dx_level > 90),
    ("hdr_dx9", lambda p: p.hdr),
    ("hdr", lambda p: p.hdr),
    ("ldr", lambda p: not p.hdr),
    ("srgb", lambda p: p.srgb),
    ("dx9", lambda p: p.dx_level >= 90),
)


def fallback_block(root: KVNode, profile: Profile) -> KVNode | None:
    """The one fallback block the engine applies: ``X`` or ``<shader>_X``, first match in order."""
    shader = root.key.lower()
    names: dict[str, KVNode] = {}
    for child in root.children:
        names.setdefault(child.key.lower(), child)
    for suffix, applies in FALLBACK_ORDER:
        if not applies(profile):
            continue
        found = names.get(suffix) or names.get(f"{shader}_{suffix}")
        if found is not None:
            return found
    return None


# --- values --------------------------------------------------------------------------------------

_FLOAT = re.compile(r"[ \t\n\r\f\v]*[+-]?(?:\d+\.?\d*(?:[eE][+-]?\d+)?|\.\d+(?:[eE][+-]?\d+)?)")
# atomic: sscanf's %f is greedy and never splits "0.78" into two numbers
_F = r"(?>\s*[+-]?(?:\d+\.?\d*(?:[eE][+-]?\d+)?|\.\d+(?:[eE][+-]?\d+)?))"
_MATRIX16 = re.compile(r"\s*\[" + _F * 16 + r"\s*\]")
_MATRIX_CSRT = re.compile(rf"\s*center{_F}{_F}\s*scale{_F}{_F}\s*rotate{_F}\s*translate{_F}{_F}")


def c_atof(text: str, pos: int = 0) -> tuple[float, int]:
    """C ``strtod``: the longest number prefix at ``pos`` (leading whitespace skipped); (0, pos) if none."""
    m = _FLOAT.match(text, pos)
    if not m:
        return 0.0, pos
    try:
        return float(m.group()), m.end()
    except (OverflowError, ValueError):  # pragma: no cover - float() accepts what the regex matches
        return 0.0, pos


def _c_int(x: float) -> int:
    """C ``(int)x`` (truncation; out-of-range saturates instead of being undefined)."""
    if x != x:
        return 0
    if x >= 2147483647.0:
        return 2147483647
    if x <= -2147483648.0:
        return -2147483648
    return int(x)


@dataclass(frozen=True)
class VarValue:
    """A material variable as ``CMaterialVar`` stores it."""

    raw: str
    kind: str  # "string" | "vector" | "matrix"
    vector: tuple[float, float, float, float]  # every kind: the 4 float components
    components: int  # vector: how many were written; others 1
    int_value: int

    @property
    def number(self) -> float:
        return self.vector[0]

    def vec3(self) -> tuple[float, float, float]:
        return self.vector[0], self.vector[1], self.vector[2]


def _is_vector(s: str) -> bool:
    """``IsVector``: optional spaces/tabs (no line end), then '[' or '{'."""
    i = 0
    while i < len(s) and s[i] in " \t":
        i += 1
        if i >= len(s) or s[i] == "\n":
            return False
    return i < len(s) and s[i] in "[{"


def parse_vector(s: str) -> tuple[tuple[float, float, float, float], int, str | None] | None:
    """``ParseVectorFromKeyValueString``: (4 components, count, warning) or None if it fails."""
    i = 0
    n = len(s)
    while i < n and s[i] in " \t":
        i += 1
    divide = i < n and s[i] == "{"
    i += 1
    vals = [0.0, 0.0, 0.0, 0.0]
    count = 4
    warning = None
    for k in range(4):
        while i < n and s[i] in " \t":
            i += 1
        if i >= n or s[i] in "\n]}":
            if i >= n or s[i] == "\n":
                warning = "no ']' or '}' found in the vector (did you forget the quotes?)"
            count = k
            break
        value, end = c_atof(s, i)
        if end == i:
            return None
        vals[k] = value
        i = end
    if divide:
        vals = [v / 255.0 for v in vals]
    return (vals[0], vals[1], vals[2], vals[3]), count, warning


# atof of a number beyond float range is +-inf, as in the engine; worth saying, since the shader
# then computes with it (and JSON output shows it as null, docs/inspect.md)
_NOT_FINITE = "the number is beyond float range (infinite)"


def parse_value(raw: str) -> tuple[VarValue | None, str | None]:
    """``CreateMaterialVarFromKeyValue``: (value or None when no variable is created, warning)."""
    if raw == "":
        return None, None
    head = raw.lstrip()[:6]
    if (head[:1] == "[" and raw.count(" ") >= 15 and _MATRIX16.match(raw)) or (
        head.lower() == "center" and _MATRIX_CSRT.match(raw)
    ):
        return VarValue(raw, "matrix", (0.0, 0.0, 0.0, 0.0), 1, 0), None
    if _is_vector(raw):
        parsed = parse_vector(raw)
        if parsed is None:
            return None, f"cannot parse the vector {raw!r}: a component is not a number; the variable is dropped"
        vec, count, warning = parsed
        if warning is None and not all(math.isfinite(c) for c in vec[:count]):
            warning = _NOT_FINITE
        return VarValue(raw, "vector", vec, count, _c_int(vec[0])), warning
    x, _ = c_atof(raw)
    return VarValue(raw, "string", (x, x, x, x), 1, _c_int(x)), None if math.isfinite(x) else _NOT_FINITE


def normalise_texture_path(raw: str) -> str:
    """Engine texture name: '/' separators, no leading '/', no '.vtf', lower case."""
    p = raw.strip().replace("\\", "/")
    p = re.sub(r"/{2,}", "/", p).lstrip("/")
    if p.lower().endswith(".vtf"):
        p = p[:-4]
    return p.lower()


# --- evaluation result ---------------------------------------------------------------------------


@dataclass(frozen=True)
class EffectiveVar:
    name: str  # lower case, without a "cond?" prefix
    value: VarValue
    node: KVNode
    block: str | None = None  # the fallback block it came from
    condition: str | None = None  # the "cond?" prefix that let it through

    @property
    def raw(self) -> str:
        return self.value.raw

    @property
    def source(self) -> str:
        s = self.node.where
        notes = []
        if self.block:
            notes.append(f"{self.block} block")
        if self.condition:
            notes.append(f"{self.condition}?")
        if self.node.origin:
            notes.append(self.node.origin)
        return f"{s} ({', '.join(notes)})" if notes else s


@dataclass(frozen=True)
class Proxy:
    name: str
    params: dict[str, str]
    line: int
    is_block: bool = True  # a leaf where a proxy block belongs (malformed Proxies)


@dataclass
class EvaluatedMaterial:
    path: str
    shader_name: str
    profile: Profile
    vars: dict[str, EffectiveVar] = field(default_factory=dict)
    flags: dict[str, EffectiveVar] = field(default_factory=dict)
    tool_keys: dict[str, str] = field(default_factory=dict)
    proxies: tuple[Proxy, ...] = ()
    fallback_block: str | None = None
    patch_chain: tuple[str, ...] = ()
    warnings: list[str] = field(default_factory=list)

    @property
    def shader(self) -> str:
        return self.shader_name.strip().lower()

    def get(self, name: str) -> EffectiveVar | None:
        return self.vars.get(name) or self.flags.get(name)


# --- loading -------------------------------------------------------------------------------------


def _prune(node: KVNode, profile: Profile) -> None:
    """Drop keys and blocks whose [$COND] fails, as ``RecursiveLoadFromBuffer`` does."""
    kids = node.value
    if not isinstance(kids, list):
        return
    kept = []
    for child in kids:
        if child.condition is not None and not evaluate_conditional(child.condition, profile):
            continue
        _prune(child, profile)
        kept.append(child)
    node.value = kept


def _material_root(doc: KVDocument, profile: Profile) -> KVNode | None:
    for root in doc.roots:
        if root.condition is None or evaluate_conditional(root.condition, profile):
            _prune(root, profile)
            return root
    return None


def _engine_path_of(path: Path) -> str | None:
    """'.../materials/models/x.vmt' -> 'materials/models/x.vmt' (nearest 'materials' folder)."""
    parts = path.parts
    for i in range(len(parts) - 1, -1, -1):
        if parts[i].lower() == "materials":
            return "/".join(parts[i:]).replace("\\", "/").lower()
    return None


class _Loader:
    """Reads the VMT and the files it names, through the game file system when there is one."""

    def __init__(self, fs, profile: Profile, warnings: list[str]):
        self.fs = fs
        self.profile = profile
        self.warnings = warnings

    def read_include(self, target: str, node: KVNode, what: str) -> tuple[bytes, str]:
        from .filesystem import PathEscapeError, normalise_path

        try:
            norm = normalise_path(target)
        except PathEscapeError as exc:
            raise VMTIncludeError(
                node.file, node.line, node.column, f"a {what} inside the search roots", f"{target!r} ({exc.reason})"
            ) from None
        data = self.fs.read(norm) if self.fs is not None else None
        if data is None:
            raise VMTIncludeError(
                node.file, node.line, node.column, f"the {what} {target!r} in the search paths", "no such file"
            )
        _check_size(len(data), norm)
        return data, norm

    def document(self, data: bytes, display: str) -> KVDocument:
        doc = parse(decode(data), display)
        for diag in doc.diagnostics:
            self.warnings.append(f"syntax: {diag} (the engine goes on; best-effort material)")
        return doc

    def root_of(self, doc: KVDocument, engine_path: str | None, depth: int = 0) -> KVNode:
        root = _material_root(doc, self.profile)
        if root is None:
            first = doc.diagnostics[0] if doc.diagnostics else None
            if first is not None and not doc.roots:
                raise first
            raise VMTSyntaxError(
                doc.path,
                1,
                1,
                "a shader name followed by a '{' block",
                "nothing" if not doc.roots else "only rejected [$COND] blocks",
            )
        bases = [d for d in doc.directives if d[0] == "#base"]
        if len(bases) > MAX_BASES:  # refused before any is read
            _, _, line, col = bases[MAX_BASES]
            raise VMTIncludeError(doc.path, line, col, f"at most {MAX_BASES} #base files in one file (the limit)")
        includes = 0
        for kind, target, line, col in doc.directives:
            here = KVNode(kind, target, line, col, doc.path)
            if kind == "#include":
                includes += 1
                if includes <= MAX_LISTED_INCLUDES:
                    self.warnings.append(
                        f"{doc.path}:{line}: #include {target!r} ignored: included keys become extra "
                        "root keys after the material (KeyValues::AppendIncludedKeys)"
                    )
                elif includes == MAX_LISTED_INCLUDES + 1:
                    self.warnings.append(f"{doc.path}:{line}: more #include directives, ignored and not listed")
                continue
            if depth >= MAX_BASE_DEPTH:
                raise VMTIncludeError(doc.path, line, col, f"at most {MAX_BASE_DEPTH} nested #base files")
            base_dir = engine_path.rsplit("/", 1)[0] + "/" if engine_path and "/" in engine_path else ""
            data, norm = self.read_include(base_dir + target.replace("\\", "/"), here, "#base file")
            if norm == engine_path:
                raise VMTIncludeError(doc.path, line, col, "a #base file other than this one", repr(target))
            base = self.root_of(self.document(data, norm), norm, depth + 1)
            _merge_base(root, base, f"#base {norm}")
        return root


def _check_size(size: int, display: str) -> None:
    if size > MAX_FILE_BYTES:
        limit = f"a file of at most {MAX_FILE_BYTES >> 20} MiB (the limit)"
        raise VMTSyntaxError(display, 1, 1, limit, f"{size} bytes")


class _Index:
    """First child of each name in a block, kept as children are appended, so merging n keys
    into a block of m costs O(n + m), not O(n * m) (``FindKey`` is a linear scan in the engine,
    harmless at its sizes, quadratic at a hostile file's)."""

    __slots__ = ("node", "first", "fold")

    def __init__(self, node: KVNode, fold: bool) -> None:
        self.node = node
        self.fold = fold  # case-insensitive (FindKey) or exact (Q_strcmp)
        self.first: dict[str, int] = {}
        for i, child in enumerate(node.children):
            self.first.setdefault(child.key.lower() if fold else child.key, i)

    def get(self, key: str) -> KVNode | None:
        i = self.first.get(key.lower() if self.fold else key)
        return None if i is None else self.node.children[i]

    def set(self, key: str, new: KVNode) -> None:
        """Overwrite the first child of that name, or append ``new``."""
        k = key.lower() if self.fold else key
        kids = self.node.children
        i = self.first.get(k)
        if i is None:
            self.first[k] = len(kids)
            kids.append(new)
        else:
            kids[i] = new

    def block(self, template: KVNode) -> KVNode:
        """The first child of that name as a block (created if missing)."""
        found = self.get(template.key)
        if found is None:
            found = KVNode(template.key, [], template.line, template.column, template.file)
            self.set(template.key, found)
        elif not found.is_block:
            found.value = []
        return found


def _merge_base(node: KVNode, base: KVNode, origin: str) -> None:
    """``RecursiveMergeKeyValues``: keep our keys, merge same-named blocks, append the rest."""
    index = _Index(node, fold=False)  # Q_strcmp: case-sensitive here
    for bchild in base.children:
        child = index.get(bchild.key)
        if child is not None:
            if child.is_block and bchild.is_block:
                _merge_base(child, bchild, origin)
            continue
        c = bchild.copy()
        c.origin = c.origin or origin
        index.set(c.key, c)


def _leaf(src: KVNode, origin: str) -> KVNode:
    """``KeyValues::SetString``'s new key: a copy of ``src`` marked with where it came from."""
    new = src.copy()
    new.origin = origin
    return new


def _merge_keyvalues(src: KVNode, dest: KVNode) -> None:
    """``MergeKeyValues``: add src's keys to dest, overwriting."""
    index = _Index(dest, fold=True)
    for child in src.children:
        if not child.is_block:
            index.set(child.key, _leaf(child, child.origin))
    for child in src.children:
        if child.is_block:
            _merge_keyvalues(child, index.block(child))


def _insert_keyvalues(dst: KVNode, src: KVNode, check_existence: bool, origin: str) -> None:
    """``InsertKeyValues``: insert (add or overwrite) or replace (overwrite existing only)."""
    index = _Index(dst, fold=True)
    for child in src.children:
        if check_existence and index.get(child.key) is None:
            continue
        if child.is_block:
            _insert_keyvalues(index.block(child), child, check_existence, origin)
        else:
            index.set(child.key, _leaf(child, origin))


def _expand_patch(root: KVNode, loader: _Loader, start: str) -> tuple[KVNode, tuple[str, ...]]:
    """``AccumulateRecursiveVmtPatches`` + ``ApplyPatchKeyValues``."""
    if root.name != "patch":
        return root, ()
    acc_insert = KVNode("insert", [], 0, 0)
    acc_replace = KVNode("replace", [], 0, 0)
    chain = [start]
    current = root
    depth = 0
    while current.name == "patch":
        if depth >= MAX_PATCH_DEPTH:
            raise VMTIncludeError(
                current.file,
                current.line,
                current.column,
                f"at most {MAX_PATCH_DEPTH} chained patch includes",
                " -> ".join(chain),
            )
        for section, acc in (("insert", acc_insert), ("replace", acc_replace)):
            found = current.find(section)
            if found is not None and found.is_block:
                _merge_keyvalues(found, acc)
        inc = current.find("include")
        target = (inc.text or "").strip() if inc is not None else ""
        if inc is None or not target:
            raise VMTIncludeError(
                current.file, current.line, current.column, "an 'include' key naming the material to patch"
            )
        data, norm = loader.read_include(target, inc, "patched material")
        if norm in chain:
            raise VMTIncludeError(
                inc.file, inc.line, inc.column, "a patch include chain without a cycle", " -> ".join([*chain, norm])
            )
        chain.append(norm)
        current = loader.root_of(loader.document(data, norm), norm)
        depth += 1
    _insert_keyvalues(current, acc_insert, False, "patch insert")
    _insert_keyvalues(current, acc_replace, True, "patch replace")
    return current, tuple(chain[1:])


# --- ParseMaterialVars -----------------------------------------------------------------------------


def evaluate(
    root: KVNode, profile: Profile, path: str = "", warnings: list[str] | None = None, patch_chain: tuple[str, ...] = ()
) -> EvaluatedMaterial:
    """Effective variables of a loaded (conditionals pruned, patch applied) material root."""
    mat = EvaluatedMaterial(
        path or root.file, root.key, profile, patch_chain=patch_chain, warnings=warnings if warnings is not None else []
    )
    suppressed = 0

    def warn(message: str) -> None:
        nonlocal suppressed
        if len(mat.warnings) < MAX_WARNINGS:
            mat.warnings.append(message)
        else:
            suppressed += 1

    fb = fallback_block(root, profile)
    entries: list[tuple[KVNode, str | None]] = []
    if fb is not None:
        mat.fallback_block = fb.key
        entries.extend((n, fb.key) for n in fb.children)
    entries.extend((n, None) for n in root.children)
    for node, block in entries:
        text = node.text
        if text is None:
            continue  # blocks are not variables (fallback blocks, Proxies, stray sections)
        key = node.key
        q = key.find("?")
        prefix = None
        if q > 0:
            prefix = key[:q]
            skip = should_skip_var(prefix, profile)
            if skip is None:
                warn(f"{node.where}: unrecognised conditional '{prefix}?' on {key!r}: skipped")
                continue
            if skip:
                continue
        if key.startswith("%"):
            mat.tool_keys.setdefault(key.lower(), text)  # editor/compile keys: tools only
            continue
        name = key[q + 1 :].strip(" \t").lower()
        if name in MATERIAL_FLAGS:
            old = mat.flags.get(name)
            if old is not None:
                if not (old.block and not block):
                    warn(f"{node.where}: flag {key!r} multiply defined; the first ({old.source}) wins")
                continue
            value, _ = parse_value(text)
            if value is None:
                value = VarValue(text, "string", (0.0,) * 4, 1, 0)
            mat.flags[name] = EffectiveVar(name, value, node, block, prefix)
            continue
        old = mat.vars.get(name)
        if old is not None and prefix is None:
            if not (old.block and not block):
                warn(f"{node.where}: {key!r} multiply defined; the first ({old.source}) wins")
            continue
        value, problem = parse_value(text)
        if problem:
            warn(f"{node.where}: {key}: {problem}")
        if value is None:
            continue
        mat.vars[name] = EffectiveVar(name, value, node, block, prefix)
    proxies = (fb.find("proxies") if fb is not None and fb.is_block else None) or root.find("proxies")
    if proxies is not None and proxies.is_block:
        out = []
        for p in proxies.children:
            params: dict[str, str] = {}
            for kv in p.children:
                if kv.text is not None:
                    params.setdefault(kv.key.lower(), kv.text)
            out.append(Proxy(p.key, params, p.line, p.is_block))
        mat.proxies = tuple(out)
    if suppressed:
        mat.warnings.append(f"{mat.path}: {suppressed} more warning(s) not listed (at most {MAX_WARNINGS} per file)")
    return mat


def read_vmt(
    path: str | Path, *, fs=None, profile: str | Profile = "sdk2013-mp", data: bytes | None = None
) -> EvaluatedMaterial:
    """Read, load (#base, patch) and evaluate one VMT file for a profile."""
    prof = get_profile(profile)
    path = Path(path)
    display = str(path)
    # search paths that could not be mounted (broken gameinfo.txt, corrupt VPK) are named, not dropped
    warnings: list[str] = [f"search path: {w}" for w in getattr(fs, "warnings", ())]
    loader = _Loader(fs, prof, warnings)
    if data is None:
        try:
            _check_size(path.stat().st_size, display)
            data = path.read_bytes()
        except FileNotFoundError:
            raise MissingFileError("no such file", display) from None
        except OSError as exc:
            raise UnreadableFileError(f"cannot be read: {exc.strerror or exc}", display) from None
    _check_size(len(data), display)
    engine_path = _engine_path_of(path)
    doc = loader.document(data, display)
    root = loader.root_of(doc, engine_path)
    root, chain = _expand_patch(root, loader, engine_path or display)
    return evaluate(root, prof, display, warnings, chain)
