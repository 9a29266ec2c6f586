"""The studio's JSON API through a real server: answers, refusals and limits."""

from __future__ import annotations

import json

import cv2
import httpx
import numpy as np
import pytest

import visionfit as vf
from visionfit.studio import limits

from .conftest import SAMPLES


def test_the_session_lists_methods_limits_and_the_command_lines_files(studio):
    r = studio.get("/api/session")
    assert r.status_code == 200
    s = r.json()
    assert s["methods"] == list(vf.METHODS)
    assert s["limits"]["max_points"] == limits.MAX_POINTS
    from visionfit.drawing.palette import PALETTE           # the page draws detections as render does

    assert [tuple(int(c[i:i + 2], 16) for i in (1, 3, 5)) for c in s["detection_palette"]] == list(PALETTE)
    kinds = {f["name"].rsplit("/", 1)[-1]: f["kind"] for f in s["files"]}
    assert kinds == {"ptsinv1.txt": "points", "glass_rim.png": "image", "no-such-file.txt": "error"}
    points = next(f for f in s["files"] if f["kind"] == "points")["points"]
    np.testing.assert_array_equal(points, vf.load_points(SAMPLES / "points" / "ptsinv1.txt"))
    assert "cannot read" in next(f for f in s["files"] if f["kind"] == "error")["error"]


def test_the_openapi_schema_is_served_with_the_token(studio):
    r = studio.get("/openapi.json")
    assert r.status_code == 200
    assert {"/api/fit", "/api/points/generate", "/api/images/{image_id}/detect"} <= set(r.json()["paths"])


@pytest.mark.parametrize("path", ["/api/session", "/openapi.json", "/api/images/x/preview.png"])
def test_no_token_or_a_wrong_token_is_refused_with_401_json(studio, path):
    for headers in ({}, {"X-Studio-Token": "wrong"}):
        r = httpx.get(studio.base + path, headers=headers)
        assert r.status_code == 401 and "token" in r.json()["error"]
    assert httpx.get(studio.base + path + "?token=nope").status_code == 401


def test_the_token_may_come_as_a_query_parameter(studio):
    assert httpx.get(f"{studio.base}/api/session?token={studio.token}").status_code == 200


def test_another_host_is_refused_even_with_the_token(studio):
    for host in ("evil.example", "127.0.0.1.evil.example", "localhost.evil:80"):
        r = studio.get("/api/session", headers={"Host": host})
        assert r.status_code == 421 and host in r.json()["error"]
    r = studio.client.get(studio.url, headers={"Host": "evil.example"})
    assert r.status_code == 421
    assert studio.get("/api/session", headers={"Host": "localhost"}).status_code == 200


def test_the_page_and_its_modules_are_served(studio):
    page = httpx.get(studio.url)
    assert page.status_code == 200 and 'id="plot"' in page.text
    for module in ("main", "api", "plot", "points", "fits", "images", "experiments"):
        r = httpx.get(f"{studio.base}/static/js/{module}.js")
        assert r.status_code == 200 and "javascript" in r.headers["content-type"]


def test_fit_returns_one_row_per_method_matching_the_library(studio):
    pts = vf.load_points(SAMPLES / "points" / "ptsesp1.txt")
    r = studio.post("/api/fit", json={"points": pts.tolist(), "methods": ["fitzgibbon", "paton", "geometric"]})
    assert r.status_code == 200
    rows = {row["method"]: row for row in r.json()["fits"]}
    expected = vf.fit(pts, "fitzgibbon").ellipse
    np.testing.assert_allclose(rows["fitzgibbon"]["center"], expected.center, rtol=1e-12)
    np.testing.assert_allclose(rows["fitzgibbon"]["semi_axes"], expected.semi_axes, rtol=1e-12)
    assert rows["paton"]["kind"] == "hyperbola" and len(rows["paton"]["semi_axes"]) == 2
    assert rows["geometric"]["status"] == "unbounded" and rows["geometric"]["center"] is None


def test_iterative_fits_carry_iterations_status_and_standard_errors(studio):
    pts = vf.ellipse_points((3, 4), (10, 4), 0.4, 40, noise=0.05, seed=2)
    row = studio.post("/api/fit", json={"points": pts.tolist(), "methods": ["geometric"]}).json()["fits"][0]
    assert row["status"] == "converged" and row["iterations"] > 0
    assert set(row["std_errors"]) == {"cx", "cy", "a", "b", "angle"}


def test_crosscheck_rows_come_from_opencv_and_scikit_image(studio):
    pts = vf.Ellipse((50, 40), (30, 12), 0.5).sample(40, 0, 3)
    fits = studio.post("/api/fit", json={"points": pts.tolist(), "methods": ["fitzgibbon"],
                                         "crosscheck": True}).json()["fits"]
    peers = {row["method"]: row for row in fits if row["source"] == "crosscheck"}
    assert set(peers) == {"cv2.fitEllipse", "cv2.fitEllipseDirect", "cv2.fitEllipseAMS", "skimage.EllipseModel"}
    assert peers["cv2.fitEllipseDirect"]["iou"] == pytest.approx(1.0, abs=1e-5)


def test_a_failed_fit_is_a_row_with_its_message_not_an_http_error(studio):
    r = studio.post("/api/fit", json={"points": [[0, 0], [1, 1], [2, 2]], "methods": ["fitzgibbon"],
                                      "crosscheck": True})
    assert r.status_code == 200
    rows = r.json()["fits"]
    assert rows[0]["status"] == "error" and "at least 5" in rows[0]["message"]
    assert all(row["error"] for row in rows)


@pytest.mark.parametrize("body, words", [
    ({"points": [[0, 0]], "methods": ["nope"]}, "methods.0"),
    ({"points": [[0, 0]], "methods": []}, "methods"),
    ({"points": [[0, "x"]], "methods": ["paton"]}, "points.0.1"),
    ({"points": [[0, 1, 2]], "methods": ["paton"]}, "points.0"),
    ({"points": [[0, 0]], "methods": ["paton"], "colour": 1}, "colour"),
    ({"methods": ["paton"]}, "points"),
])
def test_invalid_requests_get_422_json_naming_the_field(studio, body, words):
    r = studio.post("/api/fit", json=body)
    assert r.status_code == 422
    assert words in r.json()["error"]


def test_non_finite_numbers_and_broken_json_are_4xx(studio):
    r = studio.post("/api/fit", content=b'{"points": [[NaN, 1]], "methods": ["paton"]}',
                    headers={"Content-Type": "application/json"})
    assert r.status_code == 422 and "error" in r.json()
    r = studio.post("/api/fit", content=b"{not json", headers={"Content-Type": "application/json"})
    assert r.status_code == 422 and "JSON" in r.json()["error"]


def test_unknown_addresses_and_methods_are_json_4xx(studio):
    r = studio.get("/api/nothing-here")
    assert r.status_code == 404 and "/api/nothing-here" in r.json()["error"]
    r = studio.client.delete(studio.base + "/api/fit")
    assert r.status_code == 405 and "DELETE is not a method /api/fit answers" in r.json()["error"]
    r = studio.get("/static/nope.js")
    assert r.status_code == 404 and "/static/nope.js" in r.json()["error"]


def test_the_point_count_and_body_size_limits(studio):
    too_many = [[float(i), 0.0] for i in range(limits.MAX_POINTS + 1)]
    r = studio.post("/api/fit", json={"points": too_many, "methods": ["paton"]})
    assert r.status_code == 422 and "points" in r.json()["error"]
    big = b"0 0\n" * (limits.MAX_UPLOAD_BYTES // 4 + 1)
    r = studio.post("/api/points/parse", files={"file": ("big.txt", big)})
    assert r.status_code == 413 and "limit" in r.json()["error"]


def test_generate_matches_ellipse_points_with_noise_scaled_by_the_semi_minor_axis(studio):
    body = {"center": [1, 2], "semi_axes": [8, 3], "angle": 0.3, "n": 25, "t_range": [0, 3],
            "noise_factor": 0.1, "seed": 7}
    got = np.array(studio.post("/api/points/generate", json=body).json()["points"])
    want = vf.ellipse_points((1, 2), (8, 3), 0.3, 25, (0, 3), noise=0.3, seed=7)
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)
    r = studio.post("/api/points/generate", json={**body, "noise_factor": 1.5})
    assert r.status_code == 422 and "noise_factor" in r.json()["error"]


@pytest.mark.parametrize("kind, options, expected", [
    ("translate", {"offset": [-6, 6]}, lambda p: vf.translate(p, (-6, 6))),
    ("rotate", {"angle": 0.7, "about": [1, 1]}, lambda p: vf.rotate(p, 0.7, (1, 1))),
    ("change_axes", {"origin": [7, 7], "angle": 0.785}, lambda p: vf.change_axes(p, (7, 7), 0.785)),
    ("noise", {"sigma": 0.2, "seed": 3}, lambda p: vf.perturb(p, 0.2, 3)),
])
def test_transforms_are_the_librarys(studio, kind, options, expected):
    pts = vf.load_points(SAMPLES / "points" / "ptsinv2.txt")
    r = studio.post("/api/points/transform", json={"points": pts.tolist(), "kind": kind, **options})
    np.testing.assert_allclose(r.json()["points"], expected(pts), rtol=0, atol=1e-12)


def test_a_transform_whose_result_overflows_is_refused(studio):
    r = studio.post("/api/points/transform", json={"points": [[1e12, 0]], "kind": "translate", "offset": [1e12, 0]})
    assert r.status_code == 422 and "beyond" in r.json()["error"]


def test_point_files_are_read_and_written_in_the_studys_format_and_csv(studio):
    text = (SAMPLES / "points" / "ptsexcen1.txt").read_text()
    got = studio.post("/api/points/parse", files={"file": ("ptsexcen1.txt", text)}).json()
    np.testing.assert_array_equal(got["points"], vf.load_points(SAMPLES / "points" / "ptsexcen1.txt"))
    study = studio.post("/api/points/export", json={"points": got["points"]}).text
    assert study.splitlines()[0] == str(len(got["points"]))
    np.testing.assert_allclose(vf.io.parse_points(study), got["points"], atol=1e-6)
    csv = studio.post("/api/points/export", json={"points": got["points"], "format": "csv"}).text
    assert csv.startswith("x,y\n")
    np.testing.assert_array_equal(vf.io.parse_points(csv), got["points"])


def test_a_bad_point_file_says_which_line(studio):
    r = studio.post("/api/points/parse", files={"file": ("bad.txt", "3\n1 2\n3 x\n5 6\n")})
    assert r.status_code == 422 and "bad.txt:3" in r.json()["error"]
    r = studio.post("/api/points/parse", files={"file": ("bin.txt", b"\xff\xfe\x00")})
    assert r.status_code == 422 and "not a text file" in r.json()["error"]


def test_the_plot_is_written_as_svg_and_png(studio):
    pts = vf.load_points(SAMPLES / "points" / "ptsesp1.txt").tolist()
    svg = studio.post("/api/plot", json={"points": pts, "methods": ["fitzgibbon", "paton"], "format": "svg",
                                         "labels": True})
    assert svg.headers["content-type"].startswith("image/svg+xml")
    assert b"<svg" in svg.content and b"fitzgibbon (ellipse)" in svg.content and b"paton (hyperbola)" in svg.content
    png = studio.post("/api/plot", json={"points": pts, "methods": ["geometric"], "format": "png", "crosscheck": True})
    image = cv2.imdecode(np.frombuffer(png.content, np.uint8), cv2.IMREAD_COLOR)
    assert image is not None and image.shape[0] > 200
    r = studio.post("/api/plot", json={"points": pts, "view": [1, 0, 0, 1]})
    assert r.status_code == 422 and "view" in r.json()["error"]


def _png(image) -> bytes:
    return cv2.imencode(".png", image)[1].tobytes()


def _disc_image() -> np.ndarray:
    yy, xx = np.mgrid[0:240, 0:320]
    return np.where(((xx - 160.5) / 70) ** 2 + ((yy - 120) / 40) ** 2 <= 1, 200, 40).astype(np.uint8)


def test_an_image_is_opened_detected_cross_checked_and_drawn(studio):
    info = studio.post("/api/images", files={"file": ("disc.png", _png(_disc_image()))}).json()
    assert (info["width"], info["height"]) == (320, 240)
    result = studio.post(f"/api/images/{info['id']}/detect", json={"min_score": 0.8}).json()
    assert result["image"] == "disc.png" and len(result["detections"]) >= 1
    d = result["detections"][0]
    assert d["center"] == pytest.approx([160.5, 120], abs=0.3) and d["semi_axes"] == pytest.approx([70, 40], abs=0.6)
    assert {"id", "score", "coverage", "polarity", "eccentricity", "method", "rms_distance", "n_points",
            "fit_status"} <= set(d)
    assert len(d["points"]) == d["n_points"]
    check = studio.get(f"/api/images/{info['id']}/detections/0/crosscheck").json()
    assert check["n_points"] == d["n_points"] and check["reference"] == "geometric"
    png = studio.post(f"/api/images/{info['id']}/annotated.png", json={"min_score": 0.8, "color": "#ff0000"})
    drawn = cv2.imdecode(np.frombuffer(png.content, np.uint8), cv2.IMREAD_COLOR)
    assert drawn.shape == (240, 320, 3)
    assert np.any((drawn[:, :, 2] > 200) & (drawn[:, :, 1] < 60))   # red ellipse drawn (BGR)
    preview = studio.get(f"/api/images/{info['id']}/preview.png")
    assert preview.headers["content-type"] == "image/png"


def test_image_refusals(studio):
    r = studio.post("/api/images", files={"file": ("text.png", b"not an image")})
    assert r.status_code == 422 and "text.png" in r.json()["error"]
    for data, words in ((b"", "empty"), (b"\x89P", "too short")):
        r = studio.post("/api/images", files={"file": ("short.png", data)})
        assert r.status_code == 422 and words in r.json()["error"] and "short.png" in r.json()["error"]
    r = studio.post("/api/images/unknown/detect", json={})
    assert r.status_code == 404 and "unknown" in r.json()["error"]
    r = studio.post("/api/images/unknown/detect", json={"sigma": -1})
    assert r.status_code == 422 and "sigma" in r.json()["error"]
    info = studio.post("/api/images", files={"file": ("disc.png", _png(_disc_image()))}).json()
    r = studio.get(f"/api/images/{info['id']}/detections/99/crosscheck")
    assert r.status_code == 404 and "no detection 99" in r.json()["error"]


def test_an_image_beyond_the_pixel_limit_is_refused_before_decoding(studio, monkeypatch):
    from visionfit.studio import state

    monkeypatch.setattr(state, "MAX_IMAGE_PIXELS", 100)
    r = studio.post("/api/images", files={"file": ("disc.png", _png(_disc_image()))})
    assert r.status_code == 422 and "76800 pixels" in r.json()["error"]


def test_an_experiment_runs_and_its_figures_are_served(studio):
    r = studio.post("/api/experiments", json={"name": "invariance"})
    assert r.status_code == 200
    result = r.json()
    experiment = result["experiments"][0]
    assert experiment["name"] == "invariance" and experiment["tables"] and experiment["findings"]
    figure = experiment["figures"][0]
    image = studio.get(f"/api/experiments/{result['run']}/{figure}")
    assert image.headers["content-type"] == "image/png" and image.content[:4] == b"\x89PNG"
    assert studio.get(f"/api/experiments/{result['run']}/../../etc/passwd").status_code == 404
    assert studio.post("/api/experiments", json={"name": "nope"}).status_code == 422


def test_responses_are_plain_json_with_no_traceback(studio):
    r = studio.post("/api/points/generate", json={"semi_axes": [0, 1]})
    assert r.status_code == 422
    assert set(json.loads(r.text)) == {"error"} and "Traceback" not in r.text


def test_a_large_image_is_previewed_scaled_and_detected_in_full_resolution_pixels(studio):
    yy, xx = np.mgrid[0:1000, 0:2400]
    image = np.where(((xx - 1800.5) / 300) ** 2 + ((yy - 400) / 150) ** 2 <= 1, 210, 30).astype(np.uint8)
    info = studio.post("/api/images", files={"file": ("wide.png", _png(image))}).json()
    assert (info["width"], info["height"]) == (2400, 1000)
    assert (info["preview_width"], info["preview_height"]) == (limits.PREVIEW_SIDE, round(1000 * limits.PREVIEW_SIDE / 2400))
    preview = cv2.imdecode(np.frombuffer(studio.get(f"/api/images/{info['id']}/preview.png").content, np.uint8),
                           cv2.IMREAD_UNCHANGED)
    assert preview.shape[:2] == (info["preview_height"], info["preview_width"])
    d = studio.post(f"/api/images/{info['id']}/detect", json={}).json()["detections"][0]
    assert d["center"] == pytest.approx([1800.5, 400], abs=0.5) and d["semi_axes"] == pytest.approx([300, 150], abs=1)


def test_the_studio_detects_regions(studio):
    from visionfit.bench.blobs import ragged_blobs

    img, _, _ = ragged_blobs(6, ragged=0.5)
    info = studio.post("/api/images", files={"file": ("blobs.png", _png(img))}).json()
    found = studio.post(f"/api/images/{info['id']}/detect", json={"source": "regions"}).json()["detections"]
    assert len(found) == 6 and {d["source"] for d in found} == {"region"}
    assert studio.post(f"/api/images/{info['id']}/detect", json={"source": "blobs"}).status_code == 422


def test_the_studio_detects_with_colour_or_gray_edges(studio):
    from visionfit.bench.scenes import make_scene

    scene = make_scene("colour", 0)              # ellipses of the background's gray level, another colour
    info = studio.post("/api/images", files={"file": ("colour.png", _png(scene.image[:, :, ::-1]))}).json()
    url = f"/api/images/{info['id']}/detect"
    default = studio.post(url, json={}).json()["detections"]
    assert len(default) == len(scene.ellipses) == len(studio.post(url, json={"edges": "color"}).json()["detections"])
    assert studio.post(url, json={"edges": "gray"}).json()["detections"] == []
    for bad in ("grey", 1, True):
        response = studio.post(url, json={"edges": bad})
        assert response.status_code == 422 and "edges" in response.text, bad


def test_the_studio_passes_the_regions_threshold(studio):
    from visionfit.bench.blobs import ragged_blobs

    img, _, _ = ragged_blobs(6, ragged=0.5)
    info = studio.post("/api/images", files={"file": ("blobs.png", _png(img))}).json()
    url = f"/api/images/{info['id']}/detect"
    for threshold in ("adaptive", 125.0):
        found = studio.post(url, json={"source": "regions", "threshold": threshold}).json()["detections"]
        assert len(found) == 6, threshold
    # a level above both gray levels of the picture separates no region
    assert studio.post(url, json={"source": "regions", "threshold": 250}).json()["detections"] == []
    for bad in (300, -1, "mean"):
        assert studio.post(url, json={"source": "regions", "threshold": bad}).status_code == 422
