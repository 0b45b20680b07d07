"""``source-phong inspect PATH.vmt``: what the engine's shader will use, and where it came from.

The JSON schema (``--json``) is documented in ``docs/inspect.md``.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path
from typing import Any

from .. import cli
from ..core.filesystem import GameFileSystem
from ..core.params import SourceMaterial
from ..core.resolve import apply_texture_rules, shader_model
from ..core.textures import MissingMode, TextureSet, load_texture_set

HELP = "show the engine-effective parameters, Phong constants and textures of a VMT"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from ..core.profiles import DEFAULT_PROFILE, PROFILES

    parser.add_argument("path", help="the .vmt file")
    parser.add_argument(
        "--root",
        action="append",
        default=[],
        metavar="DIR",
        help="a game/mod folder, materials folder or *_dir.vpk to search (repeatable)",
    )
    parser.add_argument("--game", metavar="DIR", help="a game folder with gameinfo.txt (its SearchPaths)")
    parser.add_argument(
        "--profile",
        default=DEFAULT_PROFILE,
        choices=sorted(PROFILES),
        help=f"engine branch and settings (default {DEFAULT_PROFILE})",
    )
    parser.add_argument(
        "--missing",
        default="error",
        choices=("error", "neutral"),
        help="what a missing texture binds: the engine's error texture (default) or the neutral stand-in",
    )


def _num(x: float) -> float | None:
    return None if isinstance(x, float) and (math.isnan(x) or math.isinf(x)) else x


def _jsonable(value: object) -> object:
    if isinstance(value, tuple):
        return [_num(float(c)) for c in value]
    if isinstance(value, float):
        return _num(value)
    return value


def texture_report(
    material: SourceMaterial, fs: GameFileSystem, missing: MissingMode = "error"
) -> tuple[list[dict[str, Any]], TextureSet]:
    """One entry per bound texture (role, path, found, format, size, file, stand_in), and the
    loaded set (its ``missing`` lists each missing file by role)."""
    loaded = load_texture_set(material, fs, missing=missing)
    absent = {m.role: m for m in loaded.missing}
    out = []
    for role, slot in material.textures.items():
        tex = loaded.textures[role]
        entry: dict[str, Any] = {"role": role, "path": slot.path, "colour_space": slot.colour_space}
        stand_in = absent[role].stand_in if role in absent else ("env_cubemap" if tex.stand_in else None)
        entry.update(
            found=not tex.stand_in,
            format=None if tex.stand_in else (tex.format or None),
            size=None if tex.stand_in else list(tex.size),
            file=tex.source_file or None,
            stand_in=stand_in,
        )
        out.append(entry)
    return out, loaded


def material_payload(material: SourceMaterial) -> dict[str, Any]:
    """The resolved-material part of the JSON (no file-system lookups): used for golden files."""
    e, d = material.exponent, material.detail
    return {
        "shader": material.shader,
        "profile": material.profile,
        "params": {k: {"value": _jsonable(p.value), "source": p.source} for k, p in material.params.items()},
        "phong": {
            "enabled": material.phong,
            "fastpath": material.fastpath,
            "exponent": {"source": e.source, "value": _num(e.value), "factor": e.factor},
            "boost": material.boost,
            "fresnel_ranges": list(material.fresnel_ranges),
            "tint": "albedo" if material.tint is None else list(material.tint),
            "mask": material.mask_source,
            "rim": {
                "enabled": material.rim.enabled,
                "exponent": material.rim.exponent,
                "boost": material.rim.boost,
                "mask": material.rim.mask,
            },
        },
        "shading": {
            "model": shader_model(material.shader),
            "half_lambert": material.half_lambert,
            "luminance_phong_mask": material.luminance_phong_mask,
            "selfillum": material.selfillum is not None,
            "detail": None if d is None else {
                "scale": d.scale, "blend_mode": d.blend_mode, "blend_factor": d.blend_factor, "tint": list(d.tint),
            },
        },
        "opacity": {
            "alpha": material.alpha,
            "translucent": material.translucent,
            "alpha_test": material.alpha_test,
            "alpha_test_reference": material.alpha_test_reference,
            "additive": material.additive,
            "nocull": material.nocull,
            "vertex_alpha": material.vertex_alpha,
        },
        "textures": [
            {"role": role, "path": slot.path, "colour_space": slot.colour_space}
            for role, slot in material.textures.items()
        ],
        "warnings": list(material.warnings),
        "unsupported": list(material.unsupported),
    }


def payload(material: SourceMaterial, fs: GameFileSystem, missing: MissingMode = "error") -> dict[str, Any]:
    """The ``inspect --json`` object (schema: docs/inspect.md), after the init-time texture rules."""
    textures, loaded = texture_report(material, fs, missing)
    out = material_payload(apply_texture_rules(material, loaded.textures))
    out["textures"] = textures
    out["missing_textures"] = [
        {"role": m.role, "path": m.path, "reason": m.reason, "stand_in": m.stand_in} for m in loaded.missing
    ]
    out["warnings"] += [w for w in loaded.warnings if w not in out["warnings"]]
    return out


def _text(p: dict[str, Any], path: str) -> str:
    ph = p["phong"]
    lines = [f"{path}: {p['shader']} ({p['profile']})"]
    if ph["enabled"]:
        ex = ph["exponent"]
        lines.append(
            f"  phong: exponent {ex['source']} {'per texel' if ex['value'] is None else ex['value']}"
            + (f" factor {ex['factor']}" if ex["factor"] else "")
            + f", boost {ph['boost']}, fresnel {ph['fresnel_ranges']}, tint {ph['tint']}, mask {ph['mask']}"
            + (", FASTPATH_NOBUMP" if ph["fastpath"] else "")
        )
        if ph["rim"]["enabled"]:
            r = ph["rim"]
            lines.append(f"  rim: exponent {r['exponent']}, boost {r['boost']}, mask {r['mask']}")
    else:
        lines.append("  phong: off")
    sh, op = p["shading"], p["opacity"]
    lines.append(
        f"  shading: {sh['model']}, {'half-Lambert' if sh['half_lambert'] else 'Lambert'}"
        + (", self-illumination" if sh["selfillum"] else "")
        + (f", detail mode {sh['detail']['blend_mode']}" if sh["detail"] else "")
    )
    blend = [k for k in ("translucent", "alpha_test", "additive") if op[k]]
    lines.append(
        f"  opacity: {' + '.join(blend) if blend else 'opaque'}"
        + (f" (reference {op['alpha_test_reference']})" if op["alpha_test"] else "")
        + (", no culling" if op["nocull"] else "")
    )
    for t in p["textures"]:
        if t["found"]:
            state = "found" + (f" {t['format']} {t['size'][0]}x{t['size'][1]}" if t.get("size") else "")
        elif t["stand_in"] == "env_cubemap":
            state = "map cubemap: stand-in"
        else:
            state = f"MISSING: {'error texture' if t['stand_in'] == 'error' else 'neutral stand-in'}"
        lines.append(f"  {t['role']:<13} {t['path']} [{state}]")
    for m in p["missing_textures"]:
        lines.append(f"  missing {m['role']}: {m['path']} ({m['reason']})")
    for name, prm in p["params"].items():
        lines.append(f"  {name} = {prm['value']}   ({prm['source']})")
    lines += [f"  warning: {w}" for w in p["warnings"]]
    if p["unsupported"]:
        lines.append("  unsupported: " + ", ".join(p["unsupported"]))
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    from ..core.errors import SourcePhongError
    from ..core.resolve import read_material

    path = Path(args.path)
    if not path.is_file():
        raise cli.UsageError(f"no such file: {args.path}")
    try:
        fs = GameFileSystem.for_vmt(path, roots=args.root, game=args.game)
        material = read_material(path, fs=fs, profile=args.profile)
    except SourcePhongError as exc:
        cli.emit(args, {"error": str(exc), "path": str(path)}, f"error: {exc}")
        return cli.EXIT_FAILED
    except (OSError, ValueError) as exc:  # an unreadable file, or a --root that is no search root
        cli.emit(args, {"error": str(exc), "path": str(path)}, f"error: {args.path}: {exc}")
        return cli.EXIT_FAILED
    p = payload(material, fs, args.missing)
    cli.emit(args, p, _text(p, str(path)))
    return cli.EXIT_OK
