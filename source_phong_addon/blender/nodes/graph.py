"""A tiny node-graph builder that folds constants while it builds.

Every operation takes *values*: a Python float, a 3-tuple, or a node socket. When all operands
are Python constants the result is computed here and no node is made (the engine's compiler
does the same with its static combos); otherwise one Math / Vector Math node is added. The
builder only uses node types that exist unchanged in Blender 4.2 .. 5.0.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

Scalar = float
Vec3 = tuple[float, float, float]
Value = float | tuple | Any  # Any: a bpy NodeSocket

_SCALAR_OPS: dict[str, Callable[..., float]] = {
    "ADD": lambda a, b: a + b,
    "SUBTRACT": lambda a, b: a - b,
    "MULTIPLY": lambda a, b: a * b,
    "DIVIDE": lambda a, b: a / b if b != 0 else 0.0,  # Blender's safe divide
    "POWER": lambda a, b: _blender_pow(a, b),
    "MAXIMUM": max,
    "MINIMUM": min,
    "GREATER_THAN": lambda a, b: 1.0 if a > b else 0.0,
    "LESS_THAN": lambda a, b: 1.0 if a < b else 0.0,
    "SQRT": lambda a: math.sqrt(a) if a > 0 else 0.0,
}


def _blender_pow(a: float, b: float) -> float:
    """Math POWER in both engines (blender_headless.md): 0^k>0 = 0, 0^0 = 1, 0^<0 = 0."""
    if a == 0.0:
        return 1.0 if b == 0.0 else 0.0
    if a < 0.0 and b != int(b):
        return 0.0
    return a**b


def is_const(v: Value) -> bool:
    return isinstance(v, (int, float, tuple))


def _is_end(t: Value) -> bool:
    """A lerp factor of exactly 0 or 1: the lerp is one of its ends, no node."""
    return is_const(t) and not isinstance(t, tuple) and t in (0.0, 1.0)


def _vec(v: Value) -> Value:
    if isinstance(v, (int, float)):
        return (float(v),) * 3
    return v


class Graph:
    """Builds nodes into ``tree`` (a node tree), folding constant sub-expressions."""

    def __init__(self, tree: Any):
        self.tree = tree
        self.nodes = tree.nodes
        self.links = tree.links
        self._column = 0

    # --- plumbing ---------------------------------------------------------------------------
    def node(self, bl_idname: str, **props: Any) -> Any:
        n = self.nodes.new(bl_idname)
        for key, value in props.items():
            if getattr(n, key) != value:  # every RNA set runs the tree's update: skip no-ops
                setattr(n, key, value)
        self._column += 1
        n.location = (200.0 * (self._column // 12), -160.0 * (self._column % 12))
        return n

    def feed(self, socket: Any, value: Value) -> None:
        """Link ``value`` into ``socket`` or set its default."""
        if is_const(value):
            current = socket.default_value
            if isinstance(value, tuple):
                n = len(current)
                value = tuple(value[:n]) + (1.0,) * (n - len(value))
                if tuple(current) != value:  # every RNA set runs the tree's update: skip no-ops
                    socket.default_value = value
            elif current != float(value):
                socket.default_value = float(value)
        else:
            self.links.new(value, socket)

    # --- scalar math ------------------------------------------------------------------------
    def math(self, op: str, a: Value, b: Value = 0.0, clamp: bool = False) -> Value:
        if is_const(a) and is_const(b):
            r = _SCALAR_OPS[op](float(a), float(b)) if op != "SQRT" else _SCALAR_OPS[op](float(a))
            return min(max(r, 0.0), 1.0) if clamp else r
        n = self.node("ShaderNodeMath", operation=op, use_clamp=clamp)
        self.feed(n.inputs[0], a)
        self.feed(n.inputs[1], b)
        return n.outputs[0]

    def madd(self, a: Value, b: Value, c: Value, clamp: bool = False) -> Value:
        """a * b + c in one Math node (MULTIPLY_ADD); ``clamp`` saturates the result."""
        if is_const(a) and is_const(b) and is_const(c):
            r = float(a) * float(b) + float(c)
            return min(max(r, 0.0), 1.0) if clamp else r
        n = self.node("ShaderNodeMath", operation="MULTIPLY_ADD", use_clamp=clamp)
        for i, v in enumerate((a, b, c)):
            self.feed(n.inputs[i], v)
        return n.outputs[0]

    def add(self, a: Value, b: Value) -> Value:
        if is_const(a) and a == 0.0:
            return b
        if is_const(b) and b == 0.0:
            return a
        return self.math("ADD", a, b)

    def sub(self, a: Value, b: Value, clamp: bool = False) -> Value:
        if is_const(b) and b == 0.0 and not clamp:
            return a
        return self.math("SUBTRACT", a, b, clamp)

    def mul(self, a: Value, b: Value, clamp: bool = False) -> Value:
        if not clamp:
            if is_const(a) and a == 1.0:
                return b
            if is_const(b) and b == 1.0:
                return a
            if (is_const(a) and a == 0.0) or (is_const(b) and b == 0.0):
                return 0.0
        return self.math("MULTIPLY", a, b, clamp)

    def saturate(self, a: Value) -> Value:
        if is_const(a):
            return min(max(float(a), 0.0), 1.0)
        return self.math("MULTIPLY", a, 1.0, clamp=True)

    def lerp(self, a: Value, b: Value, t: Value) -> Value:
        """(1 - t) a + t b, scalar: one Mix node (Cycles' SVM cost grows with the node count)."""
        if _is_end(t):
            return a if t == 0.0 else b
        if is_const(a) and is_const(b) and is_const(t):
            return float(a) + (float(b) - float(a)) * float(t)
        n = self.node("ShaderNodeMix", data_type="FLOAT", clamp_factor=False)
        self.feed(n.inputs[0], t)
        self.feed(n.inputs[2], a)
        self.feed(n.inputs[3], b)
        return n.outputs[0]

    # --- vector math ------------------------------------------------------------------------
    def vmath(self, op: str, a: Value, b: Value = (0.0, 0.0, 0.0), scale: Value = 1.0) -> Value:
        a, b = _vec(a), _vec(b)
        if is_const(a) and is_const(b) and is_const(scale):
            return _fold_vector(op, a, b, float(scale))
        n = self.node("ShaderNodeVectorMath", operation=op)
        self.feed(n.inputs[0], a)
        self.feed(n.inputs[1], b)
        if op == "SCALE":
            self.feed(n.inputs[3], scale)
        out = n.outputs[1] if op in ("DOT_PRODUCT", "LENGTH", "DISTANCE") else n.outputs[0]
        return out

    def vadd(self, a: Value, b: Value) -> Value:
        if is_const(a) and tuple(_vec(a)) == (0.0, 0.0, 0.0):
            return b
        if is_const(b) and tuple(_vec(b)) == (0.0, 0.0, 0.0):
            return a
        return self.vmath("ADD", a, b)

    def vmul(self, a: Value, b: Value) -> Value:
        """Component-wise product; a scalar operand becomes a Scale."""
        for x, y in ((a, b), (b, a)):
            if is_const(x) and tuple(_vec(x)) == (1.0, 1.0, 1.0):
                if self.is_scalar(y) and not self.is_scalar(x):  # white * s is a vector (s, s, s)
                    return _vec(y) if is_const(y) else self.vscale((1.0, 1.0, 1.0), y)
                return y
            if is_const(x) and tuple(_vec(x)) == (0.0, 0.0, 0.0):
                return (0.0, 0.0, 0.0)
        if self.is_scalar(a) and not self.is_scalar(b):
            return self.vscale(b, a)
        if self.is_scalar(b) and not self.is_scalar(a):
            return self.vscale(a, b)
        if is_const(a) and is_const(b):
            return self.vmath("MULTIPLY", a, b)
        # 0 + f (b - 0) per channel: a Mix node costs Cycles' SVM about a quarter of a Vector Math node
        n = self.node("ShaderNodeMix", data_type="VECTOR", factor_mode="NON_UNIFORM", clamp_factor=False)
        self.feed(n.inputs[1], _vec(a))
        self.feed(n.inputs[4], (0.0, 0.0, 0.0))
        self.feed(n.inputs[5], _vec(b))
        return n.outputs[1]

    def vscale(self, v: Value, s: Value) -> Value:
        """v * s as a Mix from black (t = s, unclamped): exact, and ~4x cheaper than a Vector Math
        SCALE in Cycles' SVM (benchmarks/bench_nodes.py)."""
        if is_const(s) and s == 1.0:
            return v
        if is_const(s) and s == 0.0:
            return (0.0, 0.0, 0.0)
        if is_const(v) and is_const(s):
            return _fold_vector("SCALE", _vec(v), (0.0, 0.0, 0.0), float(s))
        n = self.node("ShaderNodeMix", data_type="VECTOR", clamp_factor=False)
        self.feed(n.inputs[0], s)
        self.feed(n.inputs[4], (0.0, 0.0, 0.0))
        self.feed(n.inputs[5], _vec(v))
        return n.outputs[1]

    def dot(self, a: Value, b: Value) -> Value:
        return self.vmath("DOT_PRODUCT", a, b)

    def vlerp(self, a: Value, b: Value, t: Value) -> Value:
        """a + (b - a) t with a scalar t."""
        if _is_end(t):
            return a if t == 0.0 else b
        if is_const(a) and is_const(b) and is_const(t):
            return tuple(x + (y - x) * float(t) for x, y in zip(_vec(a), _vec(b), strict=True))
        n = self.node("ShaderNodeMix", data_type="VECTOR", clamp_factor=False)  # one node, not three
        self.feed(n.inputs[0], t)
        self.feed(n.inputs[4], _vec(a))
        self.feed(n.inputs[5], _vec(b))
        return n.outputs[1]

    def separate(self, v: Value) -> tuple[Value, Value, Value]:
        if is_const(v):
            x, y, z = _vec(v)
            return x, y, z
        n = self.node("ShaderNodeSeparateXYZ")
        self.links.new(v, n.inputs[0])
        return n.outputs[0], n.outputs[1], n.outputs[2]

    def combine(self, x: Value, y: Value, z: Value) -> Value:
        if is_const(x) and is_const(y) and is_const(z):
            return (float(x), float(y), float(z))
        n = self.node("ShaderNodeCombineXYZ")
        for i, c in enumerate((x, y, z)):
            self.feed(n.inputs[i], c)
        return n.outputs[0]

    @staticmethod
    def is_scalar(v: Value) -> bool:
        if isinstance(v, (int, float)):
            return True
        if isinstance(v, tuple):
            return False
        return v.type == "VALUE"


def _fold_vector(op: str, a: tuple, b: tuple, s: float) -> Value:
    if op == "ADD":
        return tuple(x + y for x, y in zip(a, b, strict=True))
    if op == "SUBTRACT":
        return tuple(x - y for x, y in zip(a, b, strict=True))
    if op == "MULTIPLY":
        return tuple(x * y for x, y in zip(a, b, strict=True))
    if op == "SCALE":
        return tuple(x * s for x in a)
    if op == "DOT_PRODUCT":
        return float(sum(x * y for x, y in zip(a, b, strict=True)))
    if op == "MAXIMUM":
        return tuple(max(x, y) for x, y in zip(a, b, strict=True))
    raise ValueError(f"no constant folding for vector {op}")
