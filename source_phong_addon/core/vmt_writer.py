"""Edited "Source Phong" group inputs back to VMT text: the original file, patched.

Only what changed is written, and nothing else is touched: textures, proxies, unknown keys,
comments, fallback blocks and the layout stay as the file has them. Each changed group input is
mapped back to the ``$parameter`` that feeds it through the parameter table
(``core.param_table``: each row names its group input); the few inputs that are computed from
a parameter (the exponent of ``$phongexponentfactor``, the middle Fresnel range, the
self-illumination Fresnel constants, ``$color``'s gamma table) are inverted here.

Where the new value goes (vmt_semantics.md "Which assignment wins", "Patch materials"): the key
whose assignment the engine uses (``EffectiveVar.node``: the first plain key, a fallback block's
key, or the conditional key that replaced it) gets its value token rewritten in place when it is
in this file; otherwise the key is added first in the material's block (the first duplicate
wins), or for a ``patch`` material in its ``insert`` block (created when absent), which
overwrites what the included material says.

``$color`` passes through the engine's GammaToLinear table (spec §2.14): 256 entries, so only
``(k/255)^2.2`` (k < 243), 1 and values above 1 re-import exactly; any other edit is written as
the nearest entry, off by at most half the gap to its neighbour (``color_error_bound``).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from .errors import SourcePhongError
from .keyvalues import _TOKEN, decode, parse
from .param_table import PARAMETERS
from .params import SourceMaterial
from .resolve import gamma_to_linear_table
from .vmt import EvaluatedMaterial

__all__ = [
    "VMTPatch",
    "color_error_bound",
    "export_vmt",
    "format_value",
    "inverse_color",
    "parameters_for_inputs",
    "patch_vmt",
]

InputValue = float | Sequence[float]
# Inputs fed by a table row's value as it is (spec §1.1 rows of core.param_table), by name.
_DIRECT: dict[str, str] = {
    p.group_input: p.name for p in PARAMETERS
    if p.group_input and p.type in ("float", "vec3", "bool") and p.group_input not in ("Color", "Phong Exponent")
}
_DIRECT["Luminance Phong Mask"] = "$basemapluminancephongmask"  # spec §6, a float lerp
_DIRECT["Detail Blend Factor"] = "$detailblendfactor"  # spec §2.9
_VEC3 = frozenset(p.name for p in PARAMETERS if p.type == "vec3")
# The GammaToLinear table's outputs below 1 (spec §2.14: index k, k/255 < 0.95) and 1 itself.
_TABLE = np.array(sorted({gamma_to_linear_table(k / 255.0) for k in range(256)}), dtype=np.float64)


@dataclass
class VMTPatch:
    """What ``parameters_for_inputs`` made of the edits: $parameter -> VMT text, and a line for
    each edited input that no parameter can carry (it will not survive a re-import as edited)."""

    values: dict[str, str] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)


def format_value(value: InputValue) -> str:
    """A group input's value as VMT text that reads back to the same float32 (the socket's type):
    each component in float32's shortest round-trip form; three components as ``[r g b]``."""
    def one(v: float) -> str:
        text = str(np.float32(v))
        return text[:-2] if text.endswith(".0") else text

    if isinstance(value, (int, float)):
        return one(float(value))
    return "[" + " ".join(one(float(v)) for v in list(value)[:3]) + "]"


def inverse_color(linear: float, color2: float = 1.0) -> float:
    """A ``$color`` component whose GammaToLinear(``$color`` × ``$color2``) is the table entry
    nearest ``linear`` (spec §2.14); above 1 the table passes the product through unchanged."""
    if linear > 1.0:
        return linear / color2 if color2 else linear
    target = _TABLE[int(np.argmin(np.abs(_TABLE - linear)))]
    if target >= 1.0:
        product = 1.0
    else:
        product = round(target ** (1 / 2.2) * 255.0) / 255.0  # the table's own index, k / 255
    return product / color2 if color2 else product


def color_error_bound(linear: float) -> float:
    """How far a re-imported ``$color`` component can be from an edited ``linear`` value: half
    the gap between the two table entries around it (0 on an entry and above 1)."""
    if linear > 1.0:
        return 0.0
    if linear <= _TABLE[0]:
        return float(_TABLE[0] - linear)
    lo = float(_TABLE[_TABLE <= linear].max())
    hi = float(_TABLE[_TABLE >= linear].min())
    return (hi - lo) / 2.0


def _vec(value: InputValue) -> list[float]:
    return [float(v) for v in (value if not isinstance(value, (int, float)) else (value,) * 3)][:3]


def _var_vec3(evaluated: EvaluatedMaterial, name: str, default: tuple[float, float, float]) -> tuple[float, ...]:
    var = evaluated.get(name)
    return var.value.vec3() if var is not None else default


def parameters_for_inputs(
    material: SourceMaterial, evaluated: EvaluatedMaterial, inputs: Mapping[str, InputValue]
) -> VMTPatch:
    """The ``$parameters`` (as VMT text) that make a re-import set each edited group input in
    ``inputs`` (socket name -> value) to that value. ``material`` / ``evaluated``: the VMT as
    read (which exponent rule applies, ``$color2``, the Fresnel ranges not edited)."""
    out = VMTPatch()
    for name, value in inputs.items():
        if name in _DIRECT:
            param = _DIRECT[name]
            if name == "Phong Boost" and not material.phong:
                out.notes.append("Phong Boost: the material is not on the skin (Phong) path (spec §0), "
                                 "so the engine draws no specular whatever $phongboost says")
                continue
            out.values[param] = format_value(_vec(value) if param in _VEC3 else float(_first(value)))
            clamped = _clamped(param, value)
            if clamped:
                out.notes.append(f"{name}: {clamped}; a re-import reads it so")
        elif name == "Phong Exponent":
            factor = material.exponent.source == "factor" or material.exponent.factor != 0.0
            if factor and not material.fastpath:  # no exponent texture: k = 1 + factor (spec §2.5)
                out.values["$phongexponentfactor"] = format_value(float(_first(value)) - 1.0)
            else:
                out.values["$phongexponent"] = format_value(float(_first(value)))
        elif name == "Fresnel":  # the middle of $phongfresnelranges (spec §2.3)
            ranges = list(material.fresnel_ranges)
            ranges[1] = float(_first(value))
            out.values["$phongfresnelranges"] = format_value(ranges)
        elif name == "Color":
            c2 = _var_vec3(evaluated, "$color2", (1.0, 1.0, 1.0))
            if any(c == 0.0 for c in c2):  # a zero $color2 component hides any $color: it becomes 1
                c2 = tuple(c if c != 0.0 else 1.0 for c in c2)
                out.values["$color2"] = format_value(c2)
            out.values["$color"] = format_value([inverse_color(v, c2[i]) for i, v in enumerate(_vec(value))])
        elif name in ("Selfillum Fresnel", "Selfillum Brightness"):
            _selfillum_fresnel(material, inputs, out)
        else:
            out.notes.append(f"{name}: no $parameter feeds it (a profile constant or a texture); not written")
    return out


def _clamped(param: str, value: InputValue) -> str:
    """What the engine does to ``value`` of ``param`` that the group input does not (the table's
    clamp column), or "" when it reads the value as written."""
    if param == "$rimlightexponent" and _first(value) < 1.0:
        return "the engine uses max($rimlightexponent, 1) (spec §2.10)"
    if param == "$alpha" and not 0.0 <= _first(value) <= 1.0:
        return "the engine clamps $alpha to [0, 1] (spec §2.8)"
    if param == "$phongtint" and not any(_vec(value)):
        return "$phongtint [0 0 0] means unset: no tint (spec §1.1)"
    return ""


def _first(value: InputValue) -> float:
    return float(value) if isinstance(value, (int, float)) else float(list(value)[0])


def _selfillum_fresnel(material: SourceMaterial, inputs: Mapping[str, InputValue], out: VMTPatch) -> None:
    """spec §2.9: the group gets bias = min / max, scale = 1 - bias and brightness = max from
    $selfillumfresnelminmaxexp (min, max, exp); the edited ones go back through the same rule."""
    lo, hi, exponent = (float(v) for v in material.selfillum.fresnel_min_max_exp) if material.selfillum else (0, 1, 1)
    bias = lo / hi if hi != 0.0 else 0.0
    if "Selfillum Brightness" in inputs:
        hi = _first(inputs["Selfillum Brightness"])
    if "Selfillum Fresnel" in inputs:
        bias, scale, exponent = _vec(inputs["Selfillum Fresnel"])
        if abs(scale - (1.0 - bias)) > 2**-20:  # the two float32 sockets written by the build agree to this
            out.notes.append("Selfillum Fresnel: the engine's scale is 1 - bias (spec §2.9); written from the bias")
    out.values["$selfillumfresnelminmaxexp"] = format_value([bias * hi, hi, exponent])


def _normalised(text: str) -> str:
    """The text as ``keyvalues.parse`` reads positions in it (NUL cut, every line end a LF)."""
    nul = text.find("\x00")
    if nul >= 0:
        text = text[:nul]
    return text.replace("\r\n", "\n").replace("\r", "\n")


def _offset(text: str, line: int, column: int) -> int:
    start = 0
    for _ in range(line - 1):
        start = text.index("\n", start) + 1
    return start + column - 1


def _tokens_from(text: str, pos: int):
    """(start, end, kind) of the tokens from ``pos`` on, as ``keyvalues`` scans them."""
    for m in _TOKEN.finditer(text, pos):
        if m.lastgroup not in ("ws", "lc", "bc"):
            yield m.start(), m.end(), m.lastgroup


def _value_span(text: str, line: int, column: int) -> tuple[int, int]:
    """Where the value of the leaf key at (line, column) is written."""
    toks = _tokens_from(text, _offset(text, line, column))
    next(toks)  # the key itself
    start, end, _ = next(toks)
    return start, end


def _block_open(text: str, line: int, column: int, path: str = "") -> int:
    """The offset just after the ``{`` of the block whose key is at (line, column)."""
    for _start, end, kind in _tokens_from(text, _offset(text, line, column)):
        if kind == "br":
            return end
    raise SourcePhongError("expected '{' after the block's key", path, line, column)


def patch_vmt(data: bytes, path: str, evaluated: EvaluatedMaterial, values: Mapping[str, str]) -> str:
    """The text of the VMT at ``path`` (its bytes ``data``; ``evaluated``: it as read with that
    ``path``) with each ``$parameter`` in ``values`` set to its VMT text (where: see the module
    docstring). Line ends are kept (LF or CRLF); the text is otherwise unchanged."""
    original = decode(data)
    text = _normalised(original)
    edits: list[tuple[int, int, str]] = []  # (start, end, replacement), applied back to front
    added: list[str] = []
    for name, value in values.items():
        var = evaluated.get(name)
        node = var.node if var is not None else None
        if node is not None and node.file == path and node.text is not None:
            start, end = _value_span(text, node.line, node.column)
            edits.append((start, end, f'"{value}"'))
        else:
            added.append(f'"{name}" "{value}"')
    if added:
        at, indent, before, after = _insert_point(text, path)
        edits.append((at, at, before + "".join(f"\n{indent}{line}" for line in added) + after))
    for start, end, new in sorted(edits, reverse=True):
        text = text[:start] + new + text[end:]
    return text.replace("\n", "\r\n") if "\r\n" in original else text


def _insert_point(text: str, path: str) -> tuple[int, str, str, str]:
    """Where new keys go, their indent and what wraps them: after the ``{`` of the material's
    block, or of a patch's ``insert`` block (one is written when the patch has none)."""
    doc = parse(text, path)
    block = next((r for r in doc.roots if r.is_block), None)
    if block is None:
        raise SourcePhongError("no material block to add keys to", path)
    opening = _block_open(text, block.line, block.column, path)
    if block.name != "patch":
        return opening, "\t", "", ""
    insert = block.find("insert")
    if insert is not None and insert.is_block:
        return _block_open(text, insert.line, insert.column, path), "\t\t", "", ""
    return opening, "\t\t", '\n\t"insert"\n\t{', "\n\t}"


def export_vmt(
    path: str, inputs: Mapping[str, InputValue], *, fs=None, profile: str = "sdk2013-mp", data: bytes | None = None
) -> tuple[str, VMTPatch]:
    """The VMT at ``path`` (or its bytes ``data``, e.g. from a VPK; includes through ``fs``) with
    the edited group ``inputs`` (socket name -> value) written back; and what was written."""
    from pathlib import Path

    from .resolve import resolve
    from .vmt import read_vmt

    if data is None:
        data = Path(path).read_bytes()
    evaluated = read_vmt(path, fs=fs, profile=profile, data=data)
    material = resolve(evaluated, fs)
    written = parameters_for_inputs(material, evaluated, inputs)
    return patch_vmt(data, str(path), evaluated, written.values), written
