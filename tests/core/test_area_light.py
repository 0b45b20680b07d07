"""Area lights: the engine's spot with the far field of a one-sided Lambertian emitter
(core.lights module docstring, docs/formats.md §2)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from source_phong_addon.core.lights import attenuation, light_from_blender


def test_area_light_is_the_spot_with_its_far_field():
    power, rgb = 40.0, (1.0, 0.5, 0.25)
    light = light_from_blender("AREA", rgb, power, position=(0.0, 0.0, 2.0), direction=(0.0, 0.0, -1.0))
    assert light.type == "spot" and light.outer_angle == math.pi and light.inner_angle == 0.0
    assert light.color == pytest.approx(tuple(power / math.pi**2 * c for c in rgb), rel=1e-15)
    rng = np.random.default_rng(3)
    points = rng.uniform(-5.0, 5.0, (200, 3))
    to = points - np.array([0.0, 0.0, 2.0])
    d = np.linalg.norm(to, axis=1)
    cos_a = to[:, 2] * -1.0 / d  # angle from the light's normal (-Z)
    # Lambert radiance under the Blender light, (a/pi) E with E = (P/pi) max(cos a, 0) / d^2, equals
    # the engine's a C att (spec §3) with C = P/pi^2: att = max(cos a, 0) / d^2 (the spec's 1e-4
    # floor on the ramp below the horizon aside: saturate(max(1e-4, cos a)) is 1e-4 there).
    want = np.maximum(cos_a, 1e-4) / d**2
    got = attenuation(light, points)
    assert np.allclose(got, want, rtol=1e-12, atol=0.0)


def test_point_and_area_of_the_same_power_differ_by_their_intensities():
    # P/(4 pi) W/sr in every direction against P/pi on the area's axis: 4 times brighter there.
    area = light_from_blender("AREA", (1.0, 1.0, 1.0), 10.0)
    point = light_from_blender("POINT", (1.0, 1.0, 1.0), 10.0)
    assert area.color[0] == pytest.approx(4.0 * point.color[0], rel=1e-15)
