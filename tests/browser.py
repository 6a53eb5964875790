"""A real headless browser for the tests: Debian's Chromium (``make browser`` installs it) driven by
Playwright, pointed at that executable (Playwright's own browser download cannot run here)."""
from __future__ import annotations

import os
import shutil
from pathlib import Path

import pytest


def chromium_path() -> str:
    path = os.environ.get("MIXTEAM_CHROMIUM") or shutil.which("chromium") or "/usr/bin/chromium"
    if not Path(path).exists():
        pytest.fail(f"no Chromium at {path}: run `make browser` (Debian's chromium package) "
                    "or set MIXTEAM_CHROMIUM to a Chromium executable")
    return path


@pytest.fixture(scope="session")
def browser():
    from playwright.sync_api import sync_playwright

    with sync_playwright() as pw:
        b = pw.chromium.launch(executable_path=chromium_path(), headless=True,
                               args=["--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage"])
        try:
            yield b
        finally:
            b.close()


@pytest.fixture
def page(browser):
    """A fresh tablet-sized page; ``page.set_viewport_size`` for a phone."""
    ctx = browser.new_context(viewport={"width": 1024, "height": 768})
    pg = ctx.new_page()
    try:
        yield pg
    finally:
        ctx.close()
