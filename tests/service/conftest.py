"""Service fixtures: a real uvicorn server on a free port, real video files, a real RTSP
server (gst-rtsp-server under the system Python) and a real HTTP MJPEG server (ffmpeg)."""

from __future__ import annotations

import json
import os
import shutil
import signal
import socket
import subprocess
import threading
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import httpx
import pytest
import uvicorn
from websockets.sync.client import ClientConnection, connect

from service.app import create_app
from service.settings import Settings
from tracker.synth import demo_scene

HERE = Path(__file__).parent
SYSTEM_PYTHON = "/usr/bin/python3"


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def wait_until(cond: Callable[[], Any], timeout_s: float = 20.0, what: str = "condition") -> Any:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        v = cond()
        if v:
            return v
        time.sleep(0.05)
    raise AssertionError(f"timed out after {timeout_s} s waiting for {what}")


@dataclass
class Server:
    """A running app: ``http`` is an httpx client bound to it."""

    settings: Settings
    base: str
    http: httpx.Client
    _server: uvicorn.Server
    _thread: threading.Thread
    ws_base: str = field(init=False)

    def __post_init__(self) -> None:
        self.ws_base = self.base.replace("http://", "ws://")

    def ws(self, path: str, **kw: Any) -> ClientConnection:
        return connect(self.ws_base + path, open_timeout=10, **kw)

    def stream(self, sid: str) -> dict[str, Any]:
        r = self.http.get(f"/v1/streams/{sid}")
        assert r.status_code == 200, r.text
        return dict(r.json())

    def wait_state(self, sid: str, *states: str, timeout_s: float = 20.0) -> dict[str, Any]:
        last: dict[str, Any] = {}

        def reached() -> Any:
            last.update(self.stream(sid))
            return last["state"] in states and dict(last)

        try:
            return dict(wait_until(reached, timeout_s, f"stream {sid} in {states}"))
        except AssertionError as exc:
            raise AssertionError(f"{exc}; last seen: {last}") from None

    def stop(self) -> None:
        self._server.should_exit = True
        self._thread.join(10)
        self.http.close()


@pytest.fixture
def media_dir(tmp_path: Path) -> Path:
    d = tmp_path / "media"
    d.mkdir()
    return d


@pytest.fixture
def make_server(tmp_path: Path, media_dir: Path) -> Iterator[Callable[..., Server]]:
    servers: list[Server] = []

    def make(**overrides: Any) -> Server:
        opts: dict[str, Any] = {
            "db": tmp_path / "streams.db",
            "media_dir": media_dir,
            "demo": False,
            "open_timeout_s": 3.0,
            "read_timeout_s": 2.0,
            "reconnect_initial_s": 0.2,
            "reconnect_max_s": 1.0,
        }
        opts.update(overrides)
        settings = Settings(**opts)
        port = free_port()
        config = uvicorn.Config(
            create_app(settings),
            host="127.0.0.1",
            port=port,
            log_level="warning",
            ws_per_message_deflate=False,
        )
        server = uvicorn.Server(config)
        th = threading.Thread(target=server.run, daemon=True)
        th.start()
        wait_until(lambda: server.started, 20, "uvicorn start-up")
        base = f"http://127.0.0.1:{port}"
        headers = {}
        if settings.api_key is not None:
            headers["Authorization"] = f"Bearer {settings.api_key.get_secret_value()}"
        s = Server(
            settings, base, httpx.Client(base_url=base, timeout=10, headers=headers), server, th
        )
        servers.append(s)
        return s

    yield make
    for s in servers:
        s.stop()


@pytest.fixture
def server(make_server: Callable[..., Server]) -> Server:
    return make_server()


def write_demo_video(path: Path, frames: int = 300, fps: float = 50.0) -> Path:
    """The synthetic demo scene as an MPEG-4 file (frame i of the file = scene frame i)."""
    demo_scene(frames=frames).write_video(path, fps)
    return path


@pytest.fixture(scope="session")
def demo_video_master(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return write_demo_video(tmp_path_factory.mktemp("video") / "demo.mp4")


@pytest.fixture
def demo_video(media_dir: Path, demo_video_master: Path) -> Path:
    dst = media_dir / "demo.mp4"
    shutil.copy(demo_video_master, dst)
    return dst


def collect(
    ws: ClientConnection, until: Callable[[dict[str, Any]], bool], timeout_s: float = 30.0
) -> list[dict[str, Any]]:
    """Messages from ``ws`` up to and including the first for which ``until`` is true."""
    out: list[dict[str, Any]] = []
    deadline = time.monotonic() + timeout_s
    while True:
        left = deadline - time.monotonic()
        if left <= 0:
            kinds = [m.get("type") for m in out[-5:]]
            last = json.dumps(out[-1])[:300] if out else "none"
            raise AssertionError(f"no expected message within {timeout_s} s; last: {kinds} {last}")
        try:
            msg = json.loads(ws.recv(timeout=left))
        except TimeoutError:
            continue
        out.append(msg)
        if until(msg):
            return out


# --- a real RTSP server -------------------------------------------------------------


@dataclass
class RtspServer:
    port: int
    proc: subprocess.Popen[str]

    @property
    def url(self) -> str:
        return f"rtsp://127.0.0.1:{self.port}/test"

    def kill(self) -> None:
        if self.proc.poll() is None:
            os.kill(self.proc.pid, signal.SIGCONT)
            self.proc.kill()
        self.proc.wait(10)

    def pause(self) -> None:
        os.kill(self.proc.pid, signal.SIGSTOP)

    def resume(self) -> None:
        os.kill(self.proc.pid, signal.SIGCONT)


def start_rtsp(port: int = 0) -> RtspServer:
    if not Path(SYSTEM_PYTHON).exists():
        pytest.fail(f"{SYSTEM_PYTHON} is missing (scripts/test installs python3-gst-1.0)")
    proc = subprocess.Popen(
        [SYSTEM_PYTHON, str(HERE / "rtsp_server.py"), "--port", str(port)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    assert proc.stdout is not None
    line = proc.stdout.readline()
    if not line.startswith("PORT "):
        proc.kill()
        err = proc.stderr.read() if proc.stderr else ""
        pytest.fail(f"RTSP server did not start: {line!r} {err}")
    return RtspServer(int(line.split()[1]), proc)


@pytest.fixture
def rtsp() -> Iterator[Callable[..., RtspServer]]:
    """Factory: ``rtsp()`` starts a server, ``rtsp(port)`` restarts one on that port."""
    started: list[RtspServer] = []

    def make(port: int = 0) -> RtspServer:
        s = start_rtsp(port)
        started.append(s)
        return s

    yield make
    for s in started:
        s.kill()


# --- a real HTTP MJPEG server -------------------------------------------------------


@pytest.fixture
def mjpeg(demo_video_master: Path) -> Iterator[str]:
    """``ffmpeg -f mpjpeg -listen 1``: serves the demo clip, looped, to one client."""
    if shutil.which("ffmpeg") is None:
        pytest.fail("ffmpeg is missing (scripts/test installs it)")
    port = free_port()
    url = f"http://127.0.0.1:{port}/cam.mjpg"
    proc = subprocess.Popen(
        [
            "ffmpeg",
            "-loglevel",
            "error",
            "-re",
            "-stream_loop",
            "-1",
            "-i",
            str(demo_video_master),
            "-f",
            "mpjpeg",
            "-q:v",
            "4",
            "-listen",
            "1",
            url,
        ],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )

    # Probing the port would take ffmpeg's single connection: look for the bound socket in
    # /proc/net/tcp instead.
    wait_until(lambda: _port_bound(port), 10, "ffmpeg MJPEG server")
    yield url
    proc.kill()
    proc.wait(10)


def _port_bound(port: int) -> bool:
    hexport = f":{port:04X} "
    try:
        lines = Path("/proc/net/tcp").read_text().splitlines()
    except OSError:
        pytest.fail("/proc/net/tcp is unreadable")
    return any(hexport in ln and ln.split()[3] == "0A" for ln in lines[1:])
