"""The studio's refit round trip, measured in headless Chromium.

For each method: 200 points on a noisy ellipse, then one more point clicked into the
plot, again and again; each time the page measures from the click (its pointerup)
to the redrawn ellipse and table (the fit request, the fit, the response and the
DOM update; the next paint is not included). The click is then undone, which
refits too and is not counted. Prints a table of median and 90th-percentile times
against the targets (50 ms for the closed-form methods, 150 ms for the geometric
fit). ``--screenshot`` also saves a picture of the page (the README's). Usage::

    python scripts/bench_studio.py [--clicks 25] [--points 200] [--screenshot scripts/results/studio.png]

Needs Chromium (``/usr/bin/chromium``) and Playwright for Python (the test extra).
"""

from __future__ import annotations

import argparse
import shutil
import statistics
import sys
from pathlib import Path

import visionfit as vf
from visionfit.studio import serve

ROOT = Path(__file__).resolve().parent.parent

CHROMIUM_ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                 "--disable-background-networking", "--disable-component-update", "--disable-sync"]
CLOSED_FORM = ("paton", "rosin", "gander", "bookstein", "fitzgibbon", "taubin", "hyper")
TARGETS = {**dict.fromkeys(CLOSED_FORM, 50.0), "geometric": 150.0}


def generate(page, n: int) -> None:
    for field, value in {"gen-cx": 0, "gen-cy": 0, "gen-a": 10, "gen-b": 5, "gen-angle": 0.5, "gen-n": n,
                         "gen-noise": 0.01, "gen-seed": 1}.items():
        page.fill(f"#{field}", str(value))
    page.click("#generate")
    page.wait_for_function(f"window.studio.store.points.length === {n} && !window.studio.state.inFlight")


def choose(page, method: str) -> None:
    for _ in vf.METHODS:
        if page.inner_text("#current-method") == method:
            break
        page.locator("body").press("m")
    page.wait_for_function("!window.studio.state.inFlight && !window.studio.state.pending")


def settle(page, seq: int) -> int:
    page.wait_for_function(f"window.studio.state.refits > {seq} && !window.studio.state.inFlight "
                           "&& !window.studio.state.pending")
    return page.evaluate("window.studio.state.refits")


def round_trips(page, clicks: int) -> list[float]:
    box = page.locator("#plot").bounding_box()
    times = []
    for i in range(clicks):
        seq = page.evaluate("window.studio.state.refits")
        page.mouse.click(box["x"] + 80 + 7 * (i % 20), box["y"] + 60 + 5 * (i % 7))
        seq = settle(page, seq)
        times.append(page.evaluate("[window.studio.state.lastRefit.ms, window.studio.state.lastRefit.request]"))
        page.locator("body").press("Control+z")
        settle(page, seq)
    return times


def percentile(values: list[float], q: float) -> float:
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, round(q * (len(ordered) - 1)))]


def screenshot(browser, url: str, path: Path) -> None:
    page = browser.new_page(viewport={"width": 1500, "height": 900})
    page.goto(url)
    page.wait_for_selector("body[data-ready=true]")
    page.set_input_files("#points-file", str(ROOT / "samples" / "points" / "ptsesp1.txt"))
    for method in ("paton", "geometric", "hyper"):
        page.check(f"#method-boxes input[value={method}]")
    page.check("#crosscheck")
    page.check("#labels")
    page.wait_for_function("document.querySelectorAll('#fit-table tbody tr').length === 8 "
                           "&& !window.studio.state.inFlight")
    page.locator("#points-section").screenshot(path=str(path))
    page.close()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--clicks", type=int, default=25, help="measured clicks per method")
    parser.add_argument("--points", type=int, default=200, help="points before each click")
    parser.add_argument("--screenshot", type=Path, help="also save a screenshot of the page here")
    args = parser.parse_args()
    from playwright.sync_api import sync_playwright

    chromium = shutil.which("chromium") or shutil.which("chromium-browser")
    if chromium is None:
        sys.exit("bench_studio: no Chromium found on PATH")
    url, handle = serve(port=0)
    rows = []
    try:
        with sync_playwright() as playwright:
            browser = playwright.chromium.launch(executable_path=chromium, args=CHROMIUM_ARGS)
            page = browser.new_page(viewport={"width": 1400, "height": 1000})
            page.goto(url)
            page.wait_for_selector("body[data-ready=true]")
            generate(page, args.points)
            for method in vf.METHODS:
                choose(page, method)
                round_trips(page, 3)                      # warm-up
                times = round_trips(page, args.clicks)
                totals = [t for t, _ in times]
                rows.append((method, statistics.median(totals), percentile(totals, 0.9),
                             statistics.median(r for _, r in times), TARGETS.get(method)))
            if args.screenshot:
                screenshot(browser, url, args.screenshot)
            browser.close()
    finally:
        handle.stop()
    print(f"Refit round trip in headless Chromium, {args.points + 1} points, {args.clicks} clicks per method "
          f"(click to redrawn fit; visionfit {vf.__version__}, one shared 2-core machine)\n")
    print("| method | median (ms) | 90th percentile (ms) | of which the request (median, ms) | target (ms) | met |")
    print("|---|---:|---:|---:|---:|---|")
    for method, median, p90, request, target in rows:
        met = "—" if target is None else ("yes" if median < target else "no")
        print(f"| {method} | {median:.1f} | {p90:.1f} | {request:.1f} | "
              f"{'—' if target is None else f'{target:.0f}'} | {met} |")
    if args.screenshot:
        print(f"\nwrote {args.screenshot}")


if __name__ == "__main__":
    main()
