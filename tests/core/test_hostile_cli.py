"""The CLI on hostile input and hostile surroundings: strict JSON, a closed pipe, binary files,
errors as one line (never a traceback)."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import pytest

from source_phong_addon.cli import EXIT_PIPE, finite_json

REPO = Path(__file__).resolve().parents[2]
ENV = {**os.environ, "PYTHONPATH": str(REPO)}


def _cli(*args: str, **kw) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "source_phong_addon", *args], capture_output=True, text=True,
                          cwd=REPO, timeout=300, env=ENV, **kw)


def _strict(text: str):
    def refuse(name):
        raise ValueError(f"not JSON: {name}")

    return json.loads(text, parse_constant=refuse)


def test_finite_json_rewrites_every_non_finite_float():
    payload, n = finite_json({"a": [1.0, math.inf, {"b": -math.inf}], "c": (math.nan, 2), "d": "inf"})
    assert n == 3
    assert payload == {"a": [1.0, "inf", {"b": "-inf"}], "c": ["nan", 2], "d": "inf"}


def test_inspect_json_is_strict_and_warns_about_infinite_values(tmp_path):
    vmt = tmp_path / "materials" / "inf.vmt"
    vmt.parent.mkdir()
    vmt.write_text("VertexLitGeneric\n{\n $phong 1\n $bumpmap x\n $phongboost 1e999\n}\n")
    run = _cli("inspect", str(vmt), "--json")
    assert run.returncode == 0, run.stderr
    out = _strict(run.stdout)
    assert out["params"]["$phongboost"]["value"] is None  # docs/inspect.md: params as null
    assert out["phong"]["boost"] == "inf"  # ... any other number as a string
    assert f"{vmt}:5: $phongboost: the number is beyond float range (infinite)" in out["warnings"]
    assert any("non-finite number(s) written as the strings" in w for w in out["warnings"])


def test_closed_pipe_is_quiet(tmp_path):
    """``inspect --json | head -1``: the reader is gone before we write; no traceback, exit 141."""
    vmt = REPO / "sample_vmts" / "materials" / "models" / "sample" / "envmap.vmt"
    proc = subprocess.Popen([sys.executable, "-m", "source_phong_addon", "inspect", str(vmt), "--json"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, cwd=REPO, env=ENV)
    proc.stdout.close()  # the reader went away
    _, err = proc.communicate(timeout=300)
    assert proc.returncode == EXIT_PIPE, err
    assert b"Traceback" not in err and b"BrokenPipe" not in err and b"Exception ignored" not in err


SAMPLE = REPO / "sample_vmts" / "materials" / "models" / "sample"


@pytest.mark.parametrize("content", [bytes(range(256)) * 2, (SAMPLE / "derived" / "base_checker.png").read_bytes(),
                                     (SAMPLE / "envmap.vtf").read_bytes()], ids=["bytes", "png", "vtf"])
def test_binary_vmt_is_a_clear_error(tmp_path, content):
    vmt = tmp_path / "materials" / "garbage.vmt"
    vmt.parent.mkdir()
    vmt.write_bytes(content)
    run = _cli("inspect", str(vmt), "--json")
    assert run.returncode == 1 and "Traceback" not in run.stderr
    out = _strict(run.stdout)
    assert out["error"].startswith(f"{vmt}:") and "expected text KeyValues, found binary data" in out["error"]


def test_broken_gameinfo_is_a_warning_not_a_traceback(tmp_path):
    game = tmp_path / "mod"
    (game / "materials").mkdir(parents=True)
    (game / "gameinfo.txt").write_bytes(bytes(range(256)))
    vmt = game / "materials" / "m.vmt"
    vmt.write_text("VertexLitGeneric { $basetexture x }")
    run = _cli("inspect", str(vmt), "--game", str(game), "--json")
    assert run.returncode == 0 and "Traceback" not in run.stderr, run.stderr
    warnings = _strict(run.stdout)["warnings"]
    assert any(w.startswith(f"search path: {game / 'gameinfo.txt'}:") and "binary data" in w for w in warnings)
