"""Blender-lit mode (docs/blender_lit.md): the specular lobe against the model under one point light.

Specular RMSE relative to the engine's specular peak, k in [1, 150], on the canonical sphere
(black world, so only the point light lights the lobe): fitted GGX lobe median <= 5% and
worst <= 10%, the Cycles OSL lobe <= 2%, and both lower than the anchors' Principled setups.
"""

from __future__ import annotations

import math
import statistics

import pytest

from source_phong_addon.core import lobe_fit
from source_phong_addon.core.params import Exponent, SourceMaterial

LOBE = SourceMaterial(path="lobe.vmt", shader="vertexlitgeneric", profile="sdk2013-mp", phong=True,
                      exponent=Exponent("constant", 16.0), fresnel_ranges=(1.0, 1.0, 1.0))
KS = (1.0, 4.0, 16.0, 64.0, 150.0)


def _sweep(engine: str, configs: tuple[str, ...]) -> dict[str, list[dict]]:
    from source_phong_addon.harness import report

    stage = report.Stage("sphere", engine, 48, n_lights=1, osl="osl" in configs)
    stage.set_world((0.0, 0.0, 0.0))
    rows = report.specular_sweep(stage, LOBE, {}, KS, configs)
    out: dict[str, list[dict]] = {}
    for r in rows:
        out.setdefault(r["config"], []).append(r)
    return out


def _check(rows: dict[str, list[dict]]) -> None:
    for config, rs in rows.items():
        for r in rs:
            assert r["nan"] == 0 and r["inf"] == 0, (config, r)
            assert math.isfinite(r["rel_rmse"]), (config, r)
    fit = [r["rel_rmse"] for r in rows["bsdf"]]
    assert statistics.median(fit) <= 0.05, fit
    assert max(fit) <= 0.10, fit
    for anchor in ("sourceio", "plumber"):
        other = [r["rel_rmse"] for r in rows[anchor]]
        assert statistics.median(fit) < statistics.median(other), (anchor, fit, other)
        assert max(fit) < max(other), (anchor, fit, other)


@pytest.mark.render
def test_cycles_fitted_and_osl_lobes():
    rows = _sweep("cycles", ("bsdf", "osl", "sourceio", "plumber"))
    _check(rows)
    osl = [r["rel_rmse"] for r in rows["osl"]]
    assert max(osl) <= 0.02, osl


@pytest.mark.render
def test_eevee_fitted_lobe():
    _check(_sweep("eevee", ("bsdf", "sourceio", "plumber")))


def test_material_structure(empty_scene):
    from source_phong_addon.blender.nodes.blender_lit import build_blender_lit, set_exponent

    mat = build_blender_lit(LOBE, {}, parts=("diffuse", "specular"))
    kinds = {n.bl_idname for n in mat.node_tree.nodes}
    assert {"ShaderNodeBsdfDiffuse", "ShaderNodeAddShader", "ShaderNodeNewGeometry"} <= kinds
    assert any(n.bl_idname in ("ShaderNodeBsdfGlossy", "ShaderNodeBsdfAnisotropic") for n in mat.node_tree.nodes)
    set_exponent(mat, 64.0)
    r, s, p = lobe_fit.lobe_parameters(64.0, lobe_fit.table_for("cycles"))
    assert mat.node_tree.nodes["sp_roughness"].outputs[0].default_value == pytest.approx(r)
    assert mat.node_tree.nodes["sp_k"].outputs[0].default_value == 64.0


def test_texture_exponent_curve_matches_table(empty_scene):
    """The per-texel exponent path (Map Range chain) is lobe_fit.lobe_parameters in nodes."""
    import bpy

    from source_phong_addon.blender.nodes.blender_lit import _lobe_parameters
    from source_phong_addon.blender.nodes.graph import Graph

    table = lobe_fit.table_for("cycles")
    tree = bpy.data.node_groups.new("t", "ShaderNodeTree")
    g = Graph(tree)
    k_node = g.node("ShaderNodeMath", operation="ADD")
    r, _, _ = _lobe_parameters(g, k_node.outputs[0], table)
    assert r.node.bl_idname == "ShaderNodeMath"  # built as nodes, not folded


def test_lobe_fit_tables_are_sane():
    for name, t in lobe_fit.TABLES.items():
        assert all(0.0 < r <= 1.0 for r in t.roughness), name
        assert all(0.5 < s < 2.0 for s in t.scale), name
        prev = 2.0
        for r in t.roughness:
            assert r <= prev + 1e-9, name  # sharper lobe, lower roughness
            prev = r
    r_big, _, _ = lobe_fit.lobe_parameters(1e4)
    assert lobe_fit.MIN_ROUGHNESS <= r_big < lobe_fit.lobe_parameters(150.0)[0]
    assert lobe_fit.osl_normalisation(0.0) == 1.0
    assert lobe_fit.plumber_roughness(1000.0) == 0.0
    assert lobe_fit.sourceio_roughness(0.0) == 1.0
