"""VMT path -> (SourceMaterial, textures, warnings), through the core reader and texture loader."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from ..core.params import SourceMaterial
from ..core.texture import Texture


def load(
    path: str | Path,
    roots: Sequence[str | Path] = (),
    game: str | Path | None = None,
    profile: str = "sdk2013-mp",
) -> tuple[SourceMaterial, dict[str, Texture], list[str]]:
    """Read and resolve ``path``; decode its textures (missing ones are left out: both the node
    group and the model then use the engine's stand-ins, spec §1.1)."""
    from ..core.filesystem import GameFileSystem
    from ..core.resolve import read_material

    fs = GameFileSystem.for_vmt(path, roots=roots, game=game)
    material = read_material(path, roots=roots, game=game, profile=profile, fs=fs)
    warnings = list(material.warnings)
    try:
        from ..core.textures import load_textures
    except ImportError:
        return material, {}, warnings + ["core.textures is not available: textures not loaded"]
    textures, tex_warnings = load_textures(material, fs)
    return material, dict(textures), warnings + list(tex_warnings)
