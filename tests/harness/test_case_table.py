"""The case table: each SourceMaterial field (and profile) rendered by the Source-exact group and
compared with the engine model on the render's own per-vertex frame (docs/formats.md §3).

Every case renders a textured material (base with a varying alpha, bump with a varying mask:
test_render.textured_material) with one field changed, in Cycles (and EEVEE, slow), and must be
within 2/255 of the model (sRGB 8-bit, non-silhouette pixels; untextured Cycles 0.01/255). Each
case also carries a known-wrong variant — the model evaluated with the field left at the base
value — that must be *over* the bound on the same G-buffer: the case can fail, and a mismatch
names the field. The default run is a quick subset; ``-m slow`` runs the whole table and EEVEE.
"""

from __future__ import annotations

import dataclasses
import re
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from source_phong_addon.core.params import Exponent, Rim, SelfIllum, SourceMaterial

from .test_render import textured_material

BOUND = 2.0  # 8-bit sRGB levels (compare.BOUND)
UNTEXTURED_CYCLES_BOUND = 0.01  # float32 arithmetic only: no texel filtering in the way


def _with_alpha(tex: dict, alpha: np.ndarray | None = None) -> dict:
    """The base texture with a varying alpha (a ramp across u), for the alpha-driven fields."""
    base = tex["base"]
    px = base.pixels.copy()
    n = px.shape[2]
    px[..., 3] = np.linspace(0.1, 0.9, n, dtype=np.float32)[None, None, :] if alpha is None else alpha
    return {**tex, "base": dataclasses.replace(base, pixels=px)}


Change = Callable[[SourceMaterial], SourceMaterial]
SAMPLES = Path(__file__).resolve().parents[2] / "sample_vmts" / "materials" / "models" / "sample"


def _set(**fields: Any) -> Change:
    return lambda m: dataclasses.replace(m, **fields)


def _env(**fields: Any) -> Change:
    return lambda m: dataclasses.replace(m, envmap=dataclasses.replace(m.envmap, **fields))


def _rim(**fields: Any) -> Change:
    return lambda m: dataclasses.replace(m, rim=dataclasses.replace(m.rim, **fields))


def _without(role: str) -> Change:
    return lambda m: dataclasses.replace(m, textures={r: t for r, t in m.textures.items() if r != role})


def _sample(name: str) -> Callable[[], tuple[SourceMaterial, dict]]:
    def load() -> tuple[SourceMaterial, dict]:
        from source_phong_addon.core.ingest import load as ingest

        m, tex, _ = ingest(SAMPLES / f"{name}.vmt")
        return m, dict(tex)

    return load


# A case: (the base material, the change that makes the rendered material, a textures change,
# quick?). The render is change(base); the known-wrong variant is the model on the base: the
# field left out. A sample whose feature is the case starts from the sample without it
# (``_without``) and the change is the inverse.
Case = tuple[Callable[[], tuple[SourceMaterial, dict]], Change, Callable[[dict], dict] | None, bool]


def _add_back(role: str, name: str) -> Change:
    def change(m: SourceMaterial) -> SourceMaterial:
        full, _ = _sample(name)()
        return dataclasses.replace(m, textures={**m.textures, role: full.textures[role]})

    return change


def _drop(role: str, name: str) -> Callable[[], tuple[SourceMaterial, dict]]:
    def load() -> tuple[SourceMaterial, dict]:
        m, tex = _sample(name)()
        return _without(role)(m), tex

    return load


FACTOR_VMT = """VertexLitGeneric
{
    $basetexture models/sample/base_checker
    $bumpmap models/sample/normal_bumps
    $phong 1
    $phongexponenttexture models/sample/exponent
    $phongexponentfactor 8
    $phongboost 2
    $phongfresnelranges "[0.2 0.6 1]"
}
"""


def _profile_vmt(profile: str) -> Callable[[], tuple[SourceMaterial, dict]]:
    """A VMT with $phongexponentfactor, resolved under ``profile`` (MP honours the factor, SP
    has no such parameter, spec §2.5), its textures from the samples."""
    def load() -> tuple[SourceMaterial, dict]:
        import tempfile

        from source_phong_addon.core.ingest import load as ingest

        folder = Path(tempfile.mkdtemp()) / "materials" / "models" / "case"
        folder.mkdir(parents=True)
        (folder / "factor.vmt").write_text(FACTOR_VMT)
        m, tex, _ = ingest(folder / "factor.vmt", roots=[SAMPLES.parents[2]], profile=profile)
        return m, dict(tex)

    return load


def _resolved_as(profile: str) -> Change:
    return lambda m: _profile_vmt(profile)()[0]


CASES: dict[str, Case] = {
    "exponent": (textured_material, _set(exponent=Exponent("constant", 60.0)), None, True),
    "boost": (textured_material, _set(boost=5.0), None, False),
    "fresnel_ranges": (textured_material, _set(fresnel_ranges=(1.0, 0.5, 0.0)), None, True),
    "tint (albedo tint)": (textured_material, _set(tint=None), None, False),
    "basemap_alpha_phong_mask": (textured_material, _set(basemap_alpha_phong_mask=True), _with_alpha, False),
    "half_lambert": (textured_material, _set(half_lambert=False), None, True),
    "luminance_phong_mask": (textured_material, _set(luminance_phong_mask=1.0), None, False),
    "rim": (textured_material, _set(rim=Rim(True, 1.0, 8.0, 0.0)), None, False),
    "blend_tint_by_base_alpha": (textured_material, _set(blend_tint_by_base_alpha=True, color=(0.2, 0.9, 0.4)),
                                 _with_alpha, False),
    "blend_tint_color_over_base": (textured_material, _set(blend_tint_color_over_base=0.7, color=(0.2, 0.9, 0.4)),
                                   None, False),
    "color": (textured_material, _set(color=(0.5, 1.0, 0.7)), None, False),
    "selfillum": (textured_material, _set(selfillum=SelfIllum(tint=(1.0, 0.5, 0.25))), _with_alpha, True),
    # spec §1.2: FASTPATH needs no rim (nor any of the other combos), so the case has none
    "fastpath": (textured_material, _set(fastpath=True, exponent=Exponent("fastpath", 10.0), rim=Rim()), None, False),
    "phong": (textured_material, _set(phong=False), None, False),
    "alpha + translucent": (textured_material, _set(alpha=0.5, translucent=True), None, False),
    "alpha_test": (textured_material, _set(alpha_test=True), _with_alpha, False),
    "profile sdk2013-sp ($phongexponentfactor)": (_profile_vmt("sdk2013-mp"), _resolved_as("sdk2013-sp"), None, False),
    "profile rd": (textured_material, _set(profile="rd", half_lambert=False, luminance_phong_mask=1.0), None, False),
    "envmap.tint": (_sample("envmap"), _env(tint=(1.0, 0.2, 0.2)), None, False),
    "envmap.fresnel": (_sample("envmap"), _env(fresnel=0.0), None, False),
    "envmap.normalmap_alpha_mask": (_sample("envmap"), _env(normalmap_alpha_mask=False), None, False),
    "invert_phong_mask": (_sample("envmap"), _set(invert_phong_mask=True), None, False),
    "exponent (texture) + albedo tint": (_sample("exponent_texture_albedo_rim"),
                                         _set(exponent=Exponent("constant", 30.0), tint=(1.0, 1.0, 1.0)), None,
                                         False),
    "rim.mask": (_sample("exponent_texture_albedo_rim"), _rim(mask=0.0), None, False),
    "lightwarp texture": (_drop("lightwarp", "lightwarp"), _add_back("lightwarp", "lightwarp"), None, True),
    "phongwarp texture": (_drop("phongwarp", "phongwarp"), _add_back("phongwarp", "phongwarp"), None, False),
    "bump texture": (_drop("bump", "lightwarp"), _add_back("bump", "lightwarp"), None, False),
}

# the opacity fields (each changed away from its default)
CASES.update({
    "alpha_test_reference": (textured_material, _set(alpha_test=True, alpha_test_reference=0.3), _with_alpha, False),
    "vertex_alpha": (textured_material, _set(vertex_alpha=True), _with_alpha, False),
})
# Not rows of this table, because one render of the sphere on a transparent film cannot show them:
# $additive adds colour x alpha, which over an empty film is the blended colour (its alpha differs,
# the premultiplied rgb compared here does not); $nocull draws the back faces behind a translucent
# front, a second layer that a one-surface G-buffer does not hold. tests/blender/test_nodes.py
# renders both against the engine's rule.
NOT_IN_TABLE = {"additive", "nocull"}


def test_every_sourcematerial_field_has_a_case():
    """A field added to SourceMaterial without a case here fails (bookkeeping fields excepted)."""
    # envmap: its sub-fields have rows; detail: the Source-exact group has no $detail terms yet
    bookkeeping = {"path", "shader", "profile", "textures", "params", "warnings", "unsupported", "proxies",
                   "envmap", "detail"}
    covered = {word for name in CASES for word in re.split(r"[ .+()]+", name)}
    missing = {f.name for f in dataclasses.fields(SourceMaterial)} - bookkeeping - NOT_IN_TABLE - covered
    assert not missing, f"no case-table row for {sorted(missing)}"


# Engine rules the group and the model do not yet agree on: strict, so each fails loudly once fixed.
NOT_YET = {
    "vertex_alpha": "$vertexalpha blending on a mesh without vertex colours: group and model disagree "
                    "(112/255 on the sphere); which one follows the engine's vertex alpha of 1 is open",
}


def _params(quick_only: bool) -> list:
    out = []
    for name, (_, _, _, quick) in CASES.items():
        marks = [] if quick or not quick_only else [pytest.mark.slow]
        if name in NOT_YET:
            marks.append(pytest.mark.xfail(strict=True, reason=NOT_YET[name]))
        out.append(pytest.param(name, marks=marks, id=name.replace(" ", "_")))
    return out


def _render_and_model(material: SourceMaterial, textures: dict, engine: str, out) -> tuple[Any, Any, Any]:
    """(metrics against the model, the render's G-buffer, scene) for one render."""
    from source_phong_addon.core.scene import read_gbuffer, read_scene
    from source_phong_addon.harness.compare import compare_render
    from source_phong_addon.harness.render import render_material

    result = render_material(material, textures, scene_name="sphere", engine=engine, resolution=32, out=out)
    metrics = compare_render(material, textures, result.exr, result.json)
    scene = read_scene(result.json)
    gb, beauty = read_gbuffer(result.exr, scene.gbuffer)
    return metrics, (gb, beauty), scene


def _wrong_metrics(wrong: SourceMaterial, textures: dict, gb: Any, beauty: Any, scene: Any) -> float:
    """The error of the model evaluated with the wrong material on the same G-buffer."""
    from source_phong_addon.core.model import evaluate
    from source_phong_addon.harness.compare import expected_premultiplied, interior, metrics, opacity

    res = evaluate(wrong, textures, gb, scene.camera.position, scene.lights, scene.ambient_cube)
    expected, decided = expected_premultiplied(np.asarray(res.rgb), np.asarray(res.alpha), opacity(wrong),
                                               wrong.alpha_test_reference)
    return metrics(beauty[..., :3], expected, interior(gb.coverage) & decided).max_all


def _case(name: str, engine: str, tmp_path) -> None:
    make_base, change, tex_change, _ = CASES[name]
    base, tex = make_base()
    textures = tex_change(tex) if tex_change else tex
    material = change(base)
    metrics, (gb, beauty), scene = _render_and_model(material, textures, engine, tmp_path / "r.exr")
    assert metrics.pixels > 100, f"{name}: {metrics.summary()}"
    assert metrics.passes(BOUND), f"{name} [{engine}]: render vs model {metrics.summary()}"
    # the known-wrong variant: the model without the field's change, on the same samples
    wrong = _wrong_metrics(base, textures, gb, beauty, scene)
    assert wrong > BOUND, f"{name} [{engine}]: the field changes nothing measurable ({wrong:.3f}/255)"


@pytest.mark.render
@pytest.mark.parametrize("name", _params(quick_only=True))
def test_case_table_cycles(empty_scene, tmp_path, name):
    _case(name, "cycles", tmp_path)


@pytest.mark.render
@pytest.mark.slow
@pytest.mark.parametrize("name", _params(quick_only=False))
def test_case_table_eevee(empty_scene, tmp_path, name):
    _case(name, "eevee", tmp_path)


@pytest.mark.render
def test_untextured_cycles_is_float_exact(empty_scene, tmp_path):
    """No textures: only float32 arithmetic separates group and model (0.01/255)."""
    base, _ = textured_material()
    material = dataclasses.replace(base, textures={})
    metrics, (gb, beauty), scene = _render_and_model(material, {}, "cycles", tmp_path / "r.exr")
    assert metrics.pixels > 100 and metrics.max_all <= UNTEXTURED_CYCLES_BOUND, metrics.summary()
    wrong = _wrong_metrics(dataclasses.replace(material, boost=2.5), {}, gb, beauty, scene)
    assert wrong > UNTEXTURED_CYCLES_BOUND
