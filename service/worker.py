"""One stream: source -> tracker -> messages, with its state machine.

Two threads per stream. The *reader* opens the source, reads frames into a one-frame slot
and handles reconnection (capped exponential backoff with jitter). The *processor* takes the
newest frame from the slot, runs ``Tracker.step`` and hands messages to ``publish`` (which
must be thread-safe). A frame that arrives while the processor is busy replaces the one
waiting in the slot and is counted as dropped: nothing is queued without bound.

States: ``starting`` -> ``running`` <-> ``reconnecting``; ``stopped`` at the end of a
non-looping file, ``failed`` when retrying cannot help (file missing, not a video).
"""

from __future__ import annotations

import contextlib
import logging
import queue
import random
import threading
import time
from collections import deque
from collections.abc import Callable
from dataclasses import replace
from typing import Any, cast

import cv2
import numpy as np
import numpy.typing as npt

from tracker import (
    FrameResult,
    NuisancePicture,
    Track,
    Tracker,
    TrackerConfig,
    boxes,
    processing_factor,
    reduced_size,
)

from .events import Events, SnapshotDue
from .frames import Frame, Source, SourceError
from .messages import (
    FrameMessage,
    FrameTrack,
    PointsRecord,
    TrackAnalytics,
    WorkerMessage,
    status_message,
)
from .model import State, StreamSpec, WorkerTiming, running_mean
from .sources import Pacer, make_source
from .urls import ParsedUrl, redact, redact_text
from .zones import Analytics

log = logging.getLogger("flowsentry.worker")
NUISANCE_EVERY = 25  # frames between two copies of the tracker's nuisance map


class Backoff:
    """Reconnect delays: ``initial_s``, doubling after each failure up to ``max_s``, each
    drawn within +-``jitter`` of that (so that cameras that fail together do not retry
    together) and never above ``max_s``; :meth:`reset` after a success."""

    def __init__(
        self,
        initial_s: float,
        max_s: float,
        jitter: float = 0.2,
        uniform: Callable[[float, float], float] = random.uniform,
    ) -> None:
        self.initial_s, self.max_s, self.jitter = initial_s, max_s, jitter
        self._uniform = uniform
        self.base_s = initial_s

    def next_delay(self) -> float:
        delay = min(self.base_s * self._uniform(1.0 - self.jitter, 1.0 + self.jitter), self.max_s)
        self.base_s = min(self.base_s * 2.0, self.max_s)
        return delay

    def reset(self) -> None:
        self.base_s = self.initial_s


class Rate:
    """Events per second over the last ``span_s`` seconds."""

    def __init__(self, span_s: float = 2.0) -> None:
        self.span_s = span_s
        self.times: deque[float] = deque()

    def tick(self, now: float) -> None:
        self.times.append(now)
        while self.times and now - self.times[0] > self.span_s:
            self.times.popleft()

    def value(self, now: float) -> float:
        while self.times and now - self.times[0] > self.span_s:
            self.times.popleft()
        if len(self.times) < 2:
            return 0.0
        return (len(self.times) - 1) / max(now - self.times[0], 1e-6)


def _tracker_input(
    frame: Frame, config: TrackerConfig
) -> tuple[np.ndarray, tuple[int, int] | None]:
    """``Tracker.step``'s arguments for ``frame``: a frame the decoder reduced comes with its
    full size; one reduced under a configuration just replaced is reduced again to this
    one's processing size."""
    if frame.full_size is None:
        return frame.image, None
    want = reduced_size(*frame.full_size, config)
    image = frame.image
    if (image.shape[1], image.shape[0]) != want:
        image = cv2.resize(image, want, interpolation=cv2.INTER_AREA)
    return image, frame.full_size


def _frame_track(t: Track, analytics: TrackAnalytics | None) -> FrameTrack:
    """A track as the frame message shows it: with its zones' and lines' analytics."""
    if analytics is None:
        return cast(FrameTrack, t.as_dict())  # the analytics' keys are optional
    return {**t.as_dict(), **analytics}


def _points_json(r: FrameResult) -> PointsRecord:
    p = r.points
    return {
        "xy": np.round(p.xy, 1).tolist(),
        "moving": p.moving.tolist(),
        "estimator": p.estimator.tolist(),
        "track_id": p.track_id.tolist(),
    }


class Worker:
    """Runs one stream until :meth:`request_stop`, inside a worker process
    (:mod:`service.pool`); its accessors may be called from any thread."""

    def __init__(
        self,
        spec: StreamSpec,
        parsed: ParsedUrl,
        config: TrackerConfig,
        timing: WorkerTiming,
        publish: Callable[[WorkerMessage], None],
        wants_points: Callable[[], bool] = lambda: False,
        snapshots: SnapshotEncoder | None = None,
    ) -> None:
        self.spec = spec
        self.parsed = parsed
        self.timing = timing
        self._publish = publish
        self._wants_points = wants_points
        self._config = config
        self._pending_config: TrackerConfig | None = None
        self._stop = threading.Event()
        self._cond = threading.Condition()
        self._slot: Frame | None = None
        self._lock = threading.Lock()
        self.state = State.STARTING
        self.detail = ""
        self._latest: tuple[FrameResult, Frame] | None = None
        self._nuisance = NuisancePicture.empty()  # the tracker's map, every NUISANCE_EVERY
        self._seq = 0
        self._analytics = Analytics.of(spec.zones, spec.lines, spec.line_counts)
        self._events = Events(spec.id, timing.event_min_frames)
        self._snapshots = snapshots  # shared by the process's streams (None: no snapshots)
        # Counters (written by the worker threads, read by the API).
        self.frames_in = 0
        self.frames_processed = 0
        self.frames_dropped = 0
        self.errors = 0
        self.reconnects = 0
        self.decode_ms = 0.0
        self.track_ms = 0.0
        self.n_tracks = 0
        self.suppressed = 0  # Tracker.suppressed, summed over the trackers of this worker
        self._suppressed_before = 0  # ... over the earlier ones
        self.last_frame_t: float | None = None
        self.decoder = ""  # what decodes the source (set at each open)
        self._last_frame_mono = time.monotonic()
        self._fps_in = Rate()
        self._fps_out = Rate()
        self._threads: list[threading.Thread] = []
        self._reader_done = threading.Event()
        self._end_state: tuple[State, str] | None = None

    # --- lifecycle -------------------------------------------------------------------

    def start(self) -> None:
        for target, role in ((self._read_loop, "read"), (self._process_loop, "track")):
            th = threading.Thread(target=target, name=f"{role}-{self.spec.id[:8]}", daemon=True)
            self._threads.append(th)
            th.start()

    def request_stop(self) -> None:
        self._stop.set()
        with self._cond:
            self._cond.notify_all()

    def join(self, timeout_s: float) -> bool:
        """Wait up to ``timeout_s`` for both threads; False if one is still inside a
        blocking call (it exits by itself when the call returns: the threads are daemons)."""
        deadline = time.monotonic() + timeout_s
        for th in self._threads:
            th.join(max(0.0, deadline - time.monotonic()))
        return not any(th.is_alive() for th in self._threads)

    # --- accessors for the host process (any thread) ----------------------------------

    def set_tracker(self, config: TrackerConfig) -> None:
        """Applied by the processor before its next frame (the tracker restarts: ids and
        windows do not carry over to a new configuration)."""
        with self._lock:
            self._config = config
            self._pending_config = config

    def set_zones(self, zones: list[dict[str, Any]], lines: list[dict[str, Any]]) -> None:
        """New zones and lines from the next frame; a line that keeps its name keeps its
        counts."""
        new = Analytics.of(zones, lines)
        new.carry_counts(self._analytics)
        self._analytics = new  # one assignment: the processor reads it once per frame

    def reset_counts(self) -> None:
        self._analytics.reset_counts()

    def latest(self) -> tuple[FrameResult, Frame] | None:
        with self._lock:
            return self._latest

    def nuisance(self) -> NuisancePicture:
        """The tracker's nuisance map as of the last few frames (:mod:`tracker.nuisance`)."""
        with self._lock:
            return self._nuisance

    def fps(self) -> tuple[float, float]:
        now = time.monotonic()
        with self._lock:
            return self._fps_in.value(now), self._fps_out.value(now)

    def counters(self) -> dict[str, Any]:
        """The keys of :func:`service.model.zero_counters`."""
        fps_in, fps_out = self.fps()
        return {
            "frames_in": self.frames_in,
            "frames_processed": self.frames_processed,
            "frames_dropped": self.frames_dropped,
            "errors": self.errors,
            "reconnects": self.reconnects,
            "suppressed": self.suppressed,
            "fps_in": round(fps_in, 2),
            "fps_out": round(fps_out, 2),
            "decode_ms": round(self.decode_ms, 3),
            "track_ms": round(self.track_ms, 3),
            "tracks": self.n_tracks,
            "last_frame_at": self.last_frame_t,
            "decoder": self.decoder,
            "lines": {name: dict(c) for name, c in self._analytics.counts.items()},
        }

    # --- internals -------------------------------------------------------------------

    def _set_state(self, state: State, detail: str = "") -> None:
        with self._lock:
            detail = redact_text(detail)  # a source's error text may quote its URL
            if self.state is state and self.detail == detail:
                return
            self.state, self.detail = state, detail
        log.info("stream %s (%s): %s %s", self.spec.id, redact(self.spec.url), state, detail)
        self._publish(status_message(state, detail))

    def _source(self) -> Source:
        return make_source(
            self.parsed,
            loop=self.spec.loop,
            rtsp_transport=self.spec.rtsp_transport,
            open_timeout_s=self.timing.open_timeout_s,
            read_timeout_s=self.timing.read_timeout_s,
            decoding=self.timing.decoding,
            size_for=self._processing_size,
        )

    def _processing_size(self, width: int, height: int) -> tuple[int, int]:
        """The size the decoder reduces a frame to: the tracker's, under the configuration
        in force (the reader thread asks for every frame)."""
        with self._lock:
            config = self._config
        return reduced_size(width, height, config)

    def _read_loop(self) -> None:
        try:
            self._read_until_done()
        finally:
            self._reader_done.set()
            with self._cond:
                self._cond.notify_all()

    def _read_until_done(self) -> None:
        backoff = Backoff(self.timing.reconnect_initial_s, self.timing.reconnect_max_s)
        source = self._source()
        while not self._stop.is_set():
            reason = ""
            try:
                source.open()
                self.decoder = source.decoder
                if self._stop.is_set():
                    break
                paced = source.pace_fps is not None and self.spec.realtime
                pacer = Pacer(source.pace_fps or 25.0, self._stop)
                while not self._stop.is_set():
                    t0 = time.perf_counter()
                    frame = source.read()
                    decode_ms = (time.perf_counter() - t0) * 1000.0
                    if frame is None:
                        # Announced by the processor once it has tracked the last frame.
                        self._end_state = (State.STOPPED, "end of file")
                        return
                    if paced:
                        pacer.wait()
                        frame = replace(frame, t=time.time())
                    elif source.pace_fps is not None:
                        self._wait_slot_free()  # not real time: lose nothing
                    self._deliver(frame, decode_ms)
                    backoff.reset()
            except SourceError as e:
                if e.fatal:
                    self._set_state(State.FAILED, str(e))
                    return
                reason = str(e)
            except Exception as e:  # a broken source must not kill the worker
                log.exception("stream %s: source error", self.spec.id)
                reason = f"source error: {type(e).__name__}: {e}"
            finally:
                source.close()
            if self._stop.is_set():
                break
            self.reconnects += 1
            delay = backoff.next_delay()
            self._set_state(State.RECONNECTING, f"{reason}; retrying in {delay:.1f} s")
            self._stop.wait(delay)

    def _wait_slot_free(self) -> None:
        with self._cond:
            while self._slot is not None and not self._stop.is_set():
                self._cond.wait(0.25)

    def _deliver(self, frame: Frame, decode_ms: float) -> None:
        now = time.monotonic()
        self._last_frame_mono = now
        self.frames_in += 1
        self.decode_ms = running_mean(self.decode_ms, decode_ms, first=self.frames_in == 1)
        with self._lock:
            self._fps_in.tick(now)
        if self.state is not State.RUNNING:
            self._set_state(State.RUNNING)
        with self._cond:
            if self._slot is not None:
                self.frames_dropped += 1
            self._slot = frame
            self._cond.notify()

    def _process_loop(self) -> None:
        try:
            self._track_until_done()
        finally:
            self._end_events(time.time())

    def _end_events(self, t: float) -> None:
        self._analytics.forget_tracks()  # the tracker restarts or the stream ends
        for msg in self._events.end_all(t):
            self._publish(msg)
        self._encode(self._events.snapshots_due(t))

    def _encode(self, due: list[SnapshotDue]) -> None:
        if self._snapshots is not None:
            for d in due:
                self._snapshots.offer(self.spec.id, d)

    def _track_until_done(self) -> None:
        tracker = Tracker(self._config)
        stall_s = self.timing.read_timeout_s + 1.0
        while not self._stop.is_set():
            with self._cond:
                if self._slot is None:
                    self._cond.wait(0.25)
                frame, self._slot = self._slot, None
                self._cond.notify_all()
            if self._stop.is_set():
                break
            if frame is None:
                if self._reader_done.is_set():
                    # The source finished (end of file, failure): nothing more to track.
                    self._end_events(time.time())  # the objects end before the stream
                    if self._end_state is not None:
                        self._set_state(*self._end_state)
                    break
                idle = time.monotonic() - self._last_frame_mono
                if self.state is State.RUNNING and idle > stall_s:
                    self._set_state(State.RECONNECTING, f"stalled: no frame for {idle:.1f} s")
                continue
            with self._lock:
                pending, self._pending_config = self._pending_config, None
            if pending is not None:
                tracker = Tracker(pending)
                self._suppressed_before = self.suppressed
                self._end_events(frame.t)  # new ids from here: the objects start again
            t0 = time.perf_counter()
            try:
                result = tracker.step(*_tracker_input(frame, tracker.config))
            except Exception:
                self.errors += 1
                log.exception("stream %s: tracker failed on frame %d", self.spec.id, frame.index)
                tracker = Tracker(self._config)
                self._suppressed_before = self.suppressed
                self._end_events(frame.t)
                continue
            track_ms = (time.perf_counter() - t0) * 1000.0
            self.track_ms = running_mean(self.track_ms, track_ms, first=self.frames_processed == 0)
            self.frames_processed += 1
            self.n_tracks = len(result.tracks)
            self.suppressed = self._suppressed_before + tracker.suppressed
            self.last_frame_t = frame.t
            picture = tracker.nuisance() if self.frames_processed % NUISANCE_EVERY == 1 else None
            with self._lock:
                self._latest = (result, frame)
                self._fps_out.tick(time.monotonic())
                if picture is not None:
                    self._nuisance = picture
            # The tracker's frame-edge rule, in the pixels of the frame it answers in.
            edge_px = boxes.EDGE_PX * processing_factor(result.width, result.height, tracker.config)
            self._emit(frame, result, edge_px)

    def _emit(self, frame: Frame, result: FrameResult, edge_px: float) -> None:
        analytics = self._analytics
        tracks = analytics.visible(result.tracks, result.width, result.height)
        per_track: dict[int, TrackAnalytics] = {}
        if analytics.active:
            per_track, where = analytics.update(tracks, result.width, result.height, frame.t)
        events = self._events.step(
            tracks,
            per_track,
            frame.t,
            result.width,
            result.height,
            None if self._snapshots is None else lambda: frame.bgr(self.timing.snapshot_max_px),
            edge_px,
        )
        for event in events:
            self._publish(event)
        self._encode(self._events.snapshots_due(frame.t))
        gm = result.global_motion
        msg: FrameMessage = {
            "type": "frame",
            "stream_id": self.spec.id,
            "seq": self._seq,
            "frame_index": frame.index,
            "ts": frame.t,
            "width": result.width,
            "height": result.height,
            "tracks": [_frame_track(t, per_track.get(t.id)) for t in tracks],
            "global_motion": {
                "dx": round(gm.dx, 3),
                "dy": round(gm.dy, 3),
                "rotation_deg": round(gm.rotation_deg, 4),
                "scale": round(gm.scale, 5),
                "valid": gm.valid,
            },
            "flags": list(result.flags),
            "latency_ms": None,
        }
        if analytics.active:
            msg["zones"], msg["lines"] = where["zones"], where["lines"]
        if self._wants_points():
            msg["points"] = _points_json(result)
        self._seq += 1
        self._publish(msg)


class SnapshotEncoder:
    """Encodes the event snapshots of a worker process's streams on one thread of its own
    (a JPEG takes milliseconds to tens of ms on a Pi: not on a tracking thread) and hands
    them to ``keep(stream_id, event_id, jpeg)``. A bounded queue: a picture offered while
    ``QUEUE`` wait is skipped and counted in :attr:`skipped` (with at most 3 kept per
    stream, service/events.py, that bounds the pictures in memory)."""

    QUEUE = 8

    def __init__(self, keep: Callable[[str, str, bytes], None], quality: int) -> None:
        self.keep, self.quality = keep, quality
        self.skipped = 0
        self._queue: queue.Queue[tuple[str, SnapshotDue] | None] = queue.Queue(self.QUEUE)
        self._thread = threading.Thread(target=self._run, name="snapshots", daemon=True)
        self._thread.start()

    def offer(self, stream_id: str, due: SnapshotDue) -> None:
        try:
            self._queue.put_nowait((stream_id, due))
        except queue.Full:
            self.skipped += 1

    def close(self) -> None:
        """Encode what waits, then stop (the thread is a daemon: never waited for)."""
        with contextlib.suppress(queue.Full):  # stuck in an encoding: ends with the process
            self._queue.put(None, timeout=1.0)

    def _run(self) -> None:
        while (item := self._queue.get()) is not None:
            stream_id, due = item
            try:
                jpeg = encode_snapshot(due, self.quality)
            except Exception:  # a bad picture must not end the snapshots
                log.exception("event %s: snapshot not encoded", due.event_id)
                continue
            self.keep(stream_id, due.event_id, jpeg)


def encode_snapshot(due: SnapshotDue, quality: int) -> bytes:
    """The event's picture (BGR) with its box drawn, as JPEG."""
    image = np.array(due.picture, np.uint8)  # a copy: the picture may be shared
    h, w = image.shape[:2]
    fx, fy = w / due.width, h / due.height
    x1, y1, x2, y2 = due.box
    corners = (round(x1 * fx), round(y1 * fy)), (round(x2 * fx), round(y2 * fy))
    cv2.rectangle(image, *corners, (0, 200, 0), max(2, round(max(w, h) / 400)))
    data = jpeg(image, quality)
    if data is None:
        raise ValueError("JPEG encoding failed")
    return data


def jpeg(image: npt.NDArray[np.uint8], quality: int) -> bytes | None:
    """``image`` (BGR) as JPEG at ``quality`` (None: the encoder failed); the one JPEG
    encoding of the service (event snapshots and the API's snapshot and preview)."""
    ok, buf = cv2.imencode(".jpg", image, [cv2.IMWRITE_JPEG_QUALITY, quality])
    return bytes(buf) if ok else None
