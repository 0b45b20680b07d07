"""Shared fixtures. Markers: core (plain Python), bpy (fresh empty scene), render, slow.

Tests under tests/core are marked ``core`` automatically; tests under tests/blender and
tests/harness are marked ``bpy``. A test that renders adds ``@pytest.mark.render``.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
SHARED = REPO.parent / "shared"
CORPUS = SHARED / "corpus" / "vmt"
SAMPLES = REPO / "sample_vmts"
HAVE_BPY = importlib.util.find_spec("bpy") is not None


def pytest_collection_modifyitems(config, items):
    for item in items:
        parts = Path(str(item.fspath)).relative_to(REPO / "tests").parts
        if parts[0] == "core":
            item.add_marker(pytest.mark.core)
        elif parts[0] in ("blender", "harness"):
            item.add_marker(pytest.mark.bpy)


@pytest.fixture(scope="session")
def corpus() -> Path:
    if not CORPUS.is_dir():
        pytest.fail(f"the shared corpus is missing: {CORPUS}")
    return CORPUS


@pytest.fixture(scope="session")
def samples() -> Path:
    return SAMPLES


@pytest.fixture
def empty_scene():
    """A fresh, empty Blender scene for each bpy test."""
    import bpy

    bpy.ops.wm.read_factory_settings(use_empty=True)
    yield bpy.context.scene
