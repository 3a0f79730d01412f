"""``python -m service`` as a user runs it: the demo with nothing configured, streams
restored after a restart, a clean shutdown, and clear errors for bad settings."""

from __future__ import annotations

import json
import sqlite3
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import httpx
import pytest
from websockets.sync.client import connect

from .conftest import Proc, collect, wait_until


def test_demo_with_no_configuration(env: dict[str, str]) -> None:
    p = Proc(env)
    try:
        streams = httpx.get(p.base + "/v1/streams").json()["streams"]
        assert [(s["name"], s["url"], s["loop"]) for s in streams] == [
            ("demo", "synthetic://demo", True)
        ]
        sid = streams[0]["id"]
        assert [z["name"] for z in streams[0]["zones"]] == ["stop"]  # to show zones at once
        assert [ln["name"] for ln in streams[0]["lines"]] == ["gate"]
        with connect(f"ws://127.0.0.1:{p.port}/v1/streams/{sid}/ws") as ws:
            m = collect(ws, lambda m: m["type"] == "frame" and len(m["tracks"]) > 0, 30)[-1]
            assert m["tracks"][0]["state"] in ("moving", "estimated")
            collect(ws, lambda m: m["type"] == "frame" and m["zones"]["stop"]["occupancy"], 30)
            collect(ws, lambda m: m["type"] == "event" and m["kind"] == "update", 30)
    finally:
        out = p.stop()
    # A clean exit, not uvicorn's re-raised signal (which hangs a container's PID 1 under qemu).
    assert p.proc.returncode == 0, out
    assert "Application shutdown complete" in out
    assert "ERROR" not in out and "Traceback" not in out, out


def test_restart_restores_streams(env: dict[str, str], closed_port: int) -> None:
    env["FLOWSENTRY_DEMO"] = "0"
    p = Proc(env)
    try:
        assert httpx.get(p.base + "/v1/streams").json()["streams"] == []  # demo off
        body = {
            "url": f"rtsp://user:pw123@127.0.0.1:{closed_port}/cam",
            "name": "yard",
            "tracker": {"window_frames": 7},
        }
        created = httpx.post(p.base + "/v1/streams", json=body).json()
        created2 = httpx.post(
            p.base + "/v1/streams", json={"url": "synthetic://demo", "loop": True}
        ).json()
        httpx.patch(p.base + f"/v1/streams/{created2['id']}", json={"name": "renamed"})
    finally:
        out = p.stop()
    assert "pw123" not in out
    p = Proc(env)
    try:
        streams = {s["id"]: s for s in httpx.get(p.base + "/v1/streams").json()["streams"]}
        assert set(streams) == {created["id"], created2["id"]}
        yard = streams[created["id"]]
        assert (
            yard["name"] == "yard" and yard["url"] == f"rtsp://user:***@127.0.0.1:{closed_port}/cam"
        )
        assert (
            yard["tracker"] == {"window_frames": 7} and yard["created_at"] == created["created_at"]
        )
        assert streams[created2["id"]]["name"] == "renamed"
        wait_until(
            lambda: (
                httpx.get(p.base + f"/v1/streams/{created2['id']}").json()["state"] == "running"
            ),
            what="restored stream running",
        )
        httpx.delete(p.base + f"/v1/streams/{created['id']}")
    finally:
        out = p.stop()
    p = Proc(env)
    try:
        ids = [s["id"] for s in httpx.get(p.base + "/v1/streams").json()["streams"]]
        assert ids == [created2["id"]]
    finally:
        out = p.stop()
    assert "pw123" not in out


def test_a_stored_override_this_tree_no_longer_has_leaves_the_stream_failed(
    env: dict[str, str],
) -> None:
    """A stream stored by an older tree with a tracker setting since removed (as
    ``corner_generator`` was) comes back failed with the reason; the others run."""
    env["FLOWSENTRY_DEMO"] = "0"
    p = Proc(env)
    try:
        body = {"url": "synthetic://demo", "loop": True, "name": "old"}
        old = httpx.post(p.base + "/v1/streams", json=body).json()
        new = httpx.post(p.base + "/v1/streams", json={**body, "name": "new"}).json()
    finally:
        p.stop()
    db = sqlite3.connect(env["FLOWSENTRY_DB"])
    (text,) = db.execute("SELECT spec FROM streams WHERE id = ?", (old["id"],)).fetchone()
    spec = json.loads(text)
    spec["tracker"] = {"corner_generator": "harris"}
    db.execute("UPDATE streams SET spec = ? WHERE id = ?", (json.dumps(spec), old["id"]))
    db.commit()
    db.close()
    p = Proc(env)
    try:
        got = httpx.get(p.base + f"/v1/streams/{old['id']}").json()
        assert got["state"] == "failed"
        assert "not started" in got["detail"] and "corner_generator" in got["detail"]
        wait_until(
            lambda: httpx.get(p.base + f"/v1/streams/{new['id']}").json()["state"] == "running",
            what="the other stream running",
        )
    finally:
        out = p.stop()
    assert "Traceback" not in out, out


@pytest.mark.parametrize(
    ("name", "value", "needle"),
    [
        ("FLOWSENTRY_PORT", "http", "port"),
        ("FLOWSENTRY_TRACKER", '{"window_frames": -3}', "window_frames"),
        ("FLOWSENTRY_TRACKER", "not json", "tracker"),
        ("FLOWSENTRY_MAX_STREAMS", "0", "max_streams"),
    ],
)
def test_bad_settings_are_reported(env: dict[str, str], name: str, value: str, needle: str) -> None:
    env[name] = value
    r = subprocess.run(
        [sys.executable, "-m", "service"], env=env, capture_output=True, text=True, timeout=60
    )
    assert r.returncode == 2, r.stdout + r.stderr
    assert "invalid settings" in r.stderr and needle in r.stderr


def test_openapi_flag_writes_the_spec(tmp_path: Path) -> None:
    out = tmp_path / "spec.json"
    subprocess.run([sys.executable, "-m", "service", "--openapi", str(out)], check=True, timeout=60)
    assert json.loads(out.read_text())["info"]["title"] == "flowsentry"
    bad = subprocess.run(
        [sys.executable, "-m", "service", "--openapi", str(tmp_path / "no" / "dir.json")],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert bad.returncode == 1 and "cannot write" in bad.stderr and "Traceback" not in bad.stderr


def test_streams_setting_seeds_an_empty_store(env: dict[str, str]) -> None:
    env["FLOWSENTRY_STREAMS"] = json.dumps(
        [{"url": "synthetic://demo", "name": "seeded", "loop": True}, {"url": "ftp://nope/x"}]
    )
    p = Proc(env)
    try:
        first = httpx.get(p.base + "/v1/streams").json()["streams"]
        assert [s["name"] for s in first] == ["seeded"]  # no demo: streams were given
    finally:
        out = p.stop()
    assert "FLOWSENTRY_STREAMS: ftp://nope/x not created: unsupported url scheme" in out
    p = Proc(env)
    try:  # the second start restores; it does not add the seed again
        again = httpx.get(p.base + "/v1/streams").json()["streams"]
        assert [s["id"] for s in again] == [first[0]["id"]]
    finally:
        p.stop()


def test_healthcheck_flag(env: dict[str, str]) -> None:
    def check() -> int:
        return subprocess.run(
            [sys.executable, "-m", "service", "--healthcheck"],
            env={**env, "FLOWSENTRY_PORT": str(p.port)},
            capture_output=True,
            timeout=60,
        ).returncode

    p = Proc(env)
    try:
        assert check() == 0
    finally:
        p.stop()
    assert check() == 1


def test_write_demo_clip(tmp_path: Path) -> None:
    import cv2

    out = tmp_path / "clip.mp4"
    subprocess.run(
        [sys.executable, "-m", "service", "--write-demo-clip", str(out)], check=True, timeout=120
    )
    cap = cv2.VideoCapture(str(out))
    n = 0
    while cap.read()[0]:
        n += 1
    assert n == 300 and int(cap.get(cv2.CAP_PROP_FRAME_WIDTH)) == 320


def test_shutdown_is_prompt_with_a_hung_source(env: dict[str, str]) -> None:
    from .conftest import start_rtsp

    env["FLOWSENTRY_DEMO"] = "0"
    env["FLOWSENTRY_READ_TIMEOUT_S"] = "30"  # a shutdown that waited for the read: >= 30 s
    cam = start_rtsp()
    p = Proc(env)
    try:
        sid = httpx.post(p.base + "/v1/streams", json={"url": cam.url}).json()["id"]

        def counters() -> dict[str, Any]:
            return dict(httpx.get(p.base + f"/v1/streams/{sid}").json()["counters"])

        wait_until(lambda: counters()["last_frame_at"], 30, "the RTSP stream to run")
        cam.pause()  # SIGSTOP: the worker is now blocked inside a read
        wait_until(
            lambda: time.time() - counters()["last_frame_at"] > 1.0, 20, "the reader to block"
        )
        t0 = time.monotonic()
        out = p.stop()
        elapsed = time.monotonic() - t0
    finally:
        cam.kill()
    assert p.proc.returncode == 0, out
    assert elapsed < 10.0, f"shutdown took {elapsed:.2f} s with a read blocked for 30 s"


def test_a_bad_secret_setting_is_reported_without_its_value(env: dict[str, str]) -> None:
    env["FLOWSENTRY_MQTT_URL"] = "http://fleet:pw123@broker.local"
    r = subprocess.run(
        [sys.executable, "-m", "service"], env=env, capture_output=True, text=True, timeout=60
    )
    assert r.returncode == 2 and "mqtt_url" in r.stderr and "mqtt://" in r.stderr
    assert "pw123" not in r.stdout + r.stderr
