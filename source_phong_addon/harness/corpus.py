"""Where the optional full test corpus of real materials lives (no bpy).

The corpus is a tree ``<owner>__<repo>/<path in that repository>`` of VMT/VTF files from public
game projects. It is not part of the repository: ``SOURCE_PHONG_CORPUS=DIR`` names it, else a
``shared/corpus/vmt`` folder beside the repository is used when there is one. The repository
itself carries a small, redistributable subset with the same layout (``tests/fixtures/corpus``,
which the tests locate from their own folder).
"""

from __future__ import annotations

import os
from pathlib import Path

from ..core.errors import MissingFileError

ENV = "SOURCE_PHONG_CORPUS"
REPO = Path(__file__).resolve().parents[2]


def corpus_root(repo: Path | None = None) -> Path | None:
    """The full corpus folder, or None where there is none: SOURCE_PHONG_CORPUS, else
    ``shared/corpus/vmt`` beside ``repo`` (default: the checkout this package is in).

    An explicitly named folder that does not exist is an error (a typo must not silently skip
    every corpus test); an empty variable means "no corpus"."""
    named = os.environ.get(ENV)
    if named is not None:
        if not named:
            return None
        path = Path(named).expanduser()
        if not path.is_dir():
            raise MissingFileError("no such folder", f"{ENV}={named}")
        return path
    beside = (repo or REPO).resolve().parent / "shared" / "corpus" / "vmt"
    return beside if beside.is_dir() else None


def missing_reason() -> str:
    return (f"needs the full material corpus: set {ENV}=DIR (a tree of <owner>__<repo>/... VMT/VTF "
            f"files) or place it at ../shared/corpus/vmt beside the repository")
