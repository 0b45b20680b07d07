"""VMT path -> resolved material + decoded textures: the reader, the texture loader and the
init-time texture rules in one call, shared by the importer, the render harness, the report and
the benchmarks."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from .filesystem import GameFileSystem
from .params import SourceMaterial
from .profiles import DEFAULT_PROFILE
from .resolve import apply_texture_rules, read_material
from .texture import Texture
from .textures import MissingMode, MissingTexture, load_texture_set

__all__ = ["Ingested", "ingest", "load"]


@dataclass(frozen=True)
class Ingested:
    """One material ready to build: ``missing`` lists each texture file that was not found (or
    could not be decoded), by role, with the stand-in bound in its place."""

    material: SourceMaterial
    textures: dict[str, Texture]
    warnings: list[str]
    missing: tuple[MissingTexture, ...]


def ingest(
    path: str | Path,
    roots: Sequence[str | Path] = (),
    game: str | Path | None = None,
    profile: str = DEFAULT_PROFILE,
    *,
    missing: MissingMode = "error",
) -> Ingested:
    """Read and resolve ``path``, decode its textures (a missing one binds the engine's error
    texture, or with ``missing="neutral"`` the neutral stand-in), then apply the init-time rules
    that need the decoded textures (spec §2.9: ``$selfillum`` cleared on an opaque base)."""
    fs = GameFileSystem.for_vmt(path, roots=roots, game=game)
    material = read_material(path, roots=roots, game=game, profile=profile, fs=fs)
    loaded = load_texture_set(material, fs, missing=missing)
    material = apply_texture_rules(material, loaded.textures)
    warnings = list(material.warnings) + [w for w in loaded.warnings if w not in material.warnings]
    return Ingested(material, dict(loaded.textures), warnings, loaded.missing)


def load(
    path: str | Path,
    roots: Sequence[str | Path] = (),
    game: str | Path | None = None,
    profile: str = DEFAULT_PROFILE,
    *,
    missing: MissingMode = "error",
) -> tuple[SourceMaterial, dict[str, Texture], list[str]]:
    """``ingest`` as (material, textures, warnings); ``ingest(...).missing`` has the missing files."""
    got = ingest(path, roots, game, profile, missing=missing)
    return got.material, got.textures, got.warnings
