"""Points far from the origin: one rule for fit and fit_many, backed by measurement."""

import importlib.util
import math
from pathlib import Path

import numpy as np
import pytest

import visionfit as vf
from visionfit.fitting.validation import (
    MAX_RAW_OFFSET_RATIO,
    PATON_RAW_RADIUS,
    RAW_ERROR_AT_GUARD,
)

SCRIPT = Path(__file__).resolve().parents[2] / "scripts" / "raw_offset_error.py"
RAW = ("paton", "rosin", "gander", "bookstein", "fitzgibbon")


def _script():
    spec = importlib.util.spec_from_file_location("raw_offset_error", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_guard_is_where_the_measured_raw_error_stays_below_its_stated_bound():
    measured = _script().worst(MAX_RAW_OFFSET_RATIO)
    assert max(max(v for v in pair if not math.isnan(v)) for pair in measured.values()) <= RAW_ERROR_AT_GUARD


def _outcome(result_or_error):
    if isinstance(result_or_error, vf.FitResult):
        if result_or_error.status == "error":
            return "error", result_or_error.message
        return result_or_error.kind, result_or_error.ellipse
    return "error", str(result_or_error)


def _single(points, method, **options):
    try:
        return vf.fit(points, method, **options)
    except vf.FitError as exc:
        return exc


INTEGER_POINTS_NEAR_1E12 = np.array([[10**12 + 3, 10**12], [10**12, 10**12 + 2], [10**12 - 3, 10**12],
                                     [10**12, 10**12 - 2], [10**12 + 2, 10**12 + 1], [10**12 - 2, 10**12 - 1]])


@pytest.mark.parametrize("method", RAW)
@pytest.mark.parametrize("case", ["integers near 1e12", "sample + 1e6", "sample + 1e5", "sample + 3e4", "sample + 100"])
def test_fit_and_fit_many_follow_one_rule(method, case):
    sample = vf.Ellipse((0, 0), (120, 45), 0.5).sample(40, 0, 4.0)
    points = {"integers near 1e12": INTEGER_POINTS_NEAR_1E12, "sample + 1e6": sample + 1e6,
              "sample + 1e5": sample + 1e5, "sample + 3e4": sample + 3e4,      # 1557 and 467 spreads out
              "sample + 100": sample + 100}[case]
    single = _outcome(_single(points, method))
    alone, mixed = (_outcome(r) for r in (vf.fit_many([points], method)[0],
                                          vf.fit_many([points, sample, sample[:20]], method)[0]))
    for batch in (alone, mixed):
        assert batch[0] == single[0]
        if single[0] == "error":
            assert batch[1] == single[1]
        else:
            assert math.dist(batch[1].center, single[1].center) <= 1e-7 * single[1].a
            np.testing.assert_allclose(batch[1].semi_axes, single[1].semi_axes, rtol=1e-7)
    if case in ("integers near 1e12", "sample + 1e6", "sample + 1e5"):
        assert single[0] == "error" and "normalize=True" in single[1]
        assert vf.fit(points, method, normalize=True).status == "solved"


def test_the_refusal_names_the_method_called_and_the_argument():
    points = vf.Ellipse((0, 0), (120, 45), 0.5).sample(40) + 1e6
    with pytest.raises(vf.FitError) as caught:
        vf.fit(points, "geometric", init="paton", normalize=False)
    message = str(caught.value)
    assert message.startswith("geometric: its paton start:") and "pass normalize=True" in message
    with pytest.raises(vf.FitError, match=r"^fitzgibbon: the points lie .* pass normalize=True$"):
        vf.fit(points, "fitzgibbon")


PATON_SCRIPT = SCRIPT.with_name("paton_scale_error.py")


@pytest.mark.parametrize("scale", [1e-4, 1e-9, 1e-12, 1e14, 1e20])
def test_paton_refuses_raw_scales_where_its_answer_is_rounding(scale):
    # exact points on an ellipse: raw paton returned a hyperbola ("solved") from 1e-9 down and
    # from 5e13 up, and centres off by 3e-6 of the axis at 1e-4
    points = vf.Ellipse((0.3, -0.2), (2.0, 1.0), 0.4).sample(8) * scale
    single = _outcome(_single(points, "paton"))
    assert single[0] == "error" and "pass normalize=True" in single[1]
    for batch in (vf.fit_many([points], "paton")[0], vf.fit_many([points, points / scale], "paton")[0]):
        assert _outcome(batch) == single
    e = vf.fit(points, "paton", normalize=True).ellipse
    np.testing.assert_allclose(np.divide(e.semi_axes, scale), (2.0, 1.0), rtol=1e-9)
    assert vf.fit(points / scale, "paton").kind == "ellipse"     # the same shape at unit scale is fitted


def test_paton_is_kept_where_the_measured_scale_error_stays_below_the_guards_bound():
    spec = importlib.util.spec_from_file_location("paton_scale_error", PATON_SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    cases = list(module.shapes(count=12))
    low, high = PATON_RAW_RADIUS
    for radius, ratio, inside in ((low, 0.0, 1.01), (low, 100.0, 1.01), (high / 11, 10.0, 0.99), (high, 0.0, 0.99)):
        assert max(module.error(u, d, radius, ratio) for u, d in cases) <= RAW_ERROR_AT_GUARD
        points = (cases[0][0] + ratio * np.array([0.6, 0.8])) * radius * inside
        assert vf.fit(points, "paton").kind == "ellipse"
