"""The studio in a real headless Chromium: every function of the page, driven as a user would."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np
import pytest

import visionfit as vf

from .conftest import SAMPLES

#: Where the five clicks of the interactive tests land, in the plot's pixels.
CLICKS = [(300, 150), (520, 120), (700, 260), (560, 420), (330, 380)]


def refits(page) -> int:
    return page.evaluate("window.studio.state.refits")


def wait_refit(page, before: int) -> None:
    page.wait_for_function(f"window.studio.state.refits > {before} && !window.studio.state.inFlight")


def points_of(page) -> np.ndarray:
    return np.array(page.evaluate("window.studio.store.points"), dtype=float).reshape(-1, 2)


def clear(page) -> None:
    page.click("#clear")
    assert page.inner_text("#points-count") == "0"


def click_five(page) -> None:
    clear(page)
    for x, y in CLICKS:
        before = refits(page)
        page.click("#plot", position={"x": x, "y": y})
    wait_refit(page, before)


def table_rows(page) -> list[list[str]]:
    return page.eval_on_selector_all("#fit-table tbody tr", "rows => rows.map(r => [...r.cells].map(c => c.textContent))")


def test_clicks_add_points_at_their_data_coordinates_and_the_fifth_draws_an_ellipse(page):
    clear(page)
    expected = []
    for i, (x, y) in enumerate(CLICKS):
        expected.append(page.evaluate(f"window.studio.plot.toData({x}, {y})"))
        page.click("#plot", position={"x": x, "y": y})
        assert page.inner_text("#points-count") == str(i + 1)
        if i < 4:
            assert page.locator("#fit-table tbody tr").count() == 0
    page.wait_for_selector("path.curve.ellipse")
    # the element's offset in the page may be fractional: a tenth of a pixel, in data units
    np.testing.assert_allclose(points_of(page), expected, atol=0.1 / page.evaluate("window.studio.plot.view.k"))
    rows = table_rows(page)
    assert len(rows) == 1 and rows[0][0] == "fitzgibbon" and rows[0][1] == "ellipse"
    assert page.locator("#legend li").count() == 1


def test_dragging_a_point_refits_the_ellipse(page):
    click_five(page)
    before_row = table_rows(page)[0]
    before_path = page.get_attribute("path.curve", "d")
    x, y = CLICKS[2]
    box = page.locator("#plot").bounding_box()
    count = refits(page)
    page.mouse.move(box["x"] + x, box["y"] + y)
    page.mouse.down()
    page.mouse.move(box["x"] + x + 40, box["y"] + y + 30, steps=5)
    page.mouse.up()
    wait_refit(page, count)
    assert page.inner_text("#points-count") == "5"
    assert table_rows(page)[0][2:4] != before_row[2:4]
    assert page.get_attribute("path.curve", "d") != before_path
    moved = points_of(page)[2]
    np.testing.assert_allclose(moved, page.evaluate(f"window.studio.plot.toData({x + 40}, {y + 30})"),
                               atol=0.1 / page.evaluate("window.studio.plot.view.k"))


def test_m_cycles_the_current_method_and_M_goes_back(page):
    click_five(page)
    methods = list(vf.METHODS)
    start = page.inner_text("#current-method")
    count = refits(page)
    page.locator("body").press("m")
    now = page.inner_text("#current-method")
    assert now == methods[(methods.index(start) + 1) % len(methods)]
    wait_refit(page, count)
    assert table_rows(page)[0][0] == now
    page.locator("body").press("M")
    page.locator("body").press("M")
    assert page.inner_text("#current-method") == methods[(methods.index(start) - 1) % len(methods)]
    page.check("#method-boxes input[value=jeffreys]")     # the focus is on the check box now
    page.keyboard.press("m")
    assert page.inner_text("#current-method") == start
    page.focus("#gen-n")                                  # typing in a field is typing, not a key of the page
    page.keyboard.press("m")
    assert page.inner_text("#current-method") == start


def test_several_methods_each_in_its_colour_with_a_legend_and_hyperbolas_as_branches(page):
    pts = vf.load_points(SAMPLES / "points" / "ptsesp1.txt")
    page.set_input_files("#points-file", str(SAMPLES / "points" / "ptsesp1.txt"))
    page.wait_for_function(f"window.studio.store.points.length === {len(pts)}")
    count = refits(page)
    for method in ("paton", "geometric"):
        page.check(f"#method-boxes input[value={method}]")
    page.check("#crosscheck")
    page.wait_for_function("document.querySelectorAll('#fit-table tbody tr').length === 7")
    wait_refit(page, count)
    rows = {r[0]: r for r in table_rows(page)}
    assert rows["paton"][1] == "hyperbola" and rows["geometric"][8] == "unbounded"
    assert "cv2.fitEllipseDirect" in rows and rows["cv2.fitEllipseDirect"][1] == "ellipse"
    assert page.locator("path.curve.hyperbola").count() == 2
    colours = set(page.eval_on_selector_all("path.curve", "ps => ps.map(p => p.getAttribute('stroke'))"))
    assert len(colours) >= 5
    legend = page.inner_text("#legend")
    assert "paton (hyperbola)" in legend and "geometric: unbounded, not drawn" in legend
    np.testing.assert_array_equal(points_of(page), pts)


def test_a_failed_fit_shows_its_message_and_keeps_the_points(page):
    clear(page)
    for x in (200, 300, 400, 500, 600):
        page.click("#plot", position={"x": x, "y": 300})
    page.wait_for_selector("#fit-table tr.failed")
    assert "collinear" in page.inner_text("#fit-table").lower() or "line" in page.inner_text("#fit-table").lower()
    assert page.get_attribute("#status", "class") == "error"
    assert page.inner_text("#points-count") == "5"


def test_delete_undo_redo_and_clear(page):
    click_five(page)
    third = points_of(page)[2].copy()
    x, y = CLICKS[2]
    page.click("#plot", position={"x": x, "y": y}, button="right")
    assert page.inner_text("#points-count") == "4"
    page.click("#undo")
    assert page.inner_text("#points-count") == "5"
    np.testing.assert_array_equal(points_of(page)[2], third)
    page.click("#redo")
    assert page.inner_text("#points-count") == "4"
    page.click("#plot", position={"x": CLICKS[0][0], "y": CLICKS[0][1]})   # selects the point there
    page.locator("body").press("Delete")
    assert page.inner_text("#points-count") == "3"
    page.locator("body").press("Control+z")
    assert page.inner_text("#points-count") == "4"
    page.click("#clear")
    assert page.inner_text("#points-count") == "0"
    page.click("#undo")
    assert page.inner_text("#points-count") == "4"


def test_generate_and_transform_points(page):
    page.fill("#gen-cx", "2")
    page.fill("#gen-cy", "-1")
    page.fill("#gen-a", "8")
    page.fill("#gen-b", "3")
    page.fill("#gen-angle", "0.3")
    page.fill("#gen-n", "30")
    page.fill("#gen-noise", "0")
    page.click("#generate")
    page.wait_for_function("window.studio.store.points.length === 30")
    generated = points_of(page)
    np.testing.assert_allclose(generated, vf.ellipse_points((2, -1), (8, 3), 0.3, 30), atol=1e-9)
    page.fill("#tr-dx", "-6")
    page.fill("#tr-dy", "6")
    page.click("#translate")
    page.wait_for_function(f"Math.abs(window.studio.store.points[0][0] - ({float(generated[0, 0] - 6)!r})) < 1e-9")
    np.testing.assert_allclose(points_of(page), generated + [-6, 6], atol=1e-9)
    page.fill("#tr-angle", str(math.pi / 2))
    page.fill("#tr-ax", "0")
    page.fill("#tr-ay", "0")
    page.click("#rotate")
    page.wait_for_function(f"Math.abs(window.studio.store.points[0][1] - ({float(generated[0, 0] - 6)!r})) < 1e-6")
    np.testing.assert_allclose(points_of(page), vf.rotate(generated + [-6, 6], math.pi / 2), atol=1e-9)
    page.fill("#tr-sigma", "0.5")
    before = points_of(page)
    page.click("#noise")
    page.wait_for_function(f"window.studio.store.points[0][0] !== {float(before[0, 0])!r}")
    moved = np.hypot(*(points_of(page) - before).T)
    assert 0.1 < np.sqrt(np.mean(moved ** 2)) / math.sqrt(2) < 1.0   # sigma 0.5 on each axis, 30 points


def test_labels_toggle_the_point_indices(page):
    click_five(page)
    assert page.locator(".point-label").count() == 0
    page.check("#labels")
    assert page.eval_on_selector_all(".point-label", "ls => ls.map(l => l.textContent)") == ["1", "2", "3", "4", "5"]
    page.uncheck("#labels")
    assert page.locator(".point-label").count() == 0


def test_zoom_pan_and_axes_with_ticks(page):
    click_five(page)
    assert page.locator(".x-tick").count() >= 3 and page.locator(".y-tick").count() >= 3
    k = page.evaluate("window.studio.plot.view.k")
    box = page.locator("#plot").bounding_box()
    page.mouse.move(box["x"] + 500, box["y"] + 300)
    page.mouse.wheel(0, -200)
    page.wait_for_function(f"window.studio.plot.view.k > {k}")
    cx = page.evaluate("window.studio.plot.view.cx")
    page.mouse.move(box["x"] + 420, box["y"] + 470)
    page.mouse.down()
    page.mouse.move(box["x"] + 520, box["y"] + 470, steps=4)
    page.mouse.up()
    assert page.evaluate("window.studio.plot.view.cx") < cx
    assert page.inner_text("#points-count") == "5"       # panning added no point


def test_save_points_plot_and_table(page, tmp_path):
    click_five(page)
    for x, y in ((430, 110), (650, 400), (280, 270)):       # more than five, so that the errors exist
        page.click("#plot", position={"x": x, "y": y})
    page.check("#method-boxes input[value=geometric]")
    page.wait_for_function("document.querySelectorAll('#fit-table tbody tr').length === 2 && !window.studio.state.inFlight")
    saved = {}
    for button in ("save-points", "save-points-csv", "save-svg", "save-png", "save-table-csv", "save-table-json"):
        with page.expect_download() as info:
            page.click(f"#{button}")
        path = tmp_path / info.value.suggested_filename
        info.value.save_as(path)
        saved[button] = path
    pts = points_of(page)
    np.testing.assert_allclose(vf.load_points(saved["save-points"]), pts, atol=1e-6)
    assert saved["save-points"].read_text().splitlines()[0] == "8"
    np.testing.assert_array_equal(vf.load_points(saved["save-points-csv"]), pts)
    svg = saved["save-svg"].read_text()
    assert svg.lstrip().startswith("<?xml") and "<svg" in svg and "fitzgibbon (ellipse)" in svg
    assert saved["save-png"].read_bytes()[:4] == b"\x89PNG"
    lines = list(csv.DictReader(saved["save-table-csv"].open()))
    assert [r["method"] for r in lines] == ["fitzgibbon", "geometric"] and lines[0]["kind"] == "ellipse"
    geometric = vf.fit(points_of(page), "geometric")
    assert float(lines[1]["a"]) == pytest.approx(geometric.ellipse.a, rel=1e-9)
    assert float(lines[1]["std_error_a"]) == pytest.approx(geometric.std_errors["a"], rel=1e-9)
    table = json.loads(saved["save-table-json"].read_text())
    want = vf.fit(pts, "fitzgibbon").ellipse
    assert table["n_points"] == 8
    np.testing.assert_allclose(table["fits"][0]["center"], want.center, rtol=1e-9)


def open_image(page, path) -> None:
    """Upload an image and wait until the page shows this upload (it may still be opening the same
    file from the command line, whose summary looks the same)."""
    with page.expect_response(lambda r: r.url.split("?")[0].endswith("/api/images") and r.request.method == "POST") \
            as uploaded:
        page.set_input_files("#image-file", str(path))
    image_id = uploaded.value.json()["id"]
    page.wait_for_function("id => (document.querySelector('#image-view image')?.getAttribute('href') || '')"
                           ".includes(`/api/images/${id}/`)", arg=image_id)


def test_open_an_image_detect_and_inspect_a_detection(page, tmp_path):
    open_image(page, SAMPLES / "images" / "glass_rim.png")
    assert "640x480" in page.inner_text("#image-summary")
    page.fill("#det-min-score", "0.66")
    page.click("#detect")
    page.wait_for_selector("ellipse.detection")
    found = page.locator("ellipse.detection").count()
    assert found >= 1
    assert f"{found} ellipse(s)" in page.inner_text("#status")
    page.locator("ellipse.detection").last.click()
    page.wait_for_function("document.querySelector('#detection-info table.crosscheck') "
                           "|| document.getElementById('status').classList.contains('error')")
    assert page.locator("#detection-info table.crosscheck").count() == 1, page.inner_text("#status")
    info = page.inner_text("#detection-info")
    assert "cv2.fitEllipseDirect" in info and "supporting points" in info
    assert page.locator("circle.support").count() > 50
    with page.expect_download() as download:
        page.click("#save-detections")
    report = json.loads(Path(download.value.path()).read_text())
    assert report["width"] == 640 and len(report["detections"]) == found
    assert "points" not in report["detections"][0] and "fit_status" in report["detections"][0]
    with page.expect_download() as download:
        page.click("#save-annotated")
    assert Path(download.value.path()).read_bytes()[:4] == b"\x89PNG"


def detect_and_read_the_note(page) -> str:
    page.click("#detect")
    page.wait_for_function("document.getElementById('detect-note').textContent.length > 0 "
                           "|| document.getElementById('status').classList.contains('error')")
    return page.inner_text("#detect-note")


def test_a_detect_that_finds_nothing_says_so_on_the_page(page, tmp_path):
    open_image(page, SAMPLES / "images" / "glass_rim.png")
    page.select_option("#det-source", "regions")
    note = detect_and_read_the_note(page)
    # Otsu's two classes put the bright rim with the bright background: no ring region
    assert note.startswith("No ellipses found in glass_rim.png (source regions, threshold otsu)"), note
    assert "threshold adaptive or a gray level" in note
    assert page.locator("#detect-note.empty").count() == 1 and page.locator("ellipse.detection").count() == 0
    assert "No ellipses found" in page.inner_text("#status")
    # a gray level between the glass (about 160) and its rim (about 230) makes the rim a ring
    # region, whose outer outline and hole's outline are the rim's two edges
    page.select_option("#det-threshold", "level")
    page.fill("#det-level", "200")
    note = detect_and_read_the_note(page)
    assert note.startswith("2 ellipses found in glass_rim.png"), note
    assert page.locator("ellipse.detection").count() == 2 and page.locator("#detect-note.empty").count() == 0
    blank = tmp_path / "blank.png"
    vf.save_image(blank, np.full((120, 160), 128, np.uint8))
    open_image(page, blank)
    assert page.inner_text("#detect-note") == ""
    page.select_option("#det-source", "")
    note = detect_and_read_the_note(page)
    assert note.startswith("No ellipses found in blank.png (source edges)"), note
    assert page.locator("#detect-note.empty").count() == 1


def test_gray_edges_miss_what_differs_in_colour_alone_and_the_page_says_so(page, tmp_path):
    from visionfit.bench.scenes import make_scene

    scene = make_scene("colour", 0)
    path = tmp_path / "colour.png"
    vf.save_image(path, scene.image)
    open_image(page, path)
    note = detect_and_read_the_note(page)
    assert note.startswith(f"{len(scene.ellipses)} ellipses found in colour.png"), note
    page.select_option("#det-edges", "gray")
    note = detect_and_read_the_note(page)
    assert note.startswith("No ellipses found in colour.png (source edges, gray edges)"), note
    assert "try colour edges" in note and page.locator("ellipse.detection").count() == 0


def test_run_an_experiment_and_see_its_tables_and_figures(page):
    page.select_option("#exp-name", "invariance")
    page.click("#run-experiment")
    page.wait_for_selector("#experiment-output table.experiment-table", timeout=60000)
    assert page.locator("#experiment-output img").count() >= 1
    page.wait_for_function("[...document.querySelectorAll('#experiment-output img')].every(i => i.complete && i.naturalWidth > 0)")
    assert "ptsinv1" in page.inner_text("#experiment-output")


def test_the_page_reports_bad_input_and_the_api_refuses_requests_without_the_token(page):
    page.fill("#gen-a", "-3")
    page.click("#generate")
    page.wait_for_function("document.getElementById('status').classList.contains('error')")
    assert "semi_axes" in page.inner_text("#status")
    status = page.evaluate("fetch('/api/session').then(r => r.status)")
    assert status == 401
    body = page.evaluate("fetch('/api/fit', {method: 'POST', headers: {'X-Studio-Token': new URLSearchParams(location.search).get('token'), 'Content-Type': 'application/json'}, body: '{\"points\": 3}'}).then(r => r.json())")
    assert "points" in body["error"]


@pytest.mark.parametrize("name", ["points", "image"])
def test_screenshots_look_right(page, tmp_path, name):
    """Screenshots for a person to look at (and the README's): the page draws without errors."""
    if name == "points":
        page.set_input_files("#points-file", str(SAMPLES / "points" / "ptsesp1.txt"))
        page.check("#method-boxes input[value=paton]")
        page.check("#method-boxes input[value=geometric]")
        page.check("#labels")
        page.wait_for_selector("path.curve.hyperbola")
        shot = page.locator("#points-section").screenshot(path=str(tmp_path / "points.png"))
    else:
        open_image(page, SAMPLES / "images" / "glass_rim.png")
        page.click("#detect")
        page.wait_for_selector("ellipse.detection")
        shot = page.locator("#images-section").screenshot(path=str(tmp_path / "image.png"))
    assert shot[:4] == b"\x89PNG"
