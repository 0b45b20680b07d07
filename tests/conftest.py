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


def eevee_engine_id() -> str:
    """EEVEE's engine id: BLENDER_EEVEE_NEXT in 4.2-4.5, BLENDER_EEVEE again from 5.0."""
    import bpy

    items = bpy.types.RenderSettings.bl_rna.properties["engine"].enum_items.keys()
    return "BLENDER_EEVEE_NEXT" if "BLENDER_EEVEE_NEXT" in items else "BLENDER_EEVEE"


def _render(scene, engine: str, size: int, samples: int):
    """Render ``scene`` at size×size with comparison settings (blender_headless.md) and
    return the Combined pass as a float32 (size, size, 4) array, row 0 at the bottom."""
    import bpy
    import numpy as np

    scene.render.engine = engine
    scene.render.resolution_x = scene.render.resolution_y = size
    scene.render.resolution_percentage = 100
    scene.render.film_transparent = True
    scene.render.dither_intensity = 0.0
    scene.view_settings.view_transform = "Standard"
    scene.view_settings.look = "None"
    if engine == "CYCLES":
        scene.cycles.device = "CPU"
        scene.cycles.samples = samples
        scene.cycles.use_adaptive_sampling = False
        scene.cycles.use_denoising = False
        scene.cycles.filter_width = 0.01
        scene.cycles.seed = 0
    else:
        scene.eevee.taa_render_samples = samples
    bpy.ops.render.render()
    result = bpy.data.images["Render Result"]
    # The Render Result image only exposes pixels through a viewer copy; save and reload it.
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        path = f"{tmp}/render.exr"
        scene.render.image_settings.file_format = "OPEN_EXR"
        scene.render.image_settings.color_depth = "32"
        result.save_render(path, scene=scene)
        img = bpy.data.images.load(path)
        px = np.empty(img.size[0] * img.size[1] * 4, dtype=np.float32)
        img.pixels.foreach_get(px)
        shape = (img.size[1], img.size[0], 4)
        bpy.data.images.remove(img)
    return px.reshape(shape)


@pytest.fixture
def render_cycles():
    """render_cycles(scene, size=32, samples=1) -> float32 (size, size, 4) Combined pass."""
    return lambda scene, size=32, samples=1: _render(scene, "CYCLES", size, samples)


@pytest.fixture
def render_eevee():
    """render_eevee(scene, size=32, samples=1) -> float32 (size, size, 4); keep them few and small."""
    return lambda scene, size=32, samples=1: _render(scene, eevee_engine_id(), size, samples)


def bpy_crashes_at_exit() -> bool:
    """bpy 4.2 as a Python module segfaults in its exit teardown once any Python class has been
    registered (seen here with a one-operator script); 4.5 and 5.0 do not."""
    import sys

    bpy = sys.modules.get("bpy")
    return bpy is not None and tuple(bpy.app.version) < (4, 3, 0)


_EXIT_STATUS = [0]


def pytest_sessionfinish(session, exitstatus):
    _EXIT_STATUS[0] = int(exitstatus)


@pytest.hookimpl(trylast=True)
def pytest_unconfigure(config):
    if bpy_crashes_at_exit():
        import os
        import sys

        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(_EXIT_STATUS[0])  # the report is printed: leave before bpy's teardown crashes
