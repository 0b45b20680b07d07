"""``source-phong inspect PATH.vmt``: what the engine's shader will use, and where it came from.

The JSON schema (``--json``) is documented in ``docs/inspect.md``.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from .. import cli
from ..core.params import SourceMaterial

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


def _num(x: float) -> float | None:
    return None if isinstance(x, float) and (math.isnan(x) or math.isinf(x)) else x


def _jsonable(value):
    if isinstance(value, tuple):
        return [_num(float(c)) for c in value]
    if isinstance(value, float):
        return _num(value)
    return value


def texture_report(material: SourceMaterial, fs) -> tuple[list[dict], list[str]]:
    """One entry per bound texture: path, found, format, size, role (+ where it was found)."""
    try:
        from ..core.textures import load_textures  # the texture loader, when present
    except ImportError:
        load_textures = None
    loaded: dict = {}
    warnings: list[str] = []
    if load_textures is not None:
        loaded, warnings = load_textures(material, fs)
    out = []
    for role, slot in material.textures.items():
        tex = loaded.get(role)
        entry = {"role": role, "path": slot.path, "colour_space": slot.colour_space}
        if tex is not None:
            entry.update(
                found=not tex.stand_in,
                format=tex.format or None,
                size=list(tex.size) if not tex.stand_in else None,
                file=tex.source_file or None,
            )
        else:
            located = None
            try:
                located = fs.locate(f"materials/{slot.path}.vtf")
            except ValueError as exc:  # PathEscapeError
                warnings.append(f"{role} texture {slot.path!r} refused: {exc}")
            if located is None and load_textures is None and slot.path != "env_cubemap":
                warnings.append(
                    f"{role} texture {slot.path!r} not found in the search paths; the engine binds a stand-in"
                )
            entry.update(found=located is not None, format=None, size=None, file=located)
        out.append(entry)
    return out, warnings


def material_payload(material: SourceMaterial) -> dict:
    """The resolved-material part of the JSON (no file-system lookups): used for golden files."""
    e = material.exponent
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
        "textures": [
            {"role": role, "path": slot.path, "colour_space": slot.colour_space}
            for role, slot in material.textures.items()
        ],
        "warnings": list(material.warnings),
        "unsupported": list(material.unsupported),
    }


def payload(material: SourceMaterial, fs) -> dict:
    """The ``inspect --json`` object (schema: docs/inspect.md)."""
    out = material_payload(material)
    textures, tex_warnings = texture_report(material, fs)
    out["textures"] = textures
    out["warnings"] += [w for w in tex_warnings if w not in out["warnings"]]
    return out


def _text(p: dict, path: str) -> str:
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
    for t in p["textures"]:
        state = "found" if t["found"] else "MISSING"
        extra = f" {t['format']} {t['size'][0]}x{t['size'][1]}" if t.get("size") else ""
        lines.append(f"  {t['role']:<13} {t['path']} [{state}{extra}]")
    for name, prm in p["params"].items():
        lines.append(f"  {name} = {prm['value']}   ({prm['source']})")
    lines += [f"  warning: {w}" for w in p["warnings"]]
    if p["unsupported"]:
        lines.append("  unsupported: " + ", ".join(p["unsupported"]))
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    from ..core.filesystem import GameFileSystem
    from ..core.keyvalues import VMTSyntaxError
    from ..core.resolve import read_material

    path = Path(args.path)
    if not path.is_file():
        raise cli.UsageError(f"no such file: {args.path}")
    try:
        fs = GameFileSystem.for_vmt(path, roots=args.root, game=args.game)
        material = read_material(path, fs=fs, profile=args.profile)
    except VMTSyntaxError as exc:
        cli.emit(args, {"error": str(exc), "path": str(path)}, f"error: {exc}")
        return cli.EXIT_FAILED
    except (OSError, ValueError) as exc:
        cli.emit(args, {"error": str(exc), "path": str(path)}, f"error: {args.path}: {exc}")
        return cli.EXIT_FAILED
    p = payload(material, fs)
    cli.emit(args, p, _text(p, str(path)))
    return cli.EXIT_OK
