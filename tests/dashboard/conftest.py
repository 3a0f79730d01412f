"""Browser fixtures: Debian's Chromium driven by Playwright (``npx playwright install``
cannot download browsers here), against the real service."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import pytest
from playwright.sync_api import Browser, Page, sync_playwright

from tests.service.conftest import (  # noqa: F401  (fixtures shared with the service tests)
    closed_port,
    demo_video,
    demo_video_master,
    make_server,
    media_dir,
    mosquitto,
    wait_until,
)

CHROMIUM = Path("/usr/bin/chromium")
ARTIFACTS = Path(__file__).resolve().parents[2] / "out" / "test-artifacts"
CHROMIUM_ARGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
]


@pytest.fixture(scope="session")
def browser() -> Iterator[Browser]:
    if not CHROMIUM.exists():
        pytest.fail(f"{CHROMIUM} is missing (scripts/test installs Debian's chromium)")
    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=str(CHROMIUM), args=CHROMIUM_ARGS)
        yield b
        b.close()


@pytest.fixture
def page(browser: Browser) -> Iterator[Page]:
    ctx = browser.new_context(viewport={"width": 1280, "height": 800})
    pg = ctx.new_page()
    errors: list[str] = []
    pg.on("pageerror", lambda e: errors.append(str(e)))
    # The service's content security policy: anything the page does that it forbids is
    # refused with a console error saying so.
    pg.on(
        "console",
        lambda m: errors.append(m.text) if "Content Security Policy" in m.text else None,
    )
    yield pg
    ctx.close()
    assert not errors, f"JavaScript errors or refusals on the page: {errors}"


@pytest.fixture
def artifacts() -> Path:
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    return ARTIFACTS


def wait_js(page: Page, expression: str, timeout: float = 20000) -> None:
    """Wait until ``expression`` is truthy in ``page`` (``timeout`` ms). Playwright's
    ``wait_for_function`` compiles its predicate in the page with ``eval``, which the
    dashboard's content security policy refuses (as it should); ``page.evaluate`` runs
    through the browser's debugging protocol, outside the policy."""
    wait_until(lambda: page.evaluate(expression), timeout / 1000, expression)
