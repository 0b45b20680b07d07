"""Shared fixtures. Markers: core (plain Python), bpy (fresh empty scene), render, slow.

Tests under tests/core are marked ``core`` automatically; tests under tests/blender and
tests/harness are marked ``bpy``. A test that renders adds ``@pytest.mark.render``.

Real materials: ``fixture_corpus`` (shipped, tests/fixtures/SOURCES.md), ``corpus`` (the full
corpus: ``--corpus DIR``, SOURCE_PHONG_CORPUS or ../shared/corpus/vmt; skips without one) and
``any_corpus`` (the full one where present, else the shipped subset).
"""

from __future__ import annotations

import importlib.util
import os
from pathlib import Path

import numpy as np
import pytest

from source_phong_addon.harness import corpus as corpus_location

REPO = Path(__file__).resolve().parents[1]
FIXTURES = REPO / "tests" / "fixtures" / "corpus"  # shipped: tests/fixtures/SOURCES.md
SAMPLES = REPO / "sample_vmts"
HAVE_BPY = importlib.util.find_spec("bpy") is not None


def pytest_addoption(parser):
    parser.addoption("--corpus", default=None, metavar="DIR",
                     help="the full material corpus (same as SOURCE_PHONG_CORPUS=DIR); tests that need it "
                          "skip without one")


def pytest_configure(config):
    corpus = config.getoption("--corpus", default=None)
    if corpus:
        os.environ[corpus_location.ENV] = str(Path(corpus).resolve())


def pytest_collection_modifyitems(config, items):
    for item in items:
        parts = Path(str(item.fspath)).relative_to(REPO / "tests").parts
        if parts[0] == "core":
            item.add_marker(pytest.mark.core)
        elif parts[0] in ("blender", "harness"):
            item.add_marker(pytest.mark.bpy)


@pytest.fixture(scope="session")
def corpus() -> Path:
    """The full material corpus (optional: SOURCE_PHONG_CORPUS or ../shared/corpus/vmt); tests
    that need all of it skip where it is absent."""
    root = corpus_location.corpus_root(REPO)
    if root is None:
        pytest.skip(corpus_location.missing_reason())
    return root


@pytest.fixture(scope="session")
def fixture_corpus() -> Path:
    """The redistributable subset of the corpus that ships with the repository (same layout:
    ``<owner>__<repo>/<original path>``; tests/fixtures/SOURCES.md)."""
    return FIXTURES


@pytest.fixture(scope="session")
def any_corpus() -> Path:
    """The full corpus where present, else the shipped subset: for tests that hold for every
    real material (read, resolve, evaluate) and assert no count."""
    return corpus_location.corpus_root(REPO) or FIXTURES


@pytest.fixture(scope="session")
def samples() -> Path:
    return SAMPLES


@pytest.fixture
def empty_scene():
    """A fresh, empty Blender scene for each bpy test."""
    import bpy

    bpy.ops.wm.read_factory_settings(use_empty=True)
    yield bpy.context.scene


@pytest.fixture
def addon(empty_scene):
    """The add-on registered in a fresh empty scene (its operators, panel, preferences); unregistered after."""
    import bpy

    from source_phong_addon import register, unregister

    register()
    yield bpy
    unregister()


def _render(scene, engine: str, size: int, samples: int):
    """Render ``scene`` at size×size with the harness's comparison settings (harness.render.configure,
    blender_headless.md) and return the Combined pass as float32 (size, size, 4), row 0 at the top."""
    import tempfile

    import bpy

    from source_phong_addon.core.scene import read_exr
    from source_phong_addon.harness.render import configure

    configure(scene, engine, samples, size)
    with tempfile.TemporaryDirectory() as tmp:
        scene.render.filepath = f"{tmp}/render.exr"
        bpy.ops.render.render(write_still=True)
        channels = read_exr(f"{tmp}/render.exr")
    names = [f"ViewLayer.Combined.{c}" for c in "RGBA"]
    return np.stack([channels[n] for n in names], axis=-1).astype(np.float32)


@pytest.fixture
def render_cycles():
    """render_cycles(scene, size=32, samples=1) -> float32 (size, size, 4) Combined pass."""
    return lambda scene, size=32, samples=1: _render(scene, "cycles", size, samples)


@pytest.fixture
def render_eevee():
    """render_eevee(scene, size=32, samples=1) -> float32 (size, size, 4); keep them few and small."""
    return lambda scene, size=32, samples=1: _render(scene, "eevee", size, samples)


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
