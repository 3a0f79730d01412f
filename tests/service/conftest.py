"""Service fixtures: a real uvicorn server on a free port, real video files, a real RTSP
server (gst-rtsp-server under the system Python) and a real HTTP MJPEG server (ffmpeg)."""

from __future__ import annotations

import contextlib
import json
import os
import re
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import httpx
import pytest
import uvicorn
from pydantic import TypeAdapter, ValidationError
from websockets.sync.client import ClientConnection, connect

from service.app import create_app
from service.messages import JSON_MESSAGES, TEXT_MESSAGES
from service.settings import Settings
from tracker.synth import demo_scene

HERE = Path(__file__).parent
RTSP_CAMERA = HERE.parents[1] / "docker" / "camera" / "rtsp_camera.py"
SYSTEM_PYTHON = "/usr/bin/python3"


def bound_socket() -> socket.socket:
    """A listening-ready TCP socket on a free local port, kept bound: a server given the
    socket itself (not its number) cannot lose the port to another process meanwhile."""
    s = socket.socket()
    s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    s.bind(("127.0.0.1", 0))
    return s


@pytest.fixture
def closed_port() -> Iterator[int]:
    """A local port that refuses connections for the whole test: bound and never listening,
    so that nothing else can start listening on it (unlike a fixed port such as 9)."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        yield int(s.getsockname()[1])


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
    socket: socket.socket
    ws_base: str = field(init=False)

    def __post_init__(self) -> None:
        self.ws_base = self.base.replace("http://", "ws://")

    def ws(self, path: str, auth: bool = False, **kw: Any) -> ClientConnection:
        """A WebSocket to ``path``; ``auth``: with the API key's header, as the HTTP client."""
        if auth and "authorization" in self.http.headers:
            kw["additional_headers"] = {"Authorization": self.http.headers["authorization"]}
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
        sock = bound_socket()
        port = int(sock.getsockname()[1])
        config = uvicorn.Config(
            create_app(settings), log_level="warning", ws_per_message_deflate=False
        )
        server = uvicorn.Server(config)
        th = threading.Thread(target=server.run, kwargs={"sockets": [sock]}, daemon=True)
        th.start()
        wait_until(lambda: server.started, 20, "uvicorn start-up")
        base = f"http://127.0.0.1:{port}"
        headers = {}
        if settings.api_key is not None:
            headers["Authorization"] = f"Bearer {settings.api_key.get_secret_value()}"
        client = httpx.Client(base_url=base, timeout=10, headers=headers)
        s = Server(settings, base, client, server, th, sock)
        servers.append(s)
        return s

    yield make
    for s in servers:
        s.stop()
        s.socket.close()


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


def conforms(message_id: str, payload: str) -> Any:
    """Check that ``payload`` (a WebSocket message or an MQTT payload, as sent) is what the
    AsyncAPI contract (service/messages.py) says message ``message_id`` carries: strictly,
    no field missing, none extra, none of another type. Returns it decoded."""
    if message_id in TEXT_MESSAGES:
        schema = TEXT_MESSAGES[message_id][0]
        ok = (
            payload in schema["enum"]
            if "enum" in schema
            else re.fullmatch(schema["pattern"], payload)
        )
        assert ok, f"{message_id}: {payload!r} is not {schema}"
        return payload
    kind = JSON_MESSAGES[message_id][0]
    try:
        TypeAdapter(kind).validate_json(payload, strict=True)
    except ValidationError as e:
        raise AssertionError(f"{message_id} breaks the contract: {e}\n{payload[:500]}") from e
    return json.loads(payload)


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


def worker_pids() -> list[int]:
    """The service's worker processes: children of this (test) process started by
    multiprocessing's spawn."""
    pids = []
    for d in Path("/proc").iterdir():
        if not d.name.isdigit():
            continue
        try:
            ppid = int((d / "stat").read_text().rsplit(")", 1)[1].split()[1])
            cmd = (d / "cmdline").read_bytes()
        except (OSError, IndexError, ValueError):
            continue
        if ppid == os.getpid() and b"spawn_main" in cmd:
            pids.append(int(d.name))
    return pids


# --- the service as a user runs it ------------------------------------------------


class Proc:
    """``python -m service`` in its own process group. With ``FLOWSENTRY_PORT=0`` it binds a
    free port itself, read from its start-up line: no port is picked, released and raced
    for."""

    def __init__(self, env: dict[str, str]) -> None:
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "service"],
            env=env,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
            start_new_session=True,
        )
        self.lines: list[str] = []
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

        def started() -> int:
            if self.proc.poll() is not None:
                self._reader.join(5)
                raise AssertionError(f"service exited: {self.output}")
            found = [m for ln in list(self.lines) if (m := _LISTENING.search(ln))]
            return int(found[0].group(1)) if found else 0

        self.port = int(wait_until(started, 30, "python -m service to listen"))
        self.base = f"http://127.0.0.1:{self.port}"
        assert httpx.get(self.base + "/healthz", timeout=5).status_code == 200

    def _read(self) -> None:
        assert self.proc.stdout is not None
        for line in self.proc.stdout:
            self.lines.append(line)

    @property
    def output(self) -> str:
        return "".join(self.lines)

    def stop(self) -> str:
        """SIGTERM to the whole process group, as systemd or `timeout` do; the output."""
        os.killpg(self.proc.pid, signal.SIGTERM)
        self.proc.wait(timeout=20)
        self._reader.join(10)
        return self.output


_LISTENING = re.compile(r"Uvicorn running on http://[^:]+:(\d+)")


@pytest.fixture
def env(tmp_path: Path) -> Iterator[dict[str, str]]:
    e = {k: v for k, v in os.environ.items() if not k.startswith("FLOWSENTRY_")}
    e.update(
        FLOWSENTRY_DB=str(tmp_path / "state" / "streams.db"),
        FLOWSENTRY_MEDIA_DIR=str(tmp_path / "media"),
        FLOWSENTRY_PORT="0",
    )
    yield e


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


def start_rtsp(port: int = 0, size: str = "320x240", tries: int = 3) -> RtspServer:
    """Start the camera and check that it accepts a connection. Once (CI, 2026-12-17) a
    server printed its port and then refused every connection; such a start is reported
    on stderr with the server's own output and retried, and fails the test after
    ``tries``."""
    if not Path(SYSTEM_PYTHON).exists():
        pytest.fail(f"{SYSTEM_PYTHON} is missing (scripts/test installs python3-gst-1.0)")
    problems = []
    for _ in range(tries):
        # A file, not a pipe: it never fills up; it lives as long as the server does.
        err = tempfile.TemporaryFile(mode="w+")  # noqa: SIM115
        proc = subprocess.Popen(
            [SYSTEM_PYTHON, str(RTSP_CAMERA), "--port", str(port), "--size", size],
            stdout=subprocess.PIPE,
            stderr=err,
            text=True,
        )
        assert proc.stdout is not None
        line = proc.stdout.readline()
        if line.startswith("PORT ") and accepts(int(line.split()[1])):
            return RtspServer(int(line.split()[1]), proc)
        proc.kill()
        proc.wait(10)
        err.seek(0)
        problems.append(f"printed {line!r}, exit {proc.returncode}, stderr: {err.read()[-2000:]}")
        print(f"RTSP server start failed, retrying: {problems[-1]}", file=sys.stderr)
    pytest.fail(f"RTSP server did not start in {tries} tries: {problems}")


def accepts(port: int) -> bool:
    try:
        with socket.create_connection(("127.0.0.1", port), timeout=5):
            return True
    except OSError:
        return False


@pytest.fixture
def rtsp() -> Iterator[Callable[..., RtspServer]]:
    """Factory: ``rtsp()`` starts a server, ``rtsp(port)`` restarts one on that port
    (``size="WxH"``: its picture size)."""
    started: list[RtspServer] = []

    def make(port: int = 0, size: str = "320x240") -> RtspServer:
        s = start_rtsp(port, size)
        started.append(s)
        return s

    yield make
    for s in started:
        s.kill()


# --- a real HTTP MJPEG server -------------------------------------------------------


@dataclass
class MjpegServer:
    """``ffmpeg -f mpjpeg -listen 1`` serving the demo clip, looped, to one client."""

    port: int
    proc: subprocess.Popen[bytes]

    @property
    def url(self) -> str:
        return f"http://127.0.0.1:{self.port}/cam.mjpg"

    def kill(self) -> None:
        self.proc.kill()
        self.proc.wait(10)


def start_mjpeg(clip: Path, port: int = 0, tries: int = 5) -> MjpegServer:
    """ffmpeg needs a port number, not a socket: a free one is picked, and picked again if
    ffmpeg could not listen on it (taken meanwhile). ``port`` restarts on that port."""
    if shutil.which("ffmpeg") is None:
        pytest.fail("ffmpeg is missing (scripts/test installs it)")
    for _ in range(tries):
        p = port or _free_port_number()
        url = f"http://127.0.0.1:{p}/cam.mjpg"
        cmd = ["ffmpeg", "-loglevel", "error", "-re", "-stream_loop", "-1", "-i", str(clip)]
        cmd += ["-f", "mpjpeg", "-q:v", "4", "-listen", "1", url]
        proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)

        # Probing the port would take ffmpeg's single connection: look for ffmpeg's own
        # socket on the port in /proc instead (listening, or already serving a client that
        # connected first: a restarted camera's client retries all the time).
        def up(proc: subprocess.Popen[bytes] = proc, p: int = p) -> bool:
            return proc.poll() is not None or _listens(proc.pid, p)

        wait_until(up, 10, "ffmpeg to listen or exit")
        if proc.poll() is None:
            return MjpegServer(p, proc)
        proc.wait(10)
    pytest.fail(f"ffmpeg could not listen after {tries} tries")


def _free_port_number() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _listens(pid: int, port: int) -> bool:
    """Whether process ``pid`` holds a socket on local TCP ``port`` that listens (0A) or
    serves a connection (01)."""
    try:
        inodes = {
            os.readlink(f"/proc/{pid}/fd/{fd}")[8:-1]
            for fd in os.listdir(f"/proc/{pid}/fd")
            if os.readlink(f"/proc/{pid}/fd/{fd}").startswith("socket:[")
        }
        lines = Path("/proc/net/tcp").read_text().splitlines()[1:]
    except OSError:
        return False  # the process is gone (or going): the caller sees it exit
    hexport = f":{port:04X}"
    return any(
        f[1].endswith(hexport) and f[3] in ("0A", "01") and f[9] in inodes
        for f in (ln.split() for ln in lines)
    )


@pytest.fixture
def mjpeg_server(demo_video_master: Path) -> Iterator[Callable[..., MjpegServer]]:
    """Factory: ``mjpeg_server()`` starts one, ``mjpeg_server(port)`` restarts one there."""
    started: list[MjpegServer] = []

    def make(port: int = 0) -> MjpegServer:
        m = start_mjpeg(demo_video_master, port)
        started.append(m)
        return m

    yield make
    for m in started:
        m.kill()


@pytest.fixture
def mjpeg(mjpeg_server: Callable[..., MjpegServer]) -> str:
    return mjpeg_server().url


# --- a real MQTT broker (Debian's mosquitto) -------------------------------------------


@dataclass
class Broker:
    port: int
    proc: subprocess.Popen[bytes]
    url: str
    ca: Path | None = None  # with TLS: the CA certificate that signed the broker's

    def kill(self) -> None:
        self.proc.kill()
        self.proc.wait(10)


def make_certificates(folder: Path) -> tuple[Path, Path, Path]:
    """A test CA and a server certificate it signed for 127.0.0.1 (openssl): (ca, cert,
    key)."""
    ca, ca_key = folder / "ca.crt", folder / "ca.key"
    cert, key, csr, ext = (folder / n for n in ("server.crt", "server.key", "s.csr", "s.ext"))
    ext.write_text("subjectAltName=IP:127.0.0.1\n")
    for cmd in (
        f"req -x509 -newkey rsa:2048 -nodes -days 2 -subj /CN=test-ca -keyout {ca_key} -out {ca}",
        f"req -newkey rsa:2048 -nodes -subj /CN=127.0.0.1 -keyout {key} -out {csr}",
        f"x509 -req -in {csr} -CA {ca} -CAkey {ca_key} -CAcreateserial -days 2 -extfile {ext}"
        f" -out {cert}",
    ):
        subprocess.run(["openssl", *cmd.split()], check=True, capture_output=True)
    return ca, cert, key


def start_mosquitto(
    folder: Path, port: int = 0, user: str | None = None, tls: bool = False, tries: int = 5
) -> Broker:
    """A broker on a free loopback port (``port`` restarts one there); with ``user`` it
    needs that user and the password "secret"; with ``tls`` it speaks TLS only, with a
    certificate of a test CA (``Broker.ca``). Mosquitto takes a port number, not a socket:
    a port is picked, and picked again if mosquitto could not listen on it."""
    if shutil.which("mosquitto") is None:
        pytest.fail("mosquitto is missing (scripts/test installs it)")
    ca = None
    for _ in range(tries):
        p = port or _free_port_number()
        conf = folder / f"mosquitto-{p}.conf"
        lines = [f"listener {p} 127.0.0.1", "persistence false"]
        if tls:
            ca, cert, key = make_certificates(folder)
            lines += [f"cafile {ca}", f"certfile {cert}", f"keyfile {key}"]
        if os.geteuid() == 0:  # as root, mosquitto would switch to a user who cannot read tmp
            lines.append("user root")
        if user:
            pw = folder / "passwd"
            subprocess.run(["mosquitto_passwd", "-b", "-c", str(pw), user, "secret"], check=True)
            lines += ["allow_anonymous false", f"password_file {pw}"]
        else:
            lines.append("allow_anonymous true")
        conf.write_text("\n".join(lines) + "\n")
        log = (folder / f"mosquitto-{p}.log").open("wb")
        proc = subprocess.Popen(["mosquitto", "-c", str(conf)], stdout=log, stderr=log)

        def up(proc: subprocess.Popen[bytes] = proc, p: int = p) -> bool:
            return proc.poll() is not None or accepts(p)

        wait_until(up, 10, "mosquitto to listen")
        if proc.poll() is None:
            auth = f"{user}:secret@" if user else ""
            scheme = "mqtts" if tls else "mqtt"
            return Broker(p, proc, f"{scheme}://{auth}127.0.0.1:{p}", ca)
    pytest.fail(f"mosquitto could not listen after {tries} tries")


@pytest.fixture
def mosquitto(tmp_path: Path) -> Iterator[Callable[..., Broker]]:
    """Factory: ``mosquitto()``, ``mosquitto(user="u")``, ``mosquitto(tls=True)``,
    ``mosquitto(port=p)`` (restart)."""
    started: list[Broker] = []

    def make(port: int = 0, user: str | None = None, tls: bool = False) -> Broker:
        b = start_mosquitto(tmp_path, port, user, tls)
        started.append(b)
        return b

    yield make
    for b in started:
        if b.proc.poll() is None:
            b.kill()


class Subscriber:
    """A real MQTT client that keeps every message under ``topic`` (the latest per topic
    in ``last``, all of them in ``all``)."""

    def __init__(self, broker: Broker, topic: str = "flowsentry/#", user: str | None = None):
        """Over TLS when the broker speaks it, trusting its test CA."""
        import paho.mqtt.client as mqtt
        from paho.mqtt.enums import CallbackAPIVersion

        self.all: list[tuple[str, str]] = []
        self.last: dict[str, str] = {}
        self._lock = threading.Lock()
        self.client = mqtt.Client(CallbackAPIVersion.VERSION2)
        if user:
            self.client.username_pw_set(user, "secret")
        if broker.ca is not None:
            self.client.tls_set(ca_certs=str(broker.ca))
        self.client.on_message = self._on_message
        self.client.on_connect = lambda c, *a: c.subscribe(topic, qos=1)
        subscribed = threading.Event()
        self.client.on_subscribe = lambda *a: subscribed.set()
        self.client.connect("127.0.0.1", broker.port)
        self.client.loop_start()
        # Subscribed on return: what is published from now on reaches it.
        assert subscribed.wait(10), f"no subscription to {topic} in 10 s"

    def _on_message(self, client: Any, userdata: Any, msg: Any) -> None:
        with self._lock:
            self.all.append((msg.topic, msg.payload.decode()))
            self.last[msg.topic] = msg.payload.decode()

    def get(self, topic: str) -> str | None:
        with self._lock:
            return self.last.get(topic)

    def wait(self, topic: str, cond: Callable[[str], bool] = bool, timeout_s: float = 30) -> str:
        return str(
            wait_until(
                lambda: (v := self.get(topic)) is not None and cond(v) and v, timeout_s, topic
            )
        )

    def close(self) -> None:
        self.client.loop_stop()
        self.client.disconnect()


class Forwarder:
    """A TCP port on 127.0.0.1 that passes every connection on to another port, both ways
    (a broker restarted behind it: clients can subscribe on the broker's own port before
    the node, which knows only this one, can reach it). A context manager: closing stops
    new connections."""

    def __init__(self, port: int, target: int) -> None:
        self.target = target
        self.sock = socket.socket()
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        self.sock.bind(("127.0.0.1", port))
        self.sock.listen()
        threading.Thread(target=self._accept, daemon=True).start()

    def _accept(self) -> None:
        while True:
            try:
                near, _ = self.sock.accept()
            except OSError:
                return  # closed
            far = socket.create_connection(("127.0.0.1", self.target))
            for a, b in ((near, far), (far, near)):
                threading.Thread(target=_pipe, args=(a, b), daemon=True).start()

    def close(self) -> None:
        self.sock.close()

    def __enter__(self) -> Forwarder:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _pipe(src: socket.socket, dst: socket.socket) -> None:
    try:
        while data := src.recv(65536):
            dst.sendall(data)
    except OSError:
        pass
    finally:
        for s in (src, dst):
            with contextlib.suppress(OSError):
                s.shutdown(socket.SHUT_RDWR)
