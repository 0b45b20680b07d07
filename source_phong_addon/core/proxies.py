"""Material proxies -> Blender *simple expressions* in ``frame`` (and a numeric evaluator).

The engine runs a material's proxies in file order at every bind, each reading material
variables (constants of the VMT, or results of earlier proxies) and writing one result variable
(a float, a whole vector, one component ``$var[i]``, or a texture-transform matrix). Time is
``gpGlobals->curtime``; here ``t = frame / fps``.

One implementation serves both uses: ``_Ops`` folds constants, so run with a number for ``t``
it *is* the reference evaluator (``evaluate``), and run with the string ``(frame / fps)`` it
yields expression strings (``translate``). Expressions only use what Blender's simple
expression evaluator accepts (arithmetic, comparisons, ``and``/``or``, ``x if c else y``, sin,
floor, trunc, fmod, min, max, abs, pow, pi): they run without Python auto-exec. Blender cuts a
driver expression at 255 characters, so a long sub-expression is bound to a name (``bindings``)
that the add-on turns into a driven custom property read through a driver variable.

Proxy semantics follow the Source SDK 2013 client proxies (materialsystem ``functionproxy.cpp``
CResultProxy/CFunctionProxy/CFloatInput, ``stdproxies`` Add/Subtract/Multiply/Divide/Clamp/
Sine/Equals/LinearRamp/SelectFirstIfNonZero, ``texturescrollmaterialproxy.cpp``,
``baseanimatedtextureproxy.cpp``). Known differences, on purpose:
- a variable read before any proxy writes it has its VMT (or shader default) value; the engine
  would read last bind's value, so self-feeding chains (``$x = $x + 1``) do not accumulate;
- Divide of vectors by a zero component gives the numerator (the engine: inf/nan), as its float
  case does; AnimatedTexture's ``animationNoWrap`` holds the last frame (the engine's base
  proxy only holds it on the wrapping bind).
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field

from .errors import SourcePhongError
from .params import ProxySpec, SourceMaterial

TRANSLATED = frozenset(
    {
        "animatedtexture", "texturescroll", "sine", "linearramp", "add", "multiply", "subtract",
        "divide", "equals", "clamp", "selectfirstifnonzero",
    }
)

Scalar = float | str  # a number, or a simple expression in ``frame``
MAX_EXPR = 255  # Blender's ChannelDriver.expression buffer
BIND_OVER = 72  # sub-expressions longer than this get a name (keeps every driver < MAX_EXPR)

# Shader variables a proxy may write before the VMT sets them: their type and default
# (VertexLitGeneric's parameter table; the group inputs start from these).
_VEC3_ONES = ("$color", "$color2", "$phongtint", "$envmaptint", "$selfillumtint")
SHADER_DEFAULTS: Mapping[str, tuple[str, tuple[float, ...]]] = {
    **{n: ("vector", (1.0, 1.0, 1.0)) for n in _VEC3_ONES},
    "$phongfresnelranges": ("vector", (0.0, 0.5, 1.0)),
    "$alpha": ("float", (1.0,)),
    "$phongboost": ("float", (1.0,)),
    "$phongexponent": ("float", (5.0,)),
    "$rimlightboost": ("float", (1.0,)),
    "$rimlightexponent": ("float", (4.0,)),
    "$envmapfresnel": ("float", (0.0,)),
    "$blendtintcoloroverbase": ("float", (0.0,)),
    "$frame": ("float", (0.0,)),
    "$bumpframe": ("float", (0.0,)),
}
MATRIX_VARS = ("$basetexturetransform", "$bumptransform", "$detailtexturetransform")
FRAME_VARS: Mapping[str, str] = {"$frame": "base", "$bumpframe": "bump"}  # frame var -> role
TRANSFORM_VARS: Mapping[str, str] = {"$basetexturetransform": "base", "$bumptransform": "bump"}
TEXTURE_VARS: Mapping[str, str] = {"$basetexture": "base", "$bumpmap": "bump"}


def fmt(x: float) -> str:
    """A float literal the simple-expression parser reads back exactly."""
    x = float(x)
    if math.isnan(x):
        return "0.0"
    if math.isinf(x):
        return "3.4e38" if x > 0 else "-3.4e38"
    return repr(x)


def _s(a: Scalar) -> str:
    return a if isinstance(a, str) else (f"({fmt(a)})" if a < 0 else fmt(a))


class _Ops:
    """Arithmetic that folds constants and otherwise writes simple-expression text."""

    def __init__(self, t: Scalar) -> None:
        self.t = t
        self.bindings: list[tuple[str, str]] = []

    def bind(self, a: Scalar, over: int = BIND_OVER) -> Scalar:
        """Name ``a`` when it is longer than ``over`` (pass a small ``over`` for an operand the
        expression repeats)."""
        if isinstance(a, str) and len(a) > over:
            name = f"v{len(self.bindings)}"
            self.bindings.append((name, a))
            return name
        return a

    def _op(self, a: Scalar, b: Scalar, sym: str, f: Callable[[float, float], float]) -> Scalar:
        if isinstance(a, float) and isinstance(b, float):
            return float(f(a, b))
        return f"({_s(a)} {sym} {_s(b)})"

    # identities (x + 0, x * 1, ...) are folded too: shorter drivers, same values
    def add(self, a: Scalar, b: Scalar) -> Scalar:
        if isinstance(b, float) and b == 0.0:
            return a
        if isinstance(a, float) and a == 0.0:
            return b
        return self._op(a, b, "+", lambda x, y: x + y)

    def sub(self, a: Scalar, b: Scalar) -> Scalar:
        if isinstance(b, float) and b == 0.0:
            return a
        return self._op(a, b, "-", lambda x, y: x - y)

    def mul(self, a: Scalar, b: Scalar) -> Scalar:
        if isinstance(b, float) and b == 1.0:
            return a
        if isinstance(a, float) and a == 1.0:
            return b
        return self._op(a, b, "*", lambda x, y: x * y)

    def div(self, a: Scalar, b: Scalar) -> Scalar:  # callers guard b != 0
        if isinstance(b, float) and b == 1.0:
            return a
        return self._op(a, b, "/", lambda x, y: x / y)

    def cmp(self, a: Scalar, b: Scalar, sym: str) -> Scalar:
        ops = {"!=": lambda x, y: x != y, "<": lambda x, y: x < y, ">=": lambda x, y: x >= y,
               ">": lambda x, y: x > y}
        return self._op(a, b, sym, lambda x, y: 1.0 if ops[sym](x, y) else 0.0)

    def any_(self, conds: list[Scalar]) -> Scalar:
        if any(isinstance(c, float) and c for c in conds):
            return 1.0
        rest = [c for c in conds if isinstance(c, str)]
        return ("(" + " or ".join(rest) + ")") if rest else 0.0

    def cond(self, c: Scalar, a: Scalar, b: Scalar) -> Scalar:
        if isinstance(c, float):
            return a if c else b
        return f"({_s(a)} if {c} else {_s(b)})"

    def fn(self, name: str, *args: Scalar) -> Scalar:
        if all(isinstance(a, float) for a in args):
            return float(_FUNCS[name](*args))
        return f"{name}({', '.join(_s(a) for a in args)})"


def _trunc(x: float) -> float:
    return float(math.trunc(x))


MIN_SINE_PERIOD = 1e-6

_FUNCS: Mapping[str, Callable[..., float]] = {
    "sin": math.sin, "cos": math.cos, "floor": math.floor, "trunc": _trunc, "fmod": math.fmod,
    "min": min, "max": max, "abs": abs, "pow": math.pow,
}
# what ``eval`` needs to run a translated expression the way Blender's evaluator does
EXPR_NAMESPACE: Mapping[str, object] = {**_FUNCS, "pi": math.pi, "__builtins__": {}}


@dataclass
class Var:
    """A material variable during the chain: kind is undefined/float/vector/matrix/texture.
    A matrix (texture transform) is held as (scale, s offset, t offset): all TextureScroll writes."""

    kind: str
    comps: tuple[Scalar, ...]

    def float_value(self) -> Scalar:  # IMaterialVar::GetFloatValue
        return self.comps[0] if self.kind in ("float", "vector") else 0.0

    def vec(self, n: int) -> list[Scalar]:  # GetVecValue(v, n): a float var reads as (x, x, x)
        if self.kind == "vector":
            return [self.comps[i] if i < len(self.comps) else 0.0 for i in range(n)]
        if self.kind == "float":
            return [self.comps[0]] * n
        return [0.0] * n


@dataclass
class Chain:
    """The result of running a material's proxies: final variable values and what was done."""

    values: dict[str, Var]
    written: list[str]  # variables some proxy wrote, in first-write order
    bindings: list[tuple[str, str]] = field(default_factory=list)  # (name, expression), in order
    notes: list[str] = field(default_factory=list)  # skipped proxies, approximations
    translated: list[str] = field(default_factory=list)  # proxy names run


_REF = re.compile(r"^\s*([^\[\s]+)\s*(?:\[\s*(-?\d+)[^\]]*\])?")
VECTOR_COMPONENTS = 4  # CMaterialVar holds at most 4 components; $var[i] must name one of them


def _check_refs(material: SourceMaterial, p: ProxySpec) -> None:
    """Refuse a ``$var[i]`` whose component is not 0..3 before anything is allocated for it
    (the engine indexes its 4-float vector without a check: out-of-range is undefined there)."""
    for key, value in p.params:
        m = _REF.match(value)
        if m is None or m.group(2) is None:
            continue
        digits = m.group(2)
        if len(digits.lstrip("-")) > 2 or not 0 <= int(digits) < VECTOR_COMPONENTS:
            shown = digits if len(digits) <= 20 else digits[:17] + "..."
            raise SourcePhongError(
                f"proxy {p.name}: {key} {m.group(1)}[{shown}]: component index outside "
                f"0..{VECTOR_COMPONENTS - 1} (a material variable has {VECTOR_COMPONENTS} components)",
                material.path, p.line,
            )
_NUM = re.compile(r"^\s*[-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?")


def _ref(text: str) -> tuple[str, int]:
    """``$var[2]`` -> ("$var", 2); no brackets -> component -1 (GetMaterialVariable)."""
    m = _REF.match(text)
    if not m:
        return text.strip().lower(), -1
    return m.group(1).lower(), int(m.group(2)) if m.group(2) is not None else -1


class _Run:
    def __init__(self, material: SourceMaterial, ops: _Ops, frame_counts: Mapping[str, int]):
        self.m = material
        self.ops = ops
        self.frame_counts = {k.lower(): v for k, v in frame_counts.items()}
        self.values: dict[str, Var] = {}
        self.written: list[str] = []
        self.notes: list[str] = []

    # --- variables ---
    def var(self, name: str) -> Var:
        if name not in self.values:
            self.values[name] = self._initial(name)
        return self.values[name]

    def _initial(self, name: str) -> Var:
        p = self.m.params.get(name)
        if name in MATRIX_VARS:
            return Var("matrix", (1.0, 0.0, 0.0))  # a VMT transform string: not parsed here
        if p is not None and p.source != "default":
            v = p.value
            if isinstance(v, tuple):
                return Var("vector", tuple(float(c) for c in v))
            if isinstance(v, (int, float)) and not isinstance(v, bool):
                return Var("float", (float(v),))
            return Var("texture", (0.0,))
        if name in SHADER_DEFAULTS:
            kind, comps = SHADER_DEFAULTS[name]
            return Var(kind, comps)
        if p is not None and isinstance(p.value, (int, float)):
            return Var("float", (float(p.value),))
        return Var("undefined", (0.0,))  # FindVar(create=true): a new, undefined variable

    def read(self, text: str) -> Scalar:  # GetMaterialFloat(var, comp)
        name, comp = _ref(text)
        v = self.var(name)
        if comp < 0:
            return v.float_value()
        if v.kind != "vector" or comp >= len(v.comps):
            return 0.0
        return v.comps[comp]

    def float_input(self, p: ProxySpec, key: str, default: float) -> Scalar:  # CFloatInput
        raw = p.get(key.lower())
        if raw is None:
            return default
        m = _NUM.match(raw)
        if m:  # sscanf("%f") reads a leading number
            return float(m.group(0))
        return self.read(raw)

    def write_float(self, target: str, x: Scalar) -> None:  # CResultProxy::SetFloatResult
        name, comp = _ref(target)
        v = self.var(name)
        x = self.ops.bind(x)
        if v.kind == "vector":
            if comp >= 0:
                comps = list(v.comps) + [0.0] * max(0, comp + 1 - len(v.comps))
                comps[comp] = x
                v = Var("vector", tuple(comps))
            else:
                v = Var("vector", (x,) * len(v.comps))
        else:
            v = Var("float", (x,))
        self._store(name, v)

    def write_vec(self, name: str, comps: list[Scalar]) -> None:
        self._store(name, Var("vector", tuple(self.ops.bind(c) for c in comps)))

    def _store(self, name: str, v: Var) -> None:
        self.values[name] = v
        if name not in self.written:
            self.written.append(name)

    def result_type(self, p: ProxySpec, srcs: list[str]) -> tuple[str, int]:
        """CFunctionProxy::ComputeResultType: ("vector", n) or ("float", 1)."""
        name, comp = _ref(p.get("resultvar", ""))
        r = self.var(name)
        if r.kind == "vector":
            return ("float", 1) if comp >= 0 else ("vector", len(r.comps))
        if r.kind == "undefined":
            for s in srcs:
                v = self.var(_ref(s)[0])
                if v.kind == "vector":
                    return "vector", len(v.comps)
                if v.kind != "undefined":
                    break
        return "float", 1

    def vec(self, text: str, n: int) -> list[Scalar]:
        return self.var(_ref(text)[0]).vec(n)

    # --- proxies: one method per engine proxy's OnBind ---
    def run(self, p: ProxySpec) -> bool:
        """Run one proxy; False when it is not translated or lacks a key it needs (noted)."""
        kind = p.name.lower()
        where = f"{self.m.path}:{p.line}: proxy {p.name}"
        if kind in _FUNCTION_PROXIES:
            return self._function(p, kind, where)
        steps: dict[str, Callable[[ProxySpec, str], bool]] = {
            "sine": self._sine,
            "linearramp": self._linear_ramp,
            "texturescroll": self._texture_scroll,
            "animatedtexture": self._animated_texture,
        }
        step = steps.get(kind)
        return step(p, where) if step is not None else False

    def _function(self, p: ProxySpec, kind: str, where: str) -> bool:
        """stdproxies' CFunctionProxy family: resultVar = f(srcVar1[, srcVar2]), per component
        when the result is a vector (ComputeResultType)."""
        result, s1, s2 = p.get("resultvar"), p.get("srcvar1"), p.get("srcvar2")
        unary = kind in ("equals", "clamp")
        if not result or not s1 or (not unary and not s2):
            self.notes.append(f"{where}: needs resultVar, srcVar1{'' if unary else ', srcVar2'}: skipped")
            return False
        srcs = [s1, s2] if s2 else [s1]
        rtype, n = self.result_type(p, srcs)
        o = self.ops
        if kind == "clamp":
            lo, hi = self.float_input(p, "min", 0.0), self.float_input(p, "max", 1.0)
            lo, hi = o.fn("min", lo, hi), o.fn("max", lo, hi)  # swapped when min > max
            self._apply(result, rtype, n, lambda x: o.fn("min", o.fn("max", x, lo), hi), s1)
        elif kind == "equals":
            self._apply(result, rtype, n, lambda x: x, s1)
        elif kind == "selectfirstifnonzero":
            self._select_first(result, rtype, n, *srcs)
        else:
            self._apply(result, rtype, n, self._binop(kind), *srcs)
        return True

    def _apply(self, result: str, rtype: str, n: int, f: Callable[..., Scalar], *srcs: str) -> None:
        """Write ``f`` of the sources: component-wise for a vector result, else of their floats."""
        if rtype == "vector":
            columns = [self.vec(s, n) for s in srcs]
            self.write_vec(_ref(result)[0], [f(*xs) for xs in zip(*columns, strict=True)])
        else:
            self.write_float(result, f(*(self.read(s) for s in srcs)))

    def _select_first(self, result: str, rtype: str, n: int, s1: str, s2: str) -> None:
        """CSelectFirstIfNonZeroProxy: srcVar1 unless it is zero, else srcVar2."""
        o = self.ops
        if rtype == "vector":
            a, b = [o.bind(c, over=24) for c in self.vec(s1, n)], self.vec(s2, n)
            # Vector::IsZero(0.01) looks at x, y, z
            nz = o.any_([o.cmp(o.fn("abs", c), 0.01, ">=") for c in (a + [0.0] * 3)[:3]])
            self.write_vec(_ref(result)[0], [o.cond(nz, x, y) for x, y in zip(a, b, strict=True)])
        else:
            x, y = o.bind(self.read(s1), over=24), self.read(s2)
            self.write_float(result, o.cond(o.cmp(x, 0.0, "!="), x, y))

    def _binop(self, kind: str) -> Callable[[Scalar, Scalar], Scalar]:
        """Add, Subtract, Multiply or Divide on two scalars."""
        o = self.ops
        if kind == "add":
            return o.add
        if kind == "subtract":
            return o.sub
        if kind == "multiply":
            return o.mul

        def divide(x: Scalar, y: Scalar) -> Scalar:  # x / y, or x where y == 0 (the float case)
            if isinstance(y, float):
                return o.div(x, y) if y != 0 else x
            x, y = o.bind(x, over=24), o.bind(y, over=24)
            return o.cond(o.cmp(y, 0.0, "!="), o.div(x, y), x)

        return divide

    def _sine(self, p: ProxySpec, where: str) -> bool:  # stdproxies CSineProxy::OnBind
        o, t, result = self.ops, self.ops.t, p.get("resultvar")
        if not result:
            self.notes.append(f"{where}: no resultVar: skipped")
            return False
        period = self.float_input(p, "sineperiod", 1.0)
        mx, mn = self.float_input(p, "sinemax", 1.0), self.float_input(p, "sinemin", 0.0)
        off = self.float_input(p, "timeoffset", 0.0)
        # A period of 0 means 1 in the engine; we also treat |period| < 1e-6 s (far below one
        # frame, where 2πt/period overflows to inf and sin() to NaN) as 1, so values stay finite.
        period = o.cond(o.cmp(o.fn("abs", period), MIN_SINE_PERIOD, ">="), period, 1.0)
        phase = o.div(o.mul(2.0 * math.pi, o.sub(t, off)), period) if not (
            isinstance(period, float) and period == 0) else 0.0
        unit = o.add(o.mul(o.fn("sin", phase), 0.5), 0.5)
        self.write_float(result, o.add(o.mul(o.sub(mx, mn), unit), mn))
        return True

    def _linear_ramp(self, p: ProxySpec, where: str) -> bool:  # CLinearRampProxy: rate * t + initialValue
        o, result = self.ops, p.get("resultvar")
        if not result:
            self.notes.append(f"{where}: no resultVar: skipped")
            return False
        rate, init = self.float_input(p, "rate", 1.0), self.float_input(p, "initialvalue", 0.0)
        self.write_float(result, o.add(o.mul(rate, o.t), init))
        return True

    def _texture_scroll(self, p: ProxySpec, where: str) -> bool:  # CTextureScrollMaterialProxy::OnBind
        o, t, target = self.ops, self.ops.t, p.get("texturescrollvar")
        if not target:
            self.notes.append(f"{where}: no textureScrollVar: skipped")
            return False
        rate = self.float_input(p, "texturescrollrate", 1.0)
        angle = self.float_input(p, "texturescrollangle", 0.0)
        scale = self.float_input(p, "texturescale", 1.0)
        rad = o.mul(angle, math.pi / 180.0)
        # "make sure we are positive" then "in a [0,1] range": x - floor(x) for any sign
        s_off = o.bind(o.mul(o.mul(t, o.fn("cos", rad)), rate))
        t_off = o.bind(o.mul(o.mul(t, o.fn("sin", rad)), rate))
        s_off = o.sub(s_off, o.fn("floor", s_off))
        t_off = o.sub(t_off, o.fn("floor", t_off))
        name = _ref(target)[0]
        if self.var(name).kind == "matrix" or name.endswith("transform"):
            self._store(name, Var("matrix", (o.bind(scale), o.bind(s_off), o.bind(t_off))))
        else:
            self.write_vec(name, [s_off, t_off, 0.0])
        return True

    def _animated_texture(self, p: ProxySpec, where: str) -> bool:
        """CBaseAnimatedTextureProxy::OnBind (start time 0)."""
        o = self.ops
        tex, frame_var = p.get("animatedtexturevar"), p.get("animatedtextureframenumvar")
        if not tex or not frame_var:
            self.notes.append(f"{where}: needs animatedTextureVar and animatedTextureFrameNumVar: skipped")
            return False
        count = self.frame_counts.get(_ref(tex)[0])
        if not count:
            self.notes.append(f"{where}: {tex} has no loaded frames: skipped")
            return False
        raw_rate = p.get("animatedtextureframerate")
        m = _NUM.match(raw_rate) if raw_rate is not None else None
        rate = float(m.group(0)) if m else 15.0  # KeyValues::GetFloat, default 15
        nowrap = p.get("animationnowrap", "0").strip() not in ("", "0")
        frame = o.fn("trunc", o.mul(rate, o.fn("max", o.t, 0.0)))  # (int)(rate * deltaTime)
        frame = o.fn("min", frame, float(count - 1)) if nowrap else o.fn("fmod", frame, float(count))
        self._store(_ref(frame_var)[0], Var("float", (o.bind(frame),)))  # SetIntValue
        return True


_FUNCTION_PROXIES = ("add", "subtract", "multiply", "divide", "selectfirstifnonzero", "equals", "clamp")


def run_chain(material: SourceMaterial, t: Scalar, frame_counts: Mapping[str, int] = {}) -> Chain:
    ops = _Ops(t)
    r = _Run(material, ops, frame_counts)
    done = []
    # variables an untranslated proxy writes have unknown values: what reads them keeps its
    # static value (a black $color from an unrun "YellowLevel" would be worse than no animation)
    unknown: dict[str, str] = {}
    for p in material.proxies:
        _check_refs(material, p)
        outs = [_ref(v)[0] for k, v in p.params if k in _RESULT_KEYS]
        if p.name.lower() not in TRANSLATED:
            unknown.update((o, p.name) for o in outs)
            continue
        reads = [_ref(v)[0] for k, v in p.params if k not in _RESULT_KEYS and v.strip().startswith("$")]
        bad = [n for n in reads if n in unknown]
        if bad:
            unknown.update((o, unknown[bad[0]]) for o in outs)
            r.notes.append(f"{material.path}:{p.line}: proxy {p.name} reads {bad[0]}, written by the "
                           f"unsupported proxy {unknown[bad[0]]}: not animated")
            continue
        if r.run(p):
            done.append(p.name)
            for o in outs:
                unknown.pop(o, None)
    written = [w for w in r.written if w not in unknown]
    return Chain(r.values, written, ops.bindings, r.notes, done)


_RESULT_KEYS = ("resultvar", "texturescrollvar", "animatedtextureframenumvar")


def time_expr(fps: float) -> str:
    return f"(frame / {fmt(fps)})"


def translate(material: SourceMaterial, fps: float, frame_counts: Mapping[str, int] = {}) -> Chain:
    """The proxy chain as simple expressions in ``frame`` (time t = frame / fps)."""
    if not fps > 0:
        raise ValueError(f"fps must be > 0, got {fps!r}")
    return run_chain(material, time_expr(fps), frame_counts)


def evaluate(material: SourceMaterial, t: float, frame_counts: Mapping[str, int] = {}) -> dict[str, Var]:
    """Reference: every variable's value after the chain ran at time ``t`` seconds."""
    return run_chain(material, float(t), frame_counts).values


def eval_expr(expr: Scalar, frame: float, bindings: Sequence[tuple[str, str]] = ()) -> float:
    """Evaluate a translated expression as Blender would (for tests and the CLI)."""
    if isinstance(expr, float):
        return expr
    ns = dict(EXPR_NAMESPACE, frame=float(frame))
    for name, e in bindings:
        ns[name] = float(eval(e, ns))  # our own arithmetic strings, no builtins
    return float(eval(expr, ns))


# --- what the group node and image nodes show (spec §2.8 M, §2.14) ---

def gamma_table_expr(o: _Ops, x: Scalar) -> Scalar:
    """resolve.gamma_to_linear_table as an expression (round -> floor(x + 0.5))."""
    if isinstance(x, float):
        return (1.0 if x >= 0.95 else 0.0 if x < 0.0 else (math.floor(x * 255.0 + 0.5) / 255.0) ** 2.2) \
            if x <= 1.0 else x
    x = o.bind(x, over=8)  # used four times
    q = o.fn("pow", o.div(o.fn("floor", o.add(o.mul(x, 255.0), 0.5)), 255.0), 2.2)
    return o.cond(o.cmp(x, 1.0, ">"), x, o.cond(o.cmp(x, 0.95, ">="), 1.0, o.cond(o.cmp(x, 0.0, "<"), 0.0, q)))


@dataclass
class Targets:
    inputs: dict[str, tuple[Scalar, ...]]  # group input name -> components
    transforms: dict[str, tuple[Scalar, Scalar, Scalar]]  # role -> (scale, s offset, t offset)
    frames: dict[str, Scalar]  # role -> frame index
    bindings: list[tuple[str, str]]
    notes: list[str]


_SCALAR_INPUTS = {
    "$phongboost": "Phong Boost", "$phongexponent": "Phong Exponent",
    "$phongexponentfactor": "Phong Exponent Factor", "$rimlightboost": "Rim Boost",
    "$envmapfresnel": "Envmap Fresnel", "$blendtintcoloroverbase": "Blend Tint Over Base",
}
_VECTOR_INPUTS = {"$phongfresnelranges": "Fresnel Ranges", "$phongtint": "Phong Tint",
                  "$envmaptint": "Envmap Tint", "$selfillumtint": "Selfillum Tint"}


def targets(material: SourceMaterial, chain: Chain, t: Scalar) -> Targets:
    """Map the written variables onto the group's inputs and the image nodes.

    ``t`` must be what the chain was run with (bindings made here continue its numbering)."""
    o = _Ops(t)
    o.bindings = list(chain.bindings)
    vals, notes = chain.values, list(chain.notes)
    inputs: dict[str, tuple[Scalar, ...]] = {}
    transforms: dict[str, tuple[Scalar, Scalar, Scalar]] = {}
    frames: dict[str, Scalar] = {}
    for name in chain.written:
        v = vals[name]
        if name in _SCALAR_INPUTS:
            inputs[_SCALAR_INPUTS[name]] = (v.float_value(),)
        elif name == "$rimlightexponent":
            inputs["Rim Exponent"] = (o.bind(o.fn("max", v.float_value(), 1.0)),)
        elif name == "$alpha":
            inputs["Alpha"] = (o.bind(o.fn("min", o.fn("max", v.float_value(), 0.0), 1.0)),)
        elif name in _VECTOR_INPUTS:
            comps = tuple(v.vec(3))
            inputs[_VECTOR_INPUTS[name]] = comps
            if name == "$phongfresnelranges":
                inputs["Fresnel"] = (comps[1],)
        elif name in ("$color", "$color2"):
            if "Color" in inputs:
                continue
            c1 = (vals.get("$color") or _Run(material, o, {})._initial("$color")).vec(3)
            c2 = (vals.get("$color2") or _Run(material, o, {})._initial("$color2")).vec(3)
            inputs["Color"] = tuple(o.bind(gamma_table_expr(o, o.mul(a, b))) for a, b in zip(c1, c2, strict=True))
        elif name in TRANSFORM_VARS and v.kind == "matrix":
            scale, s_off, t_off = v.comps  # a matrix var is (scale, s offset, t offset)
            transforms[TRANSFORM_VARS[name]] = (scale, s_off, t_off)
        elif name in FRAME_VARS:
            frames[FRAME_VARS[name]] = v.float_value()
        elif name.startswith("$"):
            if name in material.params or name in SHADER_DEFAULTS or name in MATRIX_VARS:
                notes.append(f"proxies write {name}: no live input in Blender for it (not animated)")
    return Targets(inputs, transforms, frames, o.bindings, notes)


def reference_targets(material: SourceMaterial, t: float, frame_counts: Mapping[str, int] = {}) -> Targets:
    """``targets`` evaluated numerically at time ``t`` (all components are floats)."""
    return targets(material, run_chain(material, float(t), frame_counts), float(t))
