"""``source-phong inspect``: the JSON schema, exit codes, and golden resolved materials."""

from __future__ import annotations

import json
import os

import pytest

from source_phong_addon import cli
from source_phong_addon.harness.corpus import missing_reason

from .golden_cases import CASES, GOLDEN, case_root, golden_name, render

REGEN = os.environ.get("SOURCE_PHONG_REGEN_GOLDEN") == "1"


def run_json(capsys, *argv):
    rc = cli.main(["inspect", "--json", *argv])
    out = capsys.readouterr().out
    return rc, json.loads(out)


def test_schema_on_the_wiki_example(capsys, samples):
    rc, p = run_json(capsys, str(samples / "materials/models/sample/alyx_face.vmt"))
    assert rc == 0
    assert list(p) == ["shader", "profile", "params", "phong", "shading", "opacity", "textures", "warnings",
                       "unsupported", "missing_textures"]
    assert p["shader"] == "vertexlitgeneric" and p["profile"] == "sdk2013-mp"
    ph = p["phong"]
    assert set(ph) == {"enabled", "fastpath", "exponent", "boost", "fresnel_ranges", "tint", "mask", "rim"}
    assert ph["enabled"] is True and ph["fastpath"] is False
    assert ph["exponent"] == {"source": "texture", "value": None, "factor": 0.0}  # per texel: 1 + 149 R
    assert ph["boost"] == 6.0 and ph["fresnel_ranges"] == [0.05, 0.5, 1.0] and ph["tint"] == [1.0, 1.0, 1.0]
    assert ph["mask"] == "bump_alpha"
    assert ph["rim"] == {"enabled": False, "exponent": 4.0, "boost": 1.0, "mask": 0.0}
    assert p["params"]["$phongboost"]["value"] == 6.0
    assert p["params"]["$phongboost"]["source"].endswith("alyx_face.vmt:13")
    assert p["params"]["$phongfresnelranges"]["value"] == [0.05, 0.5, 1.0]
    roles = {t["role"]: t for t in p["textures"]}
    assert set(roles) == {"base", "bump", "exponent"}
    for t in roles.values():
        assert {"path", "found", "format", "size", "role", "stand_in"} <= set(t)
        assert t["found"] and t["stand_in"] is None
    assert p["missing_textures"] == []
    assert p["shading"] == {"model": "vertexlitgeneric", "half_lambert": True, "luminance_phong_mask": 0.0,
                            "selfillum": False, "detail": None}
    assert p["opacity"] == {"alpha": 1.0, "translucent": False, "alpha_test": False, "alpha_test_reference": 0.7,
                            "additive": False, "nocull": False, "vertex_alpha": False}
    assert roles["base"]["path"] == "models/sample/alyx_faceandhair"
    assert isinstance(p["warnings"], list) and p["unsupported"] == []


def test_wiki_vs_code_warnings(capsys, tmp_path):
    vmt = tmp_path / "w.vmt"
    vmt.write_text("VertexLitGeneric { $bumpmap n $phong 1 $basemapluminancephongmask 1 $invertphongmask 1 }")
    rc, p = run_json(capsys, str(vmt))
    assert rc == 0
    text = "\n".join(p["warnings"])
    assert "not the wiki's default 5" in text
    assert "SDK 2013 has no luminance mask" in text
    assert "only the envmap mask" in text
    assert "$basemapluminancephongmask" in p["unsupported"]
    rc, p = run_json(capsys, str(vmt), "--profile", "rd")
    assert p["profile"] == "rd" and "$basemapluminancephongmask" not in p["unsupported"]


def test_missing_textures_listed_by_role(capsys, tmp_path):
    vmt = tmp_path / "materials" / "m.vmt"
    vmt.parent.mkdir()
    vmt.write_text('VertexLitGeneric { $basetexture gone/base $bumpmap gone/normal $phong 1 $envmap env_cubemap '
                   '$selfillum 1 }')
    rc, p = run_json(capsys, str(vmt))
    assert rc == 0
    assert p["missing_textures"] == [
        {"role": "base", "path": "materials/gone/base.vtf", "reason": "not found", "stand_in": "error"},
        {"role": "bump", "path": "materials/gone/normal.vtf", "reason": "not found", "stand_in": "error"},
    ]
    roles = {t["role"]: t for t in p["textures"]}
    assert roles["base"]["found"] is False and roles["base"]["stand_in"] == "error"
    assert roles["envmap"]["stand_in"] == "env_cubemap"  # the map's cubemap: not a missing file
    # the error texture is opaque, so the engine clears $selfillum (spec §2.9)
    assert p["shading"]["selfillum"] is False and "opaque" in p["params"]["$selfillum"]["source"]
    rc, p = run_json(capsys, str(vmt), "--missing", "neutral")
    assert [m["stand_in"] for m in p["missing_textures"]] == ["neutral", "neutral"]
    assert cli.main(["inspect", str(vmt)]) == 0
    text = capsys.readouterr().out
    assert "base          gone/base [MISSING: error texture]" in text
    assert "missing bump: materials/gone/normal.vtf (not found)" in text
    assert "opacity: opaque" in text and "shading: vertexlitgeneric, half-Lambert" in text


def test_profile_choice_and_text_output(capsys, samples):
    rc = cli.main(["inspect", str(samples / "materials/models/sample/rimlight.vmt"), "--profile", "sdk2013-sp"])
    out = capsys.readouterr().out
    assert rc == 0 and "(sdk2013-sp)" in out and "rim: exponent 2.0, boost 1.5" in out


def test_exit_codes(capsys, tmp_path):
    bad = tmp_path / "bad.vmt"
    bad.write_text("\n\n")
    rc, p = run_json(capsys, str(bad))
    assert rc == 1 and p["error"].startswith(f"{bad}:1:1: expected a shader name")
    with pytest.raises(SystemExit) as exc:
        cli.main(["inspect", str(tmp_path / "missing.vmt")])
    assert exc.value.code == 2
    with pytest.raises(SystemExit) as exc:
        cli.main(["inspect", str(bad), "--profile", "nope"])
    assert exc.value.code == 2


def test_patch_cycle_reports_an_error(capsys, tmp_path):
    (tmp_path / "materials").mkdir()
    (tmp_path / "materials/a.vmt").write_text('patch { include "materials/a.vmt" }')
    rc, p = run_json(capsys, str(tmp_path / "materials/a.vmt"))
    assert rc == 1 and "cycle" in p["error"]


@pytest.mark.parametrize("case", CASES, ids=lambda c: c.rsplit("/", 1)[-1])
def test_golden(case):
    """Goldens were checked by hand against the spec (see the report); regenerate with
    SOURCE_PHONG_REGEN_GOLDEN=1 and read the diff before committing."""
    if case_root(case) is None:
        pytest.skip(f"{case} is not in the shipped fixtures: {missing_reason()}")
    path = GOLDEN / golden_name(case)
    got = render(case)
    if REGEN:
        path.write_text(got)
    assert path.exists(), f"missing golden {path.name}: run with SOURCE_PHONG_REGEN_GOLDEN=1"
    assert json.loads(got) == json.loads(path.read_text())


def test_enough_goldens():
    assert len(CASES) >= 20 and len(set(map(golden_name, CASES))) == len(CASES)
