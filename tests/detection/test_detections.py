"""Detection records: to_dict / from_dict round trips, and malformed records are RecordErrors."""

import json

import numpy as np
import pytest

import visionfit as vf
from visionfit.detection.detections import fit_result_from_dict


@pytest.fixture(scope="module")
def record():
    yy, xx = np.mgrid[0:100, 0:120]
    img = np.where(((xx - 60.5) / 30) ** 2 + ((yy - 50) / 18) ** 2 <= 1, 200, 40).astype(np.uint8)
    (found,) = vf.detect(img)
    return found, json.loads(json.dumps(found.to_dict()))


def test_a_record_round_trips_through_json(record):
    found, d = record
    back = vf.Detection.from_dict(d)
    assert back.ellipse == found.ellipse and back.score == found.score
    assert np.array_equal(back.points, found.points)
    assert back.fit.to_dict() == found.fit.to_dict()


def _with(d, **changes):
    out = dict(d)
    for key, value in changes.items():
        if value is _DROP:
            del out[key]
        else:
            out[key] = value
    return out


_DROP = object()


@pytest.mark.parametrize(("changes", "said"), [
    ({"score": _DROP}, "it has no 'score'"),
    ({"score": "high"}, "could not convert"),
    ({"points": [[1.0, 2.0, 3.0]]}, "points must be (N, 2)"),
    ({"ellipse": {"center": (0, 0)}}, "'center', 'semi_axes' and 'angle'"),
    ({"ellipse": {"center": (0, 0), "semi_axes": (-1, 2), "angle": 0}}, "semi-axes must be positive"),
    ({"fit": {}}, "not a fit result record: it has no 'coefficients'"),
    ({"fit": None}, "not a fit result record: expected a dict, got NoneType"),
    ({"edges": [1]}, "not a detection record"),
])
def test_a_malformed_record_is_a_record_error_saying_what_is_wrong(record, changes, said):
    _, d = record
    with pytest.raises(vf.RecordError) as caught:
        vf.Detection.from_dict(_with(d, **changes))
    assert said in str(caught.value)


@pytest.mark.parametrize("value", [None, "detection", 3, [1, 2]])
def test_a_record_that_is_no_dict_is_a_record_error(value):
    with pytest.raises(vf.RecordError, match="expected a dict"):
        vf.Detection.from_dict(value)
    with pytest.raises(vf.RecordError, match="expected a dict"):
        fit_result_from_dict(value)


def test_record_errors_are_visionfit_errors():
    assert issubclass(vf.RecordError, vf.VisionfitError) and issubclass(vf.RecordError, ValueError)
