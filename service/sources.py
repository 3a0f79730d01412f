"""Frame sources: one class per kind of URL, all behind :class:`Source` (:func:`make_source`
picks one).

Network and file sources are decoded by PyAV by default (:mod:`service.av_source`); the
OpenCV capture classes here serve V4L2 devices and the ``capture = "opencv"`` setting.
A source is opened, read frame by frame and closed, from one worker thread. Every open and
read has a deadline: OpenCV's FFmpeg backend takes ``CAP_PROP_OPEN_TIMEOUT_MSEC`` and
``CAP_PROP_READ_TIMEOUT_MSEC`` at construction (without them a hung RTSP server blocks
``read()`` for about 30 s); PyAV takes FFmpeg's own timeouts. Files and synthetic scenes
say their frame rate (``pace_fps``); the worker paces them with :class:`Pacer`. Live
sources have ``pace_fps = None``.
"""

from __future__ import annotations

import math
import os
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager

import cv2
import numpy as np
import numpy.typing as npt

from tracker import Scene, demo_scene

from .frames import Frame, Source, SourceError
from .model import Decoding
from .urls import ParsedUrl


class Pacer:
    """Sleeps until each frame's due time at ``fps``; after a stall it resynchronises
    instead of bursting to catch up. Waits on ``stop`` so a stop is never delayed."""

    def __init__(self, fps: float, stop: threading.Event) -> None:
        self.period = 1.0 / fps
        self.stop = stop
        self.next_t: float | None = None

    def wait(self) -> None:
        now = time.monotonic()
        if self.next_t is None or now - self.next_t > self.period:
            self.next_t = now
        elif self.next_t > now:
            self.stop.wait(self.next_t - now)
        self.next_t += self.period


# OpenCV reads RTSP options from this variable when a capture is opened; UDP is selected by
# setting it around the open (the default is TCP: OpenCV asks FFmpeg for "prefer_tcp" when
# the variable is unset). The variable is process-wide, hence the gate below.
_FFMPEG_OPTIONS = "OPENCV_FFMPEG_CAPTURE_OPTIONS"


class _OptionsGate:
    """RTSP opens with the default options run side by side (``shared``); an open that sets
    the variable runs alone (``exclusive``), so that no other open sees its options."""

    def __init__(self) -> None:
        self._cond = threading.Condition()
        self._shared = 0
        self._exclusive = False

    @contextmanager
    def shared(self) -> Iterator[None]:
        with self._cond:
            while self._exclusive:
                self._cond.wait()
            self._shared += 1
        try:
            yield
        finally:
            with self._cond:
                self._shared -= 1
                self._cond.notify_all()

    @contextmanager
    def exclusive(self) -> Iterator[None]:
        with self._cond:
            while self._exclusive or self._shared:
                self._cond.wait()
            self._exclusive = True
        try:
            yield
        finally:
            with self._cond:
                self._exclusive = False
                self._cond.notify_all()


_rtsp_gate = _OptionsGate()


class _OpenCvSource:
    """What the ``cv2.VideoCapture`` sources share: the capture, the frame count, closing."""

    cap: cv2.VideoCapture | None = None
    index = 0
    decoder = "opencv (full-size BGR)"

    def _frame(self, image: npt.NDArray[np.uint8]) -> Frame:
        frame = Frame(self.index, time.time(), image)
        self.index += 1
        return frame

    def close(self) -> None:
        if self.cap is not None:
            self.cap.release()
            self.cap = None


class CaptureSource(_OpenCvSource):
    """RTSP, HTTP MJPEG and V4L2 devices through ``cv2.VideoCapture``."""

    def __init__(
        self,
        parsed: ParsedUrl,
        open_timeout_s: float,
        read_timeout_s: float,
        rtsp_transport: str = "tcp",
    ) -> None:
        self.parsed = parsed
        self.open_timeout_ms = int(open_timeout_s * 1000)
        self.read_timeout_ms = int(read_timeout_s * 1000)
        self.rtsp_transport = rtsp_transport
        self.cap: cv2.VideoCapture | None = None
        self.index = 0
        self.pace_fps: float | None = None

    def open(self) -> None:
        self.close()
        timeouts = [
            cv2.CAP_PROP_OPEN_TIMEOUT_MSEC,
            self.open_timeout_ms,
            cv2.CAP_PROP_READ_TIMEOUT_MSEC,
            self.read_timeout_ms,
        ]
        if self.parsed.scheme == "device":
            assert self.parsed.path is not None
            if not self.parsed.path.exists():
                raise SourceError(f"device {self.parsed.path} does not exist")
            cap = cv2.VideoCapture(str(self.parsed.path), cv2.CAP_V4L2)
        elif self.parsed.scheme.startswith("rtsp") and self.rtsp_transport == "udp":
            with _rtsp_gate.exclusive():
                os.environ[_FFMPEG_OPTIONS] = "rtsp_transport;udp"
                try:
                    cap = cv2.VideoCapture(self.parsed.url, cv2.CAP_FFMPEG, timeouts)
                finally:
                    del os.environ[_FFMPEG_OPTIONS]
        elif self.parsed.scheme.startswith("rtsp"):
            with _rtsp_gate.shared():
                cap = cv2.VideoCapture(self.parsed.url, cv2.CAP_FFMPEG, timeouts)
        else:
            cap = cv2.VideoCapture(self.parsed.url, cv2.CAP_FFMPEG, timeouts)
        if not cap.isOpened():
            cap.release()
            raise SourceError("could not connect to the source (unreachable, refused or timed out)")
        self.cap = cap
        self.index = 0

    def read(self) -> Frame | None:
        if self.cap is None:
            raise SourceError("source is not open")
        ok, image = self.cap.read()
        if not ok or image is None:
            raise SourceError(f"no frame within {self.read_timeout_ms / 1000:g} s or stream ended")
        return self._frame(image)


class FileSource(_OpenCvSource):
    """A video file, looped when ``loop``; ``pace_fps`` is its frame rate (25 if the file
    does not say)."""

    def __init__(self, parsed: ParsedUrl, loop: bool) -> None:
        assert parsed.path is not None
        self.path = parsed.path
        self.loop = loop
        self.cap: cv2.VideoCapture | None = None
        self.index = 0
        self.pace_fps: float | None = 25.0

    def open(self) -> None:
        self.close()
        if not self.path.is_file():
            raise SourceError(f"file not found: {self.path.name}", fatal=True)
        cap = cv2.VideoCapture(str(self.path), cv2.CAP_FFMPEG)
        if not cap.isOpened():
            cap.release()
            raise SourceError(f"{self.path.name} is not a readable video file", fatal=True)
        ok, first = cap.read()
        if not ok:
            cap.release()
            raise SourceError(f"{self.path.name} has no decodable frame", fatal=True)
        cap.set(cv2.CAP_PROP_POS_FRAMES, 0)
        fps = float(cap.get(cv2.CAP_PROP_FPS))
        self.cap = cap
        self.index = 0
        self.pace_fps = fps if math.isfinite(fps) and 1 <= fps <= 240 else 25.0

    def read(self) -> Frame | None:
        if self.cap is None:
            raise SourceError("source is not open")
        ok, image = self.cap.read()
        if not ok and self.loop and self.index > 0:
            self.cap.set(cv2.CAP_PROP_POS_FRAMES, 0)
            self.index = 0
            ok, image = self.cap.read()
        if not ok:
            return None
        return self._frame(image)


class SyntheticSource:
    """The project's synthetic scene (``tracker.demo_scene``), rendered on the fly."""

    def __init__(self, parsed: ParsedUrl, loop: bool) -> None:
        p = dict(parsed.params)
        self.scene: Scene = demo_scene(
            width=p.get("width", 320), height=p.get("height", 240), frames=p.get("frames", 300)
        )
        self.pace_fps: float | None = float(p.get("fps", 25))
        self.decoder = "synthetic"
        self.loop = loop
        self.index = 0

    def open(self) -> None:
        self.index = 0

    def read(self) -> Frame | None:
        if self.index >= len(self.scene):
            if not self.loop:
                return None
            self.index = 0
        image = self.scene.frame(self.index)
        frame = Frame(self.index, time.time(), image)
        self.index += 1
        return frame

    def close(self) -> None:
        pass


def make_source(
    parsed: ParsedUrl,
    *,
    loop: bool,
    rtsp_transport: str,
    open_timeout_s: float,
    read_timeout_s: float,
    decoding: Decoding | None = None,
    size_for: Callable[[int, int], tuple[int, int]] | None = None,
) -> Source:
    """The source for ``parsed``. Network and file sources are decoded by PyAV, reduced to
    ``size_for(width, height)`` (:mod:`service.av_source`), unless ``decoding.capture`` is
    "opencv" or no ``size_for`` is given; V4L2 devices always use OpenCV's capture (PyAV's
    gain is in skipping the BGR conversion of compressed streams; a device's frames arrive
    raw, and OpenCV's V4L2 backend sets the device up)."""
    if parsed.scheme == "synthetic":
        return SyntheticSource(parsed, loop)
    decoding = decoding or Decoding()
    if decoding.capture == "pyav" and size_for is not None and parsed.scheme != "device":
        from .av_source import AvSource  # PyAV loads FFmpeg's libraries: only when used

        return AvSource(
            parsed,
            loop=loop,
            rtsp_transport=rtsp_transport,
            open_timeout_s=open_timeout_s,
            read_timeout_s=read_timeout_s,
            size_for=size_for,
            decoding=decoding,
        )
    if parsed.scheme == "file":
        return FileSource(parsed, loop)
    return CaptureSource(parsed, open_timeout_s, read_timeout_s, rtsp_transport)
