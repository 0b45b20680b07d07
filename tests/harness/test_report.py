"""The quick accuracy report runs end to end (Cycles, small resolution, few samples)."""

from __future__ import annotations

import json

import pytest

from source_phong_addon.core.params import Exponent, SourceMaterial
from source_phong_addon.harness.compare import BOUND

LOBE = SourceMaterial(path="lobe", shader="vertexlitgeneric", profile="sdk2013-mp", phong=True,
                      exponent=Exponent("constant", 16.0), fresnel_ranges=(1.0, 1.0, 1.0))


@pytest.mark.render
def test_quick_report_cycles(tmp_path, samples):
    from source_phong_addon.core.ingest import load
    from source_phong_addon.harness import report

    vmt = sorted(samples.rglob("*.vmt"))[0]
    m, tex, _ = load(vmt)
    summary = report.run_report(tmp_path, [(m, tex)], quick=True, resolution=32, engines=("cycles",))
    assert (tmp_path / "report.md").read_text().startswith("# Source Phong accuracy report")
    data = json.loads((tmp_path / "summary.json").read_text())
    assert data["format"] == "source-phong-report/1"
    assert (tmp_path / data["plot"]["file"]).is_file()
    # Source-exact within 2/255 of the model at 1 sample
    exact = [r for r in summary["images"] if r["mode"] == "source" and r["samples"] == 1]
    assert exact and all(r["max"] <= BOUND for r in exact), exact
    assert all((tmp_path / r["figure"]).is_file() for r in summary["images"] if "figure" in r)
    s = summary["specular_summary"]
    assert s["cycles/bsdf"]["median"] <= 0.05 and s["cycles/bsdf"]["worst"] <= 0.10
    assert s["cycles/osl"]["worst"] <= 0.02
    assert s["cycles/bsdf"]["median"] < min(s["cycles/sourceio"]["median"], s["cycles/plumber"]["median"])
    # extreme suite: nothing non-finite in either mode; Source-exact within 2/255 in every case
    cases = {r["case"] for r in summary["extremes"]}
    assert {e.label for e in report.QUICK_EXTREMES} <= cases
    for r in summary["extremes"]:
        assert r["nan"] == 0 and r["inf"] == 0, r
        assert not r["verdict"].startswith("FAIL"), r
        if r["mode"] == "source" and "max" in r:
            assert r["max"] <= BOUND, r
            assert r["normal_length_min"] > 0.99, r  # zero-length texels fall back to the vertex normal
        if r["mode"] == "source" and "beauty_max" in r:
            assert r["over_half"] == 0 and r["beauty_max"] <= report.HALF_MAX, r  # the half-float guard
    # error floors per engine and mode, in the summary and the report
    floors = {(f["engine"], f["mode"]) for f in data["floors"] if f["material"] == "all"}
    assert floors == {("cycles", "source"), ("cycles", "blender")}
    assert all(f["samples"] in (1, 4, 16) and f["seconds"] > 0 for f in data["floors"])
    assert "Error floor" in (tmp_path / "report.md").read_text()
    assert data["plot"]["x_seconds"][0] < data["plot"]["x_seconds"][1]


@pytest.mark.render
def test_extremes_eevee(tmp_path):
    """One EEVEE case per hazard of its own: zero-length normals (its Normal Map node returns 0,
    where Cycles falls back itself) and the half-float beauty (saturates at 65504)."""
    from source_phong_addon.harness import report

    folder = report.write_extreme_files(tmp_path)
    case = next(e for e in report.EXTREMES if e.label == "normal map: zero-length texels")
    rows = report.extreme_suite("eevee", LOBE, folder, resolution=32, cases=[case], bright=(1e5,))
    for r in rows:
        assert r["nan"] == 0 and r["inf"] == 0, r
    exact = next(r for r in rows if r["case"] == case.label and r["mode"] == "source")
    assert exact["max"] <= BOUND and exact["normal_length_min"] > 0.99, exact
    bright = {r["mode"]: r for r in rows if r["case"].startswith("light")}
    assert bright["source"]["beauty_max"] == pytest.approx(report.HALF_MAX) and bright["source"]["over_half"] == 0
    assert 0 < bright["blender"]["beauty_max"] <= report.HALF_MAX  # EEVEE saturates, never Inf


def test_report_cli_usage():
    from source_phong_addon import cli

    with pytest.raises(SystemExit) as exc:
        cli.main(["report", "--out", "/tmp/x", "--materials", "-1"])
    assert exc.value.code == 2
