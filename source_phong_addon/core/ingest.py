"""VMT path -> (SourceMaterial, textures, warnings): the reader and the texture loader in one call,
shared by the importer, the render harness, the report and the benchmarks."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from .filesystem import GameFileSystem
from .params import SourceMaterial
from .resolve import read_material
from .texture import Texture
from .textures import load_textures


def load(
    path: str | Path,
    roots: Sequence[str | Path] = (),
    game: str | Path | None = None,
    profile: str = "sdk2013-mp",
) -> tuple[SourceMaterial, dict[str, Texture], list[str]]:
    """Read and resolve ``path``; decode its textures (missing ones are left out: both the node
    group and the model then use the engine's stand-ins, spec §1.1)."""
    fs = GameFileSystem.for_vmt(path, roots=roots, game=game)
    material = read_material(path, roots=roots, game=game, profile=profile, fs=fs)
    warnings = list(material.warnings)
    textures, tex_warnings = load_textures(material, fs)
    return material, dict(textures), warnings + list(tex_warnings)
