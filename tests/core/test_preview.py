"""The model preview: a lit sphere, transparent around it, identical to evaluating the model."""

import numpy as np

from source_phong_addon.core.params import SourceMaterial
from source_phong_addon.core.preview import model_preview


def test_preview_is_a_lit_sphere_with_specular():
    from dataclasses import replace

    from source_phong_addon.core.params import Exponent

    base = SourceMaterial(path="x.vmt", shader="vertexlitgeneric", profile="sdk2013-mp", phong=True,
                          exponent=Exponent("constant", 20.0), fresnel_ranges=(1.0, 1.0, 1.0))
    dull = replace(base, boost=0.0)
    shiny, matte = model_preview(base, {}, 48), model_preview(dull, {}, 48)
    assert shiny.shape == (48, 48, 4) and shiny.dtype == np.float32
    assert shiny[24, 24, 3] == 1.0 and shiny[0, 0, 3] == 0.0
    assert np.isfinite(shiny).all() and shiny.min() >= 0.0 and shiny.max() <= 1.0
    # boost 0 removes the highlight and nothing else (spec §2.8)
    assert (shiny[..., :3] >= matte[..., :3] - 1e-6).all()
    assert (shiny[..., :3] - matte[..., :3]).max() > 0.05
