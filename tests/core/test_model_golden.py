"""The model's outputs are bit-identical to its stored goldens (tests/core/model_golden.py).

A refactor of core/model.py must not change one bit of rgb, alpha, the shading normal or any
term on these cases (on the numpy version and SIMD extensions the goldens were made with; on
another platform within a bound derived from pow's ulps, model_golden.PORTABLE_RTOL).
A change of an engine rule updates the goldens explicitly:
SOURCE_PHONG_UPDATE_GOLDENS=1 (see model_golden.py); a missing golden fails.
"""

from __future__ import annotations

import os

import numpy as np
import pytest

from . import model_golden as mg

CASES = mg.cases()
UPDATE = os.environ.get(mg.UPDATE_ENV) == "1"


@pytest.fixture(scope="module", autouse=True)
def _update_goldens():
    if UPDATE:
        mg.update_all()


def test_cases_have_distinct_names():
    assert len({mg.key(c.name) for c in CASES}) == len(CASES)


@pytest.mark.parametrize("kind", mg.GBUFFERS)
@pytest.mark.parametrize("case", CASES, ids=[c.name for c in CASES])
def test_model_is_bit_identical_to_its_golden(case, kind):
    if not mg.path(kind).is_file():
        pytest.fail(f"missing golden {mg.path(kind).name}: generate it with {mg.UPDATE_ENV}=1")
    golden, inputs, made_on = mg.read(kind)
    exact = made_on == mg.platform()
    k = mg.key(case.name)
    if k not in golden:
        pytest.fail(f"no golden for {case.name!r}: regenerate with {mg.UPDATE_ENV}=1")
    changed = mg.inputs_changed(inputs[k].partition("\n")[2], case)
    assert changed is None, (
        f"{case.name}: {changed}: the resolved material or its textures changed (resolver / texture loader, "
        f"not the model); check the change, then regenerate with {mg.UPDATE_ENV}=1")
    got = mg.run(case, kind)
    want = golden[k]
    assert sorted(got) == sorted(want)
    for name, value in want.items():
        problem = mg.compare(got[name], value, exact or name == "coverage")
        assert problem is None, (f"{case.name} on the {kind} G-buffer: {name} {problem} (goldens made on "
                                 f"{made_on!r}, running on {mg.platform()!r})")


def test_the_comparison_is_exact_on_the_goldens_platform_and_bounded_elsewhere():
    value = np.array([[0.25, 3.0, -7.5]])
    one_ulp = np.nextafter(value, np.inf)
    assert mg.compare(value.copy(), value, exact=True) is None
    assert "differs" in mg.compare(one_ulp, value, exact=True)
    assert mg.compare(one_ulp, value, exact=False) is None
    assert "differs" in mg.compare(value + 1e-9, value, exact=False)
    assert "shape" in mg.compare(value[0], value, exact=False)


def test_inputs_check_tolerates_a_new_field_at_its_default_only():
    # a SourceMaterial field added after the goldens were made (e.g. by the resolver) does not
    # invalidate them while it is at its default; a changed field or texel does
    import json
    from dataclasses import replace

    case = next(c for c in CASES if c.inputs)
    data = json.loads(case.inputs)
    assert mg.inputs_changed(case.inputs, case) is None
    without_alpha = dict(data, material={k: v for k, v in data["material"].items() if k != "alpha"})
    assert mg.inputs_changed(json.dumps(without_alpha), case) is None  # alpha = 1.0 is the default
    changed = replace(case, inputs=mg._fingerprint(replace(case.material, boost=123.0), case.textures))
    assert "boost" in mg.inputs_changed(case.inputs, changed)
    not_default = replace(case, inputs=mg._fingerprint(replace(case.material, alpha=0.5), case.textures))
    assert "alpha" in mg.inputs_changed(json.dumps(without_alpha), not_default)
