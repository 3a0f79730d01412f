"""The dashboard in a real browser against a real server with real streams."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import pytest
from playwright.sync_api import Browser, Page, expect

from tests.dashboard.conftest import wait_js
from tests.service.conftest import Broker, Server, wait_until
from tracker import nuisance_scene

REPO = Path(__file__).resolve().parents[2]

# Pixels of the overlay canvas in the box colours (moving: #00c800, estimated: #ffa500).
COUNT_BOX_PIXELS = """() => {
  const c = document.getElementById('overlay');
  const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;
  let moving = 0, estimated = 0;
  for (let i = 0; i < d.length; i += 4) {
    if (d[i + 3] < 200) continue;
    if (d[i] < 40 && d[i + 1] > 170 && d[i + 2] < 40) moving++;
    else if (d[i] > 220 && d[i + 1] > 140 && d[i + 1] < 190 && d[i + 2] < 40) estimated++;
  }
  return {moving, estimated, width: c.width, height: c.height};
}"""


def test_lists_streams_and_draws_boxes(
    make_server: Callable[..., Server], page: Page, artifacts: Path
) -> None:
    server = make_server()
    sid = server.http.post(
        "/v1/streams", json={"url": "synthetic://demo", "loop": True, "name": "yard"}
    ).json()["id"]
    page.goto(server.base + "/")
    row = page.locator(f'tr[data-id="{sid}"]')
    expect(row).to_contain_text("yard")
    expect(row.locator(".badge")).to_have_text("running")
    expect(page.locator("#live-title")).to_have_text("yard")
    # The overlay draws the tracks of the WebSocket messages...
    wait_js(page, "window.flowsentry.overlay.drawn > 0", timeout=20000)
    overlay = page.evaluate("window.flowsentry.overlay")
    assert overlay["drawn"] == overlay["tracks"] > 0
    # ...as real pixels in the box colours, over a live (not greyed) picture.
    wait_js(page, f"({COUNT_BOX_PIXELS})().moving > 50", timeout=20000)
    expect(page.locator("#viewer")).not_to_have_class("viewer stale")
    expect(page.locator("#banner")).to_be_hidden()
    # The MJPEG preview is showing frames.
    wait_js(page, "document.getElementById('video').naturalWidth === 320", timeout=20000)
    page.wait_for_timeout(1500)  # let the chart collect a few points
    page.screenshot(path=str(artifacts / "dashboard.png"))


def test_add_a_stream_through_the_form(
    make_server: Callable[..., Server], page: Page, demo_video: Path
) -> None:
    server = make_server()
    page.goto(server.base + "/")
    form = page.locator("#add-form")
    form.locator('input[name="url"]').fill("file:demo.mp4")
    form.locator('input[name="name"]').fill("from the form")
    form.locator('input[name="loop"]').check()
    form.locator('input[name="window_frames"]').fill("8")
    form.locator('button[type="submit"]').click()
    expect(page.locator("#live-title")).to_have_text("from the form")
    streams = server.http.get("/v1/streams").json()["streams"]
    assert [(s["name"], s["loop"], s["tracker"]) for s in streams] == [
        ("from the form", True, {"window_frames": 8})
    ]
    expect(page.locator(f'tr[data-id="{streams[0]["id"]}"]')).to_contain_text("from the form")
    # A bad URL is refused with the service's reason.
    form.locator('input[name="url"]').fill("ftp://nowhere/x")
    form.locator('button[type="submit"]').click()
    expect(page.locator("#add-error")).to_contain_text("unsupported url scheme")


def test_reconnecting_stream_is_shown_as_such(
    make_server: Callable[..., Server], page: Page, closed_port: int
) -> None:
    server = make_server()
    url = f"rtsp://127.0.0.1:{closed_port}/offline"
    sid = server.http.post("/v1/streams", json={"url": url, "name": "dead cam"}).json()["id"]
    page.goto(server.base + f"/#{sid}")
    expect(page.locator(f'tr[data-id="{sid}"] .badge')).to_have_text("reconnecting", timeout=20000)
    expect(page.locator(f'tr[data-detail-for="{sid}"]')).to_contain_text("could not connect")
    expect(page.locator("#viewer")).to_have_class("viewer stale")
    expect(page.locator("#banner")).to_contain_text("reconnecting")


def test_stream_that_goes_down_is_greyed(
    make_server: Callable[..., Server], page: Page, demo_video: Path
) -> None:
    server = make_server()
    sid = server.http.post("/v1/streams", json={"url": "file:demo.mp4"}).json()["id"]
    page.goto(server.base + f"/#{sid}")
    wait_js(page, "window.flowsentry.overlay.frame_index > 0", timeout=20000)
    # The file ends (300 frames at 50 fps): the last picture must not look live.
    expect(page.locator("#banner")).to_contain_text("stopped", timeout=30000)
    expect(page.locator("#viewer")).to_have_class("viewer stale")


def test_api_key(make_server: Callable[..., Server], page: Page) -> None:
    server = make_server(api_key="s3cret")
    sid = server.http.post("/v1/streams", json={"url": "synthetic://demo", "loop": True}).json()[
        "id"
    ]
    urls: list[str] = []
    page.on("request", lambda r: urls.append(r.url))
    page.on("websocket", lambda ws: urls.append(ws.url))
    page.goto(server.base + "/")
    expect(page.locator("#notice")).to_contain_text("requires an API key")
    page.fill("#api-key", "wrong")
    page.click('#key-form button[type="submit"]')
    expect(page.locator("#notice")).to_contain_text("Wrong API key")
    page.fill("#api-key", "s3cret")
    page.click('#key-form button[type="submit"]')
    expect(page.locator(f'tr[data-id="{sid}"]')).to_be_visible()
    expect(page.locator("#notice")).to_be_hidden()
    wait_js(page, "window.flowsentry.overlay.drawn > 0", timeout=20000)
    # The key is kept in the browser for the next visit.
    page.reload()
    expect(page.locator(f'tr[data-id="{sid}"]')).to_be_visible()
    wait_js(page, "window.flowsentry.overlay.drawn > 0", timeout=20000)
    # The key never travels in a URL: the WebSocket and the preview carry a ticket.
    assert not [u for u in urls if "s3cret" in u], urls
    live = [u for u in urls if f"/v1/streams/{sid}/" in u]
    assert any(u.startswith("ws://") and "ticket=" in u for u in live), live
    assert any("preview.mjpg?ticket=" in u for u in live), live


def test_phone_screen(
    make_server: Callable[..., Server], browser: Browser, artifacts: Path
) -> None:
    server = make_server()
    server.http.post("/v1/streams", json={"url": "synthetic://demo", "loop": True, "name": "yard"})
    ctx = browser.new_context(
        viewport={"width": 390, "height": 844}, is_mobile=True, has_touch=True
    )
    page = ctx.new_page()
    page.goto(server.base + "/")
    wait_js(page, "window.flowsentry.overlay.drawn > 0", timeout=20000)
    # Nothing wider than the screen: the live view fits and the page does not scroll sideways.
    assert page.evaluate("document.documentElement.scrollWidth") <= 390
    box = page.locator("#viewer").bounding_box()
    assert box is not None and box["width"] <= 390
    page.screenshot(path=str(artifacts / "dashboard-phone.png"), full_page=True)
    ctx.close()


def test_readme_shows_a_screenshot() -> None:
    """docs/dashboard.png is a copy of the artifact dashboard-events.png saved by
    test_the_events_list_shows_each_event_with_its_snapshot (below)."""
    shot = REPO / "docs" / "dashboard.png"
    assert shot.exists() and "docs/dashboard.png" in (REPO / "README.md").read_text()


def test_select_and_delete_from_the_table(make_server: Callable[..., Server], page: Page) -> None:
    server = make_server()
    server.http.post("/v1/streams", json={"url": "synthetic://demo", "loop": True, "name": "a"})
    b = server.http.post("/v1/streams", json={"url": "synthetic://demo", "loop": True, "name": "b"})
    page.goto(server.base + "/")
    expect(page.locator("#live-title")).to_have_text("a")
    page.locator(f'tr[data-id="{b.json()["id"]}"]').click()
    expect(page.locator("#live-title")).to_have_text("b")
    page.on("dialog", lambda d: d.accept())
    page.locator(f'tr[data-id="{b.json()["id"]}"] button.delete').click()
    expect(page.locator(f'tr[data-id="{b.json()["id"]}"]')).to_have_count(0)
    expect(page.locator("#live-title")).to_have_text("a")
    assert [s["name"] for s in server.http.get("/v1/streams").json()["streams"]] == ["a"]


def test_points_are_drawn_on_request(make_server: Callable[..., Server], page: Page) -> None:
    server = make_server()
    server.http.post("/v1/streams", json={"url": "synthetic://demo", "loop": True})
    page.goto(server.base + "/")
    wait_js(page, "window.flowsentry.overlay.drawn > 0", timeout=20000)
    assert page.evaluate("window.flowsentry.state.lastFrame.points") is None
    page.check("#show-points")
    wait_js(
        page,
        "(window.flowsentry.state.lastFrame || {}).points && "
        "window.flowsentry.state.lastFrame.points.xy.length > 0",
        timeout=20000,
    )


# Pixels of the overlay in the zone and line colours (#3b82f6, #e040fb), at full alpha.
COUNT_SHAPE_PIXELS = """() => {
  const c = document.getElementById('overlay');
  const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;
  let zone = 0, line = 0;
  for (let i = 0; i < d.length; i += 4) {
    if (d[i + 3] < 250) continue;
    if (Math.abs(d[i] - 59) < 12 && Math.abs(d[i + 1] - 130) < 12 && d[i + 2] > 230) zone++;
    else if (d[i] > 210 && d[i + 1] < 80 && d[i + 2] > 235) line++;
  }
  return {zone, line};
}"""
STOP = {"name": "stop", "points": [[0.40, 0.70], [0.55, 0.70], [0.55, 0.95], [0.40, 0.95]]}
GATE = {"name": "gate", "a": [0.6, 0.6], "b": [0.6, 1.0], "inbound": "left"}


def test_zones_and_lines_are_drawn_with_occupancy_and_counts(
    make_server: Callable[..., Server], page: Page, artifacts: Path
) -> None:
    server = make_server()
    body = {"url": "synthetic://demo?fps=50", "loop": True, "zones": [STOP], "lines": [GATE]}
    server.http.post("/v1/streams", json=body)
    page.goto(server.base + "/")
    # Walker 1 stands in the zone, then crosses the gate: both show on the picture.
    wait_js(page, "window.flowsentry.overlay.labels.includes('stop: 1')", timeout=30000)
    wait_js(
        page, "window.flowsentry.overlay.labels.some(l => /^gate: in [1-9]/.test(l))", timeout=30000
    )
    pixels = page.evaluate(COUNT_SHAPE_PIXELS)
    assert pixels["zone"] > 100 and pixels["line"] > 50, pixels
    expect(page.locator("#shapes li")).to_have_count(2)
    page.screenshot(path=str(artifacts / "dashboard-zones.png"))


def _click(page: Page, x: float, y: float) -> None:
    """A click on the live view at (x, y), relative to the picture."""
    page.locator("#overlay").scroll_into_view_if_needed()
    box = page.locator("#overlay").bounding_box()
    assert box is not None
    page.mouse.click(box["x"] + x * box["width"], box["y"] + y * box["height"])


def test_draw_a_zone_and_a_line_with_the_mouse(
    make_server: Callable[..., Server], page: Page
) -> None:
    server = make_server()
    sid = server.http.post("/v1/streams", json={"url": "synthetic://demo", "loop": True}).json()[
        "id"
    ]
    page.goto(server.base + "/")
    wait_js(page, "window.flowsentry.overlay.drawn > 0", timeout=20000)
    # A bow tie is refused by the service, and the page says why.
    page.click("#draw-zone")
    for x, y in ((0.1, 0.1), (0.5, 0.5), (0.5, 0.1), (0.1, 0.5)):
        _click(page, x, y)
    page.fill("#shape-name", "bay")
    page.click("#shape-save")
    expect(page.locator("#shape-error")).to_contain_text("intersects itself")
    page.click("#shape-cancel")
    # A zone.
    page.click("#draw-zone")
    corners = ((0.2, 0.6), (0.6, 0.6), (0.6, 0.9), (0.2, 0.9))
    for x, y in corners:
        _click(page, x, y)
    page.fill("#shape-name", "bay")
    page.click("#shape-save")
    expect(page.locator('#shapes li[data-shape="bay"]')).to_be_visible()
    zones = server.stream(sid)["zones"]
    assert [z["name"] for z in zones] == ["bay"] and zones[0]["kind"] == "zone"
    for got, want in zip(zones[0]["points"], corners, strict=True):
        assert got == pytest.approx(want, abs=0.01)
    # A line, inbound on its right.
    page.click("#draw-line")
    _click(page, 0.7, 0.2)
    _click(page, 0.7, 0.8)
    page.fill("#shape-name", "door")
    page.select_option("#shape-inbound", "right")
    page.click("#shape-save")
    expect(page.locator('#shapes li[data-shape="door"]')).to_be_visible()
    (line,) = server.stream(sid)["lines"]
    assert line["name"] == "door" and line["inbound"] == "right"
    assert line["a"] == pytest.approx([0.7, 0.2], abs=0.01)
    assert line["b"] == pytest.approx([0.7, 0.8], abs=0.01)
    wait_js(
        page, "window.flowsentry.overlay.labels.some(l => l.startsWith('door: in'))", timeout=20000
    )
    # Removed from the list.
    page.locator('#shapes li[data-shape="bay"] button').click()
    expect(page.locator('#shapes li[data-shape="bay"]')).to_have_count(0)
    assert server.stream(sid)["zones"] == [] and len(server.stream(sid)["lines"]) == 1


def test_the_events_list_shows_each_event_with_its_snapshot(
    make_server: Callable[..., Server], page: Page, artifacts: Path
) -> None:
    server = make_server(api_key="s3cret")  # the pictures are fetched with the key
    body = {"url": "synthetic://demo?fps=50", "loop": True, "zones": [STOP], "lines": [GATE]}
    auth = {"Authorization": "Bearer s3cret"}
    sid = server.http.post("/v1/streams", json=body, headers=auth).json()["id"]
    page.goto(server.base + "/")
    page.fill("#api-key", "s3cret")
    page.click('#key-form button[type="submit"]')
    wait_js(page, "window.flowsentry.events.pictures > 0", timeout=30000)
    wait_js(
        page,
        "[...document.querySelectorAll('#event-list img')].some(i => i.naturalWidth === 320)",
        timeout=20000,
    )
    stored = server.http.get("/v1/events", params={"stream": sid}, headers=auth).json()["events"]
    shown = page.locator("#event-list li")
    expect(shown.first).to_contain_text("#")
    ids = page.eval_on_selector_all("#event-list li", "els => els.map(e => e.dataset.event)")
    assert set(ids) <= {e["id"] for e in stored} | set(ids[:2])  # newer ones may have come
    wait_js(
        page,
        "[...document.querySelectorAll('#event-list li')].some(li => "
        "/crossed gate in/.test(li.textContent))",
        timeout=30000,
    )
    expect(page.locator("#no-events")).to_be_hidden()
    page.screenshot(path=str(artifacts / "dashboard-events.png"), full_page=True)


def test_the_mqtt_state_is_shown(
    make_server: Callable[..., Server], mosquitto: Callable[..., Broker], page: Page
) -> None:
    page.goto(make_server().base + "/")
    expect(page.locator("#live-title")).to_be_visible()
    expect(page.locator("#mqtt")).to_be_hidden()  # MQTT off
    broker = mosquitto()
    server = make_server(mqtt_url=broker.url, node_id="node-a")
    page.goto(server.base + "/")
    expect(page.locator("#mqtt")).to_have_text("MQTT connected", timeout=20000)
    broker.kill()
    expect(page.locator("#mqtt")).to_contain_text("MQTT disconnected", timeout=30000)


def test_the_nuisance_map_is_shown_and_suggests_a_mask(
    make_server: Callable[..., Server], page: Page, media_dir: Path, artifacts: Path
) -> None:
    server = make_server()
    tree = nuisance_scene("branches", seconds=20.0, amplitude_px=6.0, freq_hz=0.6)
    tree.write_video(media_dir / "tree.mp4", fps=25.0)
    sid = server.http.post(
        "/v1/streams", json={"url": "file:tree.mp4", "loop": True, "realtime": False}
    ).json()["id"]
    wait_until(lambda: server.stream(sid)["counters"]["frames_processed"] >= 900, 90, "frames")
    page.goto(server.base + "/")
    # The live view runs (frames arrive; on a tree alone there is no box to wait for).
    wait_js(page, "window.flowsentry.overlay.frame_index > 0", timeout=20000)
    page.check("#show-nuisance")
    wait_js(page, "window.flowsentry.nuisance.pictures > 0", timeout=20000)
    expect(page.locator("#nuisance")).to_be_visible()
    page.click("#suggest-mask")
    expect(page.locator("#draw-form")).to_be_visible()
    expect(page.locator("#shape-name")).to_have_value("nuisance-1")
    expect(page.locator("#shape-mask")).to_be_checked()
    page.locator("#live").screenshot(path=str(artifacts / "dashboard-nuisance.png"))
    page.click("#shape-save")
    expect(page.locator('#shapes li[data-shape="nuisance-1"]')).to_be_visible()
    (zone,) = server.stream(sid)["zones"]
    assert zone["kind"] == "mask" and len(zone["points"]) >= 3
    assert max(y for _, y in zone["points"]) < 0.7  # on the crown, not the ground
