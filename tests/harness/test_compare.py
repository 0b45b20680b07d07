"""compare: the engine's opacity rules and what is printed when nothing could be compared."""

from __future__ import annotations

import dataclasses

import numpy as np

from source_phong_addon.core.params import SourceMaterial
from source_phong_addon.harness.compare import expected_premultiplied, metrics, metrics_text, opacity

OPAQUE = SourceMaterial(path="m.vmt", shader="vertexlitgeneric", profile="sdk2013-mp", phong=True)


def test_opacity_follows_the_material_flags():
    assert opacity(OPAQUE) == "opaque"
    assert opacity(dataclasses.replace(OPAQUE, alpha_test=True)) == "alpha_test"
    assert opacity(dataclasses.replace(OPAQUE, translucent=True)) == "blend"
    assert opacity(dataclasses.replace(OPAQUE, translucent=True, alpha_test=True)) == "blend"


def test_expected_colour_per_opacity_mode():
    rgb = np.array([[[0.5, 0.25, 2.0], [0.5, 0.25, 2.0], [0.5, 0.25, 2.0]]])
    alpha = np.array([[0.2, 0.5, 0.50001]])
    # opaque: alpha 1 whatever the base alpha, colour clamped to the LDR range (spec §2.12)
    got, decided = expected_premultiplied(rgb, alpha, "opaque")
    assert np.array_equal(got, np.broadcast_to([0.5, 0.25, 1.0], got.shape)) and decided.all()
    # alpha test: drawn where alpha >= reference, a pixel within 1e-4 of it undecided
    got, decided = expected_premultiplied(rgb, alpha, "alpha_test", 0.5)
    assert np.array_equal(got[0, 0], [0, 0, 0]) and np.array_equal(got[0, 1], [0.5, 0.25, 1.0])
    assert decided.tolist() == [[True, False, False]]
    # blend: premultiplied by alpha
    got, _ = expected_premultiplied(rgb, alpha, "blend")
    assert np.allclose(got[0, 0], [0.1, 0.05, 0.2])


def test_nothing_compared_prints_no_max():
    img = np.zeros((4, 4, 3))
    m = metrics(img, img + 0.5, np.zeros((4, 4), dtype=bool))
    assert m.pixels == 0 and not m.passes()
    assert "max" not in m.summary() and "no pixels" in m.summary()
    assert metrics_text(m.as_dict()) == "no pixels compared"
    m = metrics(img, img + 0.5, np.ones((4, 4), dtype=bool))
    assert metrics_text(m.as_dict()).startswith("max ") and m.max_all > 100
