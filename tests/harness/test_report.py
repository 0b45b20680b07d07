"""The quick accuracy report runs end to end (Cycles, small resolution, few samples)."""

from __future__ import annotations

import json
import math

import pytest

from source_phong_addon.harness.compare import BOUND


@pytest.mark.render
def test_quick_report_cycles(tmp_path, samples):
    from source_phong_addon.harness import report
    from source_phong_addon.harness.materials import load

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
    # extreme suite: nothing non-finite in either mode
    assert summary["extremes"]
    for r in summary["extremes"]:
        assert r["nan"] == 0 and r["inf"] == 0, r
        if r["mode"] == "source" and "max" in r:
            assert math.isfinite(r["max"])


def test_report_cli_usage():
    from source_phong_addon import cli

    with pytest.raises(SystemExit) as exc:
        cli.main(["report", "--out", "/tmp/x", "--materials", "-1"])
    assert exc.value.code == 2
