"""Fixtures of the studio's tests: one server and one headless Chromium for the whole session.

The browser tests need Chromium (Debian's ``chromium``) and Playwright for Python; they
skip with the reason when either is missing, except in CI (``CI=true``), where a missing
browser is a failure.
"""

from __future__ import annotations

import os
import shutil
from dataclasses import dataclass
from pathlib import Path

import httpx
import pytest

ROOT = Path(__file__).resolve().parents[2]
SAMPLES = ROOT / "samples"
CHROMIUM_ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                 "--disable-background-networking", "--disable-component-update", "--disable-sync"]


@dataclass
class Studio:
    """A running studio: its page address, API base, token and a client that sends the token."""

    url: str
    base: str
    token: str
    handle: object
    client: httpx.Client

    def post(self, path, **kwargs):
        return self.client.post(self.base + path, **kwargs)

    def get(self, path, **kwargs):
        return self.client.get(self.base + path, **kwargs)


@pytest.fixture(scope="session")
def studio():
    from visionfit.studio import serve

    files = [SAMPLES / "points" / "ptsinv1.txt", SAMPLES / "images" / "glass_rim.png", ROOT / "no-such-file.txt"]
    url, handle = serve(files)
    base = url.split("/?")[0]
    token = url.split("token=")[1]
    client = httpx.Client(headers={"X-Studio-Token": token}, timeout=120)
    yield Studio(url, base, token, handle, client)
    client.close()
    handle.stop()


def chromium_path() -> str | None:
    for name in ("chromium", "chromium-browser"):
        found = shutil.which(name)
        if found:
            return found
    return None


def _no_browser(reason: str):
    if os.environ.get("CI", "").lower() == "true":
        pytest.fail(f"CI must run the browser tests, but {reason}")
    pytest.skip(reason)


@pytest.fixture(scope="session")
def browser():
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        _no_browser("Playwright for Python is not installed (pip install -e '.[test]')")
    path = chromium_path()
    if path is None:
        _no_browser("no Chromium found on PATH (Debian: apt-get install chromium)")
    with sync_playwright() as playwright:
        chromium = playwright.chromium.launch(executable_path=path, args=CHROMIUM_ARGS)
        yield chromium
        chromium.close()


@pytest.fixture(scope="session")
def browser_context(browser):
    """One context for every page of the session (downloads allowed)."""
    context = browser.new_context(viewport={"width": 1400, "height": 1000}, accept_downloads=True)
    yield context
    context.close()


@pytest.fixture
def page(browser_context, studio):
    """A fresh page of the session's studio, ready to use; it fails the test if it raised."""
    tab = browser_context.new_page()
    errors = []
    tab.on("pageerror", lambda exc: errors.append(str(exc)))
    tab.goto(studio.url)
    tab.wait_for_selector("body[data-ready=true]", timeout=15000)
    yield tab
    tab.close()
    assert not errors, f"the page raised: {errors}"
