"""Engine lights (spec §3) and the Blender <-> engine light-unit mapping (core/lights.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from source_phong_addon.core.lights import (
    Light,
    attenuation,
    blender_spot_factor,
    direction_to_light,
    light_from_blender,
    light_from_dict,
    light_to_blender,
    light_to_dict,
    spot_factor,
)

ALBEDO = 0.6


def blender_lambert_point(power: float, d: float, cos_theta: float, albedo: float = ALBEDO) -> float:
    """Blender's diffuse BSDF under a point light of power P: albedo/pi * P/(4 pi d²) * cos θ
    (intensity P/(4 pi) W/sr, irradiance I cos θ/d², Lambert radiance albedo/pi * E)."""
    return albedo / math.pi * power / (4 * math.pi * d * d) * cos_theta


def engine_lambert(light: Light, p, n, albedo: float = ALBEDO) -> np.ndarray:
    """albedo * C * att * saturate(N·L): the engine's Lambert (no 1/pi), per colour channel."""
    p = np.asarray([p], dtype=np.float64)
    cos = max(float(np.dot(direction_to_light(light, p)[0], n)), 0.0)
    return albedo * np.asarray(light.color) * attenuation(light, p)[0] * cos


@pytest.mark.parametrize(("power", "d", "theta"), [(1000.0, 2.0, 0.0), (50.0, 0.5, 60.0), (3.0, 7.0, 85.0)])
def test_point_light_lambert_radiance_matches_blender(power, d, theta):
    # colour·attenuation = P/(4 pi² d²): equal Lambert radiance both ways
    t = math.radians(theta)
    light = light_from_blender("POINT", (1.0, 0.5, 0.25), power, position=(d * math.sin(t), 0.0, d * math.cos(t)))
    assert light.attenuation == (0.0, 0.0, 1.0)
    assert light.color[0] == pytest.approx(power / (4 * math.pi**2))
    got = engine_lambert(light, (0, 0, 0), (0, 0, 1))
    want = blender_lambert_point(power, d, math.cos(t)) * np.array([1.0, 0.5, 0.25])
    assert got == pytest.approx(want, rel=1e-12)
    assert float(light.color[0] * attenuation(light, np.zeros(3))) == pytest.approx(power / (4 * math.pi**2 * d * d))


@pytest.mark.parametrize(("strength", "theta"), [(1.0, 0.0), (4.5, 30.0), (10.0, 80.0)])
def test_sun_lambert_radiance_matches_blender(strength, theta):
    # sun of strength S (irradiance W/m²): albedo/pi * S cos θ == albedo * (S/pi) * cos θ
    t = math.radians(theta)
    light = light_from_blender("SUN", (1.0, 1.0, 1.0), strength, direction=(-math.sin(t), 0.0, -math.cos(t)))
    assert light.type == "directional" and light.color[0] == pytest.approx(strength / math.pi)
    got = engine_lambert(light, (5.0, -3.0, 2.0), (0, 0, 1))
    assert got == pytest.approx([ALBEDO / math.pi * strength * math.cos(t)] * 3, rel=1e-12)


def test_spot_inside_the_cone_is_the_point_light():
    # Blender spots are point lights clipped by a cone; inside the inner cone both factors are 1
    spot = light_from_blender("SPOT", (1, 1, 1), 200.0, position=(0, 0, 3), direction=(0, 0, -1),
                              spot_size=math.radians(60), spot_blend=0.3)
    point = light_from_blender("POINT", (1, 1, 1), 200.0, position=(0, 0, 3))
    for p in ((0, 0, 0), (0.3, 0.1, 0)):
        assert engine_lambert(spot, p, (0, 0, 1)) == pytest.approx(engine_lambert(point, p, (0, 0, 1)), rel=1e-12)
    assert engine_lambert(spot, (0, 0, 0), (0, 0, 1))[0] == pytest.approx(blender_lambert_point(200.0, 3.0, 1.0))


def test_spot_cone_mapping_against_blenders_smoothstep():
    size, blend = math.radians(70.0), 0.4
    spot = light_from_blender("SPOT", (1, 1, 1), 1.0, direction=(0, 0, -1), spot_size=size, spot_blend=blend)
    assert spot.outer_angle == pytest.approx(size) and spot.exponent == 1.0
    cos_outer = math.cos(size / 2)
    cos_inner = cos_outer + (1 - cos_outer) * blend
    assert math.cos(spot.inner_angle / 2) == pytest.approx(cos_inner)
    cosines = np.linspace(cos_outer - 0.05, 1.0, 2001)
    engine = spot_factor(spot, cosines)
    blender = blender_spot_factor(cosines, size, blend)
    outside, inside = cosines <= cos_outer, cosines >= cos_inner
    assert np.all(engine[outside] <= 1e-4) and np.all(blender[outside] == 0.0)  # engine floor max(1e-4, ·)^1
    assert np.all(engine[inside] == 1.0) and np.all(blender[inside] == 1.0)
    # documented approximation: linear ramp vs smoothstep differ by at most 1/(6 sqrt 3) ≈ 0.0962
    assert np.abs(engine - blender).max() == pytest.approx(1 / (6 * math.sqrt(3)), abs=1e-3)


def test_spot_factor_follows_spec_3():
    # spot = saturate(pow(max(1e-4, (cos - cos(phi/2)) / (cos(theta/2) - cos(phi/2))), falloff))
    light = Light("spot", direction=(0, 0, -1), inner_angle=math.radians(40), outer_angle=math.radians(80),
                  exponent=2.0)
    ci, co = math.cos(math.radians(20)), math.cos(math.radians(40))
    mid = 0.5 * (ci + co)
    assert spot_factor(light, np.array([mid]))[0] == pytest.approx(0.25)
    assert spot_factor(light, np.array([0.0]))[0] == pytest.approx(1e-8)  # max(1e-4, ·)² outside
    # SetLight clamps: phi <= pi, theta <= phi - 1e-3
    wide = Light("spot", direction=(0, 0, -1), inner_angle=4.0, outer_angle=4.0)
    ci, co = wide.spot_cosines()
    assert co == pytest.approx(math.cos(math.pi / 2), abs=1e-15) and ci == pytest.approx(math.cos((math.pi - 1e-3) / 2))


def test_attenuation_terms_and_directional():
    p = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, -2.0]])
    light = Light("point", position=(0, 0, 2), attenuation=(1.0, 0.5, 0.25))
    assert attenuation(light, p) == pytest.approx([1 / 3, 1 / (1 + 2 + 4)])
    sun = Light("directional", direction=(0, 0, -2))
    assert attenuation(sun, p).tolist() == [1.0, 1.0]
    assert direction_to_light(sun, p).tolist() == [[0.0, 0.0, 1.0], [0.0, 0.0, 1.0]]
    # spec §3: all-zero attenuation means a0 = 1
    assert Light("point", attenuation=(0, 0, 0)).attenuation == (1.0, 0.0, 0.0)


def test_light_at_the_surface_stays_finite():
    light = Light("point", position=(1.0, 2.0, 3.0))
    att = attenuation(light, np.array([1.0, 2.0, 3.0]))
    assert np.isfinite(att) and att == pytest.approx(1e9)
    assert direction_to_light(light, np.array([1.0, 2.0, 3.0])).tolist() == [0.0, 0.0, 0.0]


def test_round_trip_blender_engine_blender():
    for kind, extra in (("POINT", {}), ("SUN", {}), ("SPOT", {"spot_size": 1.1, "spot_blend": 0.25})):
        light = light_from_blender(kind, (0.2, 0.4, 0.8), 123.0, (1, 2, 3), (0, 0.6, -0.8), **extra)
        back = light_to_blender(light)
        assert back["kind"] == kind
        assert back["energy"] == pytest.approx(123.0 * 0.8)  # colour normalised to max 1
        assert back["color"] == pytest.approx([0.25, 0.5, 1.0])
        for key, value in extra.items():
            assert back[key] == pytest.approx(value)
    with pytest.raises(ValueError, match="not inverse-square"):
        light_to_blender(Light("point", attenuation=(1.0, 0.0, 0.0)))
    with pytest.raises(ValueError, match="no engine equivalent"):
        light_from_blender("MESH", (1, 1, 1), 10.0)  # AREA maps (tests/core/test_area_light.py)


def test_json_form_round_trips_and_reports_errors():
    light = light_from_blender("SPOT", (1, 1, 1), 10.0, (0, 0, 3), (0, 0, -1), spot_size=0.8, spot_blend=0.1,
                               name="key")
    assert light_from_dict(light_to_dict(light)) == light
    assert light_from_dict(light_to_dict(light)).blender["energy"] == 10.0
    with pytest.raises(ValueError, match="lights\\[1\\]: unknown keys"):
        light_from_dict({"type": "point", "colour": [1, 1, 1]}, "lights[1]")
    with pytest.raises(ValueError, match="type 'area'"):
        light_from_dict({"type": "area"})
    with pytest.raises(ValueError, match="finite"):
        light_from_dict({"type": "point", "color": [1, float("inf"), 1]})
