"""Worker processes: streams run in a few child processes, not in the API's process.

Measured on the 2-core development machine (docs/service.md): with every stream as threads
in one process, the interpreter lock capped the service at about one core and 8 PETS09
streams fell to ~17 fps. Child processes (``worker_processes``, default one per CPU) each
host several streams (each stream: a :class:`~service.worker.Worker` with its two threads),
so streams run in parallel on all cores; a crash inside a decoder takes down one child, which
is restarted with its streams, never the API. Processes start with the streams that need
them (one stream, one process).

Protocol over one ``multiprocessing`` pipe per child: the typed messages below (pickled),
:data:`Command` from the parent, :data:`Report` from the child.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import multiprocessing as mp
import os
import signal
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from multiprocessing.connection import Connection
from typing import Any

import cv2

from tracker import NuisancePicture, TrackerConfig, draw_result

from .logs import configure_worker_process
from .messages import WorkerMessage, status_message
from .model import (
    CUMULATIVE,
    State,
    StreamSpec,
    WorkerTiming,
    running_mean,
    zero_counters,
)
from .urls import ParsedUrl
from .worker import SnapshotEncoder, Worker, jpeg

log = logging.getLogger("flowsentry.pool")

STATS_PERIOD_S = 0.5
_CTX = mp.get_context("spawn")  # fork is unsafe in a process that runs threads


# --- the protocol: parent -> child ----------------------------------------------------


@dataclass(frozen=True)
class Start:
    spec: StreamSpec
    parsed: ParsedUrl
    config: TrackerConfig
    timing: WorkerTiming


@dataclass(frozen=True)
class Stop:
    stream_id: str


@dataclass(frozen=True)
class SetConfig:
    stream_id: str
    config: TrackerConfig


@dataclass(frozen=True)
class SetZones:
    stream_id: str
    zones: list[dict[str, Any]]
    lines: list[dict[str, Any]]


@dataclass(frozen=True)
class ResetCounts:
    stream_id: str


@dataclass(frozen=True)
class SetPoints:
    stream_id: str
    on: bool


@dataclass(frozen=True)
class SnapshotRequest:
    stream_id: str
    overlay: bool
    quality: int
    request: int


@dataclass(frozen=True)
class NuisanceRequest:
    stream_id: str
    request: int


@dataclass(frozen=True)
class Exit:
    pass


Command = (
    Start
    | Stop
    | SetConfig
    | SetZones
    | ResetCounts
    | SetPoints
    | SnapshotRequest
    | NuisanceRequest
    | Exit
)


# --- child -> parent ------------------------------------------------------------------


@dataclass(frozen=True)
class Published:
    """A frame, status or event message of a stream, for its subscribers."""

    stream_id: str
    message: WorkerMessage


@dataclass(frozen=True)
class Stats:
    """Every stream's counters (:func:`service.model.zero_counters` keys), twice a second
    and at each state change."""

    counters: dict[str, dict[str, Any]]


@dataclass(frozen=True)
class SnapshotReply:
    request: int
    jpeg: bytes | None
    info: str  # the frame index, or why there is no picture


@dataclass(frozen=True)
class EventSnapshot:
    """The picture of an event (service/events.py), to be stored with it."""

    stream_id: str
    event_id: str
    jpeg: bytes


@dataclass(frozen=True)
class NuisanceReply:
    request: int
    picture: NuisancePicture | None
    info: str  # why there is no map


Report = Published | Stats | SnapshotReply | EventSnapshot | NuisanceReply


@dataclass
class StreamHandle:
    """The API's view of one stream: definition, last known state and counters."""

    spec: StreamSpec
    parsed: ParsedUrl | None
    config: TrackerConfig
    state: State = State.STARTING
    detail: str = ""
    stats: dict[str, Any] = field(default_factory=zero_counters)
    latency_ms: float = 0.0
    host: HostProcess | None = None
    # Counters carried over from earlier child processes (after a restart).
    base: dict[str, int] = field(default_factory=dict)

    @property
    def id(self) -> str:
        return self.spec.id

    def counters(self) -> dict[str, Any]:
        c = dict(self.stats)
        for k, v in self.base.items():
            c[k] = c.get(k, 0) + v
        c["latency_ms"] = round(self.latency_ms, 3)
        return c

    def record_latency(self, ms: float) -> None:
        self.latency_ms = running_mean(self.latency_ms, ms, first=self.latency_ms == 0.0)

    def healthy(self) -> bool:
        if self.state in (State.STOPPED, State.FAILED):
            return True
        return self.host is not None and self.host.alive()


class HostProcess:
    """One child process and the thread that reads its pipe."""

    def __init__(self, index: int, pool: WorkerPool) -> None:
        self.index = index
        self.pool = pool
        parent, child = _CTX.Pipe()
        self.conn: Connection = parent
        self.proc = _CTX.Process(
            target=host_main, args=(child,), name=f"flowsentry-worker-{index}", daemon=True
        )
        self.proc.start()
        child.close()
        self._send_lock = threading.Lock()
        self.streams: set[str] = set()
        self.closing = False
        self.reader = threading.Thread(target=self._read, name=f"pool-read-{index}", daemon=True)
        self.reader.start()

    def alive(self) -> bool:
        return self.proc.is_alive()

    def send(self, cmd: Command) -> None:
        try:
            with self._send_lock:
                self.conn.send(cmd)
        except (OSError, ValueError):  # child gone: the reader thread restarts it
            pass

    def _read(self) -> None:
        while True:
            try:
                item = self.conn.recv()
            except (EOFError, OSError):
                break
            try:
                self.pool._on_child(self, item)
            except Exception:
                log.exception("worker process %d: bad message", self.index)
        if not self.closing:  # at shutdown the pool joins the process itself
            self.proc.join(2.0)
            self.pool._on_death(self)


class WorkerPool:
    """Starts streams in child processes and relays their messages to ``deliver``
    (thread-safe; the manager hands them to the event loop)."""

    def __init__(
        self,
        processes: int,
        timing: WorkerTiming,
        deliver: Callable[[str, WorkerMessage], None],
        keep_snapshot: Callable[[str, str, bytes], None] | None = None,
        lost: Callable[[str], None] | None = None,
    ) -> None:
        """``keep_snapshot(stream_id, event_id, jpeg)``: an event's picture; ``lost(stream_id)``:
        the stream's process died (its worker could not end its events). Both are called
        from the reader threads, like ``deliver``."""
        self.n = max(1, processes or (os.cpu_count() or 1))
        self.timing = timing
        self.deliver = deliver
        self.keep_snapshot = keep_snapshot
        self.lost = lost
        self.hosts: list[HostProcess] = []
        self.handles: dict[str, StreamHandle] = {}
        self._lock = threading.Lock()
        self._requests: dict[int, tuple[asyncio.AbstractEventLoop, asyncio.Future[Any]]] = {}
        self._next_request = 0
        self._closing = False
        self._restart_delay = [0.5] * self.n

    def start(self) -> None:
        """Nothing to do yet: processes start with the streams that need them."""

    def shutdown(self, timeout_s: float = 2.0) -> None:
        self._closing = True
        for h in self.hosts:
            h.closing = True
            h.send(Exit())
        deadline = time.monotonic() + timeout_s
        for h in self.hosts:
            h.proc.join(max(0.0, deadline - time.monotonic()))
        for h in self.hosts:
            if h.proc.is_alive():
                h.proc.kill()
                h.proc.join(1.0)
            h.conn.close()

    # --- operations (called on the event loop) ---------------------------------------

    def launch(self, handle: StreamHandle) -> None:
        self.handles[handle.id] = handle
        if handle.state is State.FAILED or handle.parsed is None:
            return
        self._start_on(self._pick_host(), handle)

    def _pick_host(self) -> HostProcess:
        """An idle process, else a new one while fewer than ``n`` run, else the least
        loaded: one camera costs one worker process, not one per CPU."""
        idle = [h for h in self.hosts if not h.streams]
        if idle:
            return idle[0]
        if len(self.hosts) < self.n:
            self.hosts.append(HostProcess(len(self.hosts), self))
            return self.hosts[-1]
        return min(self.hosts, key=lambda h: len(h.streams))

    def _start_on(self, host: HostProcess, handle: StreamHandle) -> None:
        handle.host = host
        host.streams.add(handle.id)
        assert handle.parsed is not None  # launch() starts only streams with a checked URL
        host.send(Start(handle.spec, handle.parsed, handle.config, self.timing))

    def stop(self, handle: StreamHandle) -> None:
        self.handles.pop(handle.id, None)
        if handle.host is not None:
            handle.host.streams.discard(handle.id)
            handle.host.send(Stop(handle.id))

    def set_tracker(
        self, handle: StreamHandle, overrides: dict[str, Any], config: TrackerConfig
    ) -> None:
        handle.spec = replace(handle.spec, tracker=overrides)
        handle.config = config
        if handle.host is not None:
            handle.host.send(SetConfig(handle.id, config))

    def set_zones(
        self, handle: StreamHandle, zones: list[dict[str, Any]], lines: list[dict[str, Any]]
    ) -> None:
        handle.spec = replace(handle.spec, zones=zones, lines=lines)
        if handle.host is not None:
            handle.host.send(SetZones(handle.id, zones, lines))

    def reset_counts(self, handle: StreamHandle) -> None:
        if handle.host is not None:
            handle.host.send(ResetCounts(handle.id))

    def set_points(self, stream_id: str, on: bool) -> None:
        h = self.handles.get(stream_id)
        if h is not None and h.host is not None:
            h.host.send(SetPoints(stream_id, on))

    async def snapshot(
        self, handle: StreamHandle, overlay: bool, quality: int, timeout_s: float = 3.0
    ) -> tuple[bytes | None, str]:
        """The latest frame as JPEG (``None`` and the reason if there is none)."""
        out: tuple[bytes | None, str] = await self._ask(
            handle, lambda req: SnapshotRequest(handle.id, overlay, quality, req), timeout_s
        )
        return out

    async def nuisance(
        self, handle: StreamHandle, timeout_s: float = 3.0
    ) -> tuple[NuisancePicture | None, str]:
        """The stream's nuisance map so far (``None`` and the reason if there is none)."""
        out: tuple[NuisancePicture | None, str] = await self._ask(
            handle, lambda req: NuisanceRequest(handle.id, req), timeout_s
        )
        return out

    async def _ask(
        self, handle: StreamHandle, command: Callable[[int], Command], timeout_s: float
    ) -> Any:
        """Send ``command(request number)`` to the stream's worker process and wait for
        the answer (``(None, reason)`` when the stream is not running or it is late)."""
        if handle.host is None:
            return None, "the stream is not running"
        loop = asyncio.get_running_loop()
        fut: asyncio.Future[Any] = loop.create_future()
        with self._lock:
            self._next_request += 1
            req = self._next_request
            self._requests[req] = (loop, fut)
        handle.host.send(command(req))
        try:
            return await asyncio.wait_for(fut, timeout_s)
        except TimeoutError:
            return None, "the worker did not answer in time"
        finally:
            with self._lock:
                self._requests.pop(req, None)

    # --- from the reader threads -----------------------------------------------------

    def _on_child(self, host: HostProcess, report: Report) -> None:
        match report:
            case Published(sid, msg):
                h = self.handles.get(sid)
                if h is None or h.host is not host:
                    return
                if msg["type"] == "status":
                    h.state, h.detail = State(msg["state"]), msg["detail"]
                self.deliver(sid, msg)
            case Stats(counters):
                for sid, c in counters.items():
                    h = self.handles.get(sid)
                    if h is not None and h.host is host:
                        h.stats = c
            case SnapshotReply(req, jpeg, info):
                self._answer(req, (jpeg, info))
            case NuisanceReply(req, picture, info):
                self._answer(req, (picture, info))
            case EventSnapshot(sid, event_id, jpeg):
                h = self.handles.get(sid)
                if self.keep_snapshot is not None and h is not None and h.host is host:
                    self.keep_snapshot(sid, event_id, jpeg)

    def _answer(self, req: int, value: Any) -> None:
        with self._lock:
            waiting = self._requests.get(req)
        if waiting is not None:
            loop, fut = waiting
            with contextlib.suppress(RuntimeError):
                loop.call_soon_threadsafe(_resolve, fut, value)

    def _on_death(self, host: HostProcess) -> None:
        """A child died (crash, OOM kill): its streams go to reconnecting and the child is
        restarted with them, with a growing delay if it keeps dying."""
        if self._closing:
            return
        code = host.proc.exitcode
        delay = self._restart_delay[host.index]
        self._restart_delay[host.index] = min(delay * 2, 30.0)
        log.error(
            "worker process %d exited (code %s); restarting in %.1f s", host.index, code, delay
        )
        orphans = [h for h in self.handles.values() if h.host is host]
        for h in orphans:
            h.host = None
            h.base = {k: h.base.get(k, 0) + int(h.stats.get(k, 0)) for k in CUMULATIVE}
            h.stats = zero_counters()
            h.state, h.detail = (
                State.RECONNECTING,
                f"worker process exited (code {code}); restarting",
            )
            self.deliver(h.id, status_message(h.state, h.detail))
            if self.lost is not None:
                self.lost(h.id)
        time.sleep(delay)
        if self._closing:
            return
        new = HostProcess(host.index, self)
        self.hosts[host.index] = new
        for h in orphans:
            if h.id in self.handles:
                self._start_on(new, h)
        threading.Timer(60.0, self._reset_delay, args=(host.index, new)).start()

    def _reset_delay(self, index: int, host: HostProcess) -> None:
        if host.alive():
            self._restart_delay[index] = 0.5


def _resolve(fut: asyncio.Future[Any], value: Any) -> None:
    if not fut.done():
        fut.set_result(value)


# --- the child process ---------------------------------------------------------------


def host_main(conn: Connection) -> None:
    """Entry point of a worker process: runs streams until told to exit or until the
    parent goes away (the pipe closes)."""
    # Ctrl+C, systemd and `timeout` signal the whole process group: shutting down is the
    # parent's job (it sends Exit); if the parent dies, the pipe closes and we exit too.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    configure_worker_process()
    cv2.setNumThreads(1)  # parallelism comes from the streams, not from OpenCV's pool
    _Host(conn).run()


class _Host:
    """The worker process's side: its streams' workers, the commands from the parent."""

    def __init__(self, conn: Connection) -> None:
        self.conn = conn
        self._send_lock = threading.Lock()
        self.workers: dict[str, Worker] = {}
        self.points: dict[str, bool] = {}
        self.done = threading.Event()
        self.snapshots: SnapshotEncoder | None = None

    def send(self, report: Report) -> None:
        try:
            with self._send_lock:
                self.conn.send(report)
        except (OSError, ValueError):
            self.done.set()

    def run(self) -> None:
        threading.Thread(target=self._stats_loop, name="stats", daemon=True).start()
        while not self.done.is_set():
            try:
                cmd: Command = self.conn.recv()
            except (EOFError, OSError):
                break
            match cmd:
                case Start():
                    self._start(cmd)
                case Stop(sid):
                    self.points.pop(sid, None)
                    if (w := self.workers.pop(sid, None)) is not None:
                        w.request_stop()  # its daemon threads end when their call does
                case SetConfig(sid, config):
                    if sid in self.workers:
                        self.workers[sid].set_tracker(config)
                case SetZones(sid, zones, lines):
                    if sid in self.workers:
                        self.workers[sid].set_zones(zones, lines)
                case ResetCounts(sid):
                    if sid in self.workers:
                        self.workers[sid].reset_counts()
                case SetPoints(sid, on):
                    self.points[sid] = on
                case SnapshotRequest():
                    self._snapshot(cmd)
                case NuisanceRequest(sid, req):
                    w = self.workers.get(sid)
                    picture = None if w is None else w.nuisance()
                    self.send(NuisanceReply(req, picture, "the stream is not running"))
                case Exit():
                    break
        self._stop_all()

    def _stats_loop(self) -> None:
        while not self.done.wait(STATS_PERIOD_S):
            self.send(Stats({sid: w.counters() for sid, w in list(self.workers.items())}))

    def _start(self, cmd: Start) -> None:
        sid = cmd.spec.id

        def publish(msg: WorkerMessage) -> None:
            if msg["type"] == "status" and (w := self.workers.get(sid)) is not None:
                self.send(Stats({sid: w.counters()}))  # counters as of the change
            self.send(Published(sid, msg))

        w = Worker(
            cmd.spec,
            cmd.parsed,
            cmd.config,
            cmd.timing,
            publish=publish,
            wants_points=lambda: self.points.get(sid, False),
            snapshots=self._snapshot_encoder(cmd.timing.snapshot_quality),
        )
        self.workers[sid] = w
        w.start()

    def _snapshot_encoder(self, quality: int) -> SnapshotEncoder:
        """The process's one encoder of event snapshots, started with its first stream."""
        if self.snapshots is None:
            self.snapshots = SnapshotEncoder(
                lambda sid, event_id, jpeg: self.send(EventSnapshot(sid, event_id, jpeg)), quality
            )
        return self.snapshots

    def _snapshot(self, cmd: SnapshotRequest) -> None:
        w = self.workers.get(cmd.stream_id)
        if w is None:
            self.send(SnapshotReply(cmd.request, None, "the stream is not running"))
            return

        def answer() -> None:  # encoding takes a few ms: off the command loop
            jpeg, info = _encode(w, cmd.overlay, cmd.quality)
            self.send(SnapshotReply(cmd.request, jpeg, info))

        threading.Thread(target=answer, daemon=True).start()

    def _stop_all(self) -> None:
        self.done.set()
        for w in self.workers.values():
            w.request_stop()
        # Brief: a thread inside a blocking read holds nothing worth waiting for (daemons).
        deadline = time.monotonic() + 0.5
        for w in self.workers.values():
            w.join(max(0.0, deadline - time.monotonic()))
        if self.snapshots is not None:
            self.snapshots.close()


def _encode(w: Worker, overlay: bool, quality: int) -> tuple[bytes | None, str]:
    """The worker's latest frame as JPEG, with the boxes drawn when ``overlay``."""
    latest = w.latest()
    if latest is None:
        return None, "no frame received yet"
    result, frame = latest
    colour = frame.bgr()  # full size; decoded to colour only here, at the snapshot's rate
    image = draw_result(colour, result) if overlay else colour
    data = jpeg(image, quality)
    return (data, str(frame.index)) if data is not None else (None, "JPEG encoding failed")
