"""core/proxies: translation to simple expressions agrees with the reference evaluator, and the
reference follows the engine's proxy definitions (checked by hand here)."""

from __future__ import annotations

import math
import re

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from source_phong_addon.core import proxies as P
from source_phong_addon.core.resolve import read_material

FPS = 24.0
# what Blender's simple-expression evaluator accepts (no **, no %, no attribute access)
ALLOWED = re.compile(r"^[\s\d.eE+\-*/()<>=!,a-z_]*$")
NAMES = {"frame", "sin", "cos", "floor", "trunc", "fmod", "min", "max", "abs", "pow", "pi", "if", "else",
         "or", "and", "not", "e"}


def mat(tmp_path, body: str, head: str = '$basetexture x\n$phong 1\n'):
    d = tmp_path / "materials"
    d.mkdir(exist_ok=True)
    p = d / "m.vmt"
    p.write_text("VertexLitGeneric\n{\n" + head + body + "\n}\n")
    return read_material(p)


def expr_ok(e: P.Scalar) -> None:
    if isinstance(e, float):
        return
    assert len(e) <= P.MAX_EXPR and ALLOWED.match(e), e
    assert "**" not in e and "%" not in e
    words = set(re.findall(r"[a-z_]\w*", e)) - NAMES
    assert all(re.fullmatch(r"v\d+", w) for w in words), (e, words)


def check(m, frames=(0, 1, 5, 17, 48, 240, 1001), counts=None):
    """Every translated input evaluates like the reference at ``frames``."""
    counts = counts or {}
    chain = P.translate(m, FPS, counts)
    tg = P.targets(m, chain, P.time_expr(FPS))
    for _name, e in tg.bindings:
        expr_ok(e)
    for f in frames:
        ref = P.reference_targets(m, f / FPS, counts)
        for name, comps in tg.inputs.items():
            for c, want in zip(comps, ref.inputs[name], strict=True):
                expr_ok(c)
                assert P.eval_expr(c, f, tg.bindings) == pytest.approx(want, rel=1e-9, abs=1e-12), (name, f)
        for role, comps in tg.transforms.items():
            for c, want in zip(comps, ref.transforms[role], strict=True):
                assert P.eval_expr(c, f, tg.bindings) == pytest.approx(want, abs=1e-9)
        for role, c in tg.frames.items():
            assert P.eval_expr(c, f, tg.bindings) == ref.frames[role]
    return tg


def test_sine_defaults_and_by_hand(tmp_path):
    m = mat(tmp_path, "Proxies { Sine { resultVar $phongboost } }")
    check(m)
    for t in (0.0, 0.125, 0.3, 2.75):
        want = math.sin(2 * math.pi * t) * 0.5 + 0.5  # period 1, min 0, max 1
        assert P.reference_targets(m, t).inputs["Phong Boost"][0] == pytest.approx(want)
    m = mat(tmp_path, "Proxies { Sine { sinePeriod 0 sineMin 2 sineMax 4 timeOffset 0.5 resultVar $phongboost } }")
    check(m)
    t = 0.2  # period 0 -> 1
    assert P.reference_targets(m, t).inputs["Phong Boost"][0] == pytest.approx(
        2 + 2 * (math.sin(2 * math.pi * (t - 0.5)) * 0.5 + 0.5))


def test_chain_with_components_and_scratch_vars(tmp_path):
    m = mat(tmp_path, '''$k 3
$phongtint "[0.2 0.4 0.6]"
Proxies
{
    LinearRamp { rate 0.5 initialValue 1 resultVar $ramp }
    Multiply { srcVar1 $ramp srcVar2 $k resultVar $scaled }
    Subtract { srcVar1 $scaled srcVar2 "$phongtint[2]" resultVar "$phongtint[0]" }
    Divide { srcVar1 $phongtint srcVar2 $k resultVar $selfillumtint }
    Add { srcVar1 $ramp srcVar2 $k resultVar $color }
    Clamp { srcVar1 $scaled min 5 max 2 resultVar $rimlightboost }
}''')
    tg = check(m)
    t = 3.0
    r = P.reference_targets(m, t)
    ramp = 0.5 * t + 1
    assert r.inputs["Phong Tint"] == pytest.approx((ramp * 3 - 0.6, 0.4, 0.6))
    # vector Divide after the component write: reads the updated $phongtint
    assert r.inputs["Selfillum Tint"] == pytest.approx(((ramp * 3 - 0.6) / 3, 0.4 / 3, 0.6 / 3))
    assert r.inputs["Color"] == pytest.approx((ramp + 3,) * 3)  # > 1: the gamma table passes it
    assert r.inputs["Rim Boost"][0] == pytest.approx(min(max(ramp * 3, 2), 5))  # min > max swapped
    assert isinstance(tg.inputs["Phong Tint"][1], float)  # untouched components stay constants


def test_vector_result_type_from_sources_and_float_broadcast(tmp_path):
    m = mat(tmp_path, '''$v "[1 2 3]"
Proxies
{
    Equals { srcVar1 $v resultVar $copy }
    Multiply { srcVar1 $copy srcVar2 $copy resultVar $envmaptint }
    Sine { resultVar $selfillumtint }
}''', head="$basetexture x\n$phong 1\n$envmap env\n$selfillum 1\n")
    check(m)
    r = P.reference_targets(m, 0.25)
    assert r.inputs["Envmap Tint"] == pytest.approx((1, 4, 9))
    assert r.inputs["Selfillum Tint"] == pytest.approx((1.0, 1.0, 1.0))  # SetFloatResult fills all


def test_select_first_if_nonzero_and_divide_by_zero(tmp_path):
    m = mat(tmp_path, '''$zero 0
$v0 "[0.001 0 0]"
$v1 "[0.5 0.5 0.5]"
Proxies
{
    Sine { sineMin -1 sineMax 1 resultVar $s }
    SelectFirstIfNonZero { srcVar1 $s srcVar2 $zero resultVar $phongboost }
    SelectFirstIfNonZero { srcVar1 $v0 srcVar2 $v1 resultVar $phongtint }
    Divide { srcVar1 $s srcVar2 $zero resultVar $phongexponent }
}''', head="$basetexture x\n$phong 1\n$phongexponent 10\n")
    check(m)
    r = P.reference_targets(m, 0.125)
    assert r.inputs["Phong Tint"] == pytest.approx((0.5, 0.5, 0.5))  # |x| < 0.01 counts as zero
    assert r.inputs["Phong Exponent"][0] == pytest.approx(math.sin(2 * math.pi * 0.125))


def test_texture_scroll_and_animated_texture(tmp_path):
    m = mat(tmp_path, '''Proxies
{
    TextureScroll { textureScrollVar $basetexturetransform textureScrollRate -0.7 textureScrollAngle 30
                    textureScale 2 }
    AnimatedTexture { animatedTextureVar $basetexture animatedTextureFrameNumVar $frame
                      animatedTextureFrameRate 12 }
    AnimatedTexture { animatedTextureVar $bumpmap animatedTextureFrameNumVar $bumpframe animationNoWrap 1 }
}''', head="$basetexture x\n$bumpmap y\n$phong 1\n")
    counts = {"$basetexture": 5, "$bumpmap": 3}
    check(m, counts=counts)
    t = 1.3
    r = P.reference_targets(m, t, counts)
    s = t * math.cos(math.radians(30)) * -0.7
    tt = t * math.sin(math.radians(30)) * -0.7
    assert r.transforms["base"] == pytest.approx((2.0, s - math.floor(s), tt - math.floor(tt)))
    assert r.frames["base"] == int(12 * t) % 5
    assert r.frames["bump"] == 2  # 15 fps default, no wrap: holds the last frame
    assert P.reference_targets(m, 0.1, counts).frames["bump"] == 1


def test_unsupported_and_malformed_proxies_are_reported(tmp_path):
    m = mat(tmp_path, '''Proxies
{
    Add { srcVar1 $a resultVar $b }
    UniformNoise { resultVar $phongboost }
    AnimatedTexture { animatedTextureVar $basetexture animatedTextureFrameNumVar $frame }
}''')
    assert "Proxies: UniformNoise" in m.unsupported
    chain = P.translate(m, FPS)
    assert any("needs resultVar, srcVar1, srcVar2" in n and "m.vmt:7:" in n for n in chain.notes)
    assert any("no loaded frames" in n for n in chain.notes)
    assert chain.written == []
    with pytest.raises(ValueError, match="fps"):
        P.translate(m, 0)


def test_long_chains_are_split_into_bindings(tmp_path):
    body = "Proxies {\n Sine { sinePeriod 3 resultVar $a0 }\n"
    for i in range(12):
        body += f' Add {{ srcVar1 $a{i} srcVar2 $a{i} resultVar $a{i + 1} }}\n'
    body += " Sine { sinePeriod $a12 sineMax $a3 resultVar $phongboost }\n}"
    tg = check(mat(tmp_path, body))
    assert tg.bindings  # else some expression would exceed Blender's 255 characters


@settings(max_examples=40, deadline=None)
@given(rate=st.floats(-5, 5), init=st.floats(-2, 2), angle=st.floats(-360, 360), frame=st.integers(0, 5000))
def test_translation_matches_reference(tmp_path_factory, rate, init, angle, frame):
    tmp = tmp_path_factory.mktemp("h")
    m = mat(tmp, f'''Proxies
{{
    LinearRamp {{ rate {rate!r} initialValue {init!r} resultVar $r }}
    Clamp {{ srcVar1 $r min -1 max 1 resultVar $c }}
    Multiply {{ srcVar1 $c srcVar2 $r resultVar $color2 }}
    TextureScroll {{ textureScrollVar $basetexturetransform textureScrollRate $c textureScrollAngle {angle!r} }}
    Sine {{ sinePeriod $r resultVar $alpha }}
}}''', head="$basetexture x\n$phong 1\n$translucent 1\n")
    check(m, frames=(frame,))


def test_values_from_unsupported_proxies_leave_the_static_value(tmp_path):
    m = mat(tmp_path, '''$color2 "[0.5 0.5 0.5]"
Proxies
{
    YellowLevel { resultVar $yellow }
    Multiply { srcVar1 $color2 srcVar2 $yellow resultVar $color2 }
    Sine { resultVar $phongboost }
}''')
    tg = check(m)
    assert "Color" not in tg.inputs and "Phong Boost" in tg.inputs
    assert any("reads $yellow, written by the unsupported proxy YellowLevel" in n for n in tg.notes)
