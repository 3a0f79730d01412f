"""Network and file sources decoded with PyAV (FFmpeg's libraries, bundled in its wheels).

OpenCV's capture converts every decoded frame to a full-size BGR image, which the tracker
then turns to gray and reduces to ~384 px: at 1080p most of the per-frame cost
(``benchmarks/decode.py``). Here the decoder's YUV output is reduced and converted to luma
at the processing size in one swscale call (area averaging, like the tracker's own
reduction), and colour is made only when a snapshot or the preview asks for it
(:meth:`service.frames.Frame.bgr`, from the last frame, at their own rate).

Deadlines: FFmpeg's open and read timeouts (``av.open(timeout=(open, read))``), so a hung
server cannot block a read. RTSP over TCP or UDP is an option of the open
(``rtsp_transport``), per stream. A hardware decoder (Raspberry Pi 4: ``h264_v4l2m2m``) is
used when asked for and it opens and decodes; otherwise the software decoder, and the
choice is in :attr:`AvSource.decoder` (the stream's ``decoder`` counter).
"""

from __future__ import annotations

import contextlib
import logging
import math
import time
from collections import deque
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import av
import av.error
import numpy as np
from av.video.reformatter import VideoReformatter

from tracker import TrackerConfig, reduced_size

from .frames import Frame, SourceError
from .model import Decoding
from .urls import ParsedUrl

log = logging.getLogger("flowsentry.sources")

SOFTWARE = "software"
# ``fast`` decoding: no deblocking filter, and the H.264 decoder's non-conforming shortcuts.
# A deblocked picture matters to a viewer, hardly to a tracker that averages 5x5 blocks
# away; docs/service.md ("Decoding") has the measured cost and accuracy of both.
FAST_OPTIONS = {"skip_loop_filter": "all", "flags2": "+fast"}


class AvSource:
    """RTSP, HTTP (MJPEG) or a file, decoded by PyAV, handed over at the processing size.

    ``size_for(width, height)`` is the processing size of a frame of that size (the
    tracker's ``reduced_size`` under the stream's configuration), asked for every frame.
    ``decoding`` (:class:`service.model.Decoding`, the ``Settings``' choice): its
    ``decoder`` is ``"software"`` or an FFmpeg decoder name; its ``threads`` and
    ``thread_type`` ("none", "slice", "frame" or "auto") set the software decoder's
    threading; its ``fast`` applies :data:`FAST_OPTIONS` (its ``capture`` chose this class).
    """

    def __init__(
        self,
        parsed: ParsedUrl,
        *,
        loop: bool,
        rtsp_transport: str,
        open_timeout_s: float,
        read_timeout_s: float,
        size_for: Callable[[int, int], tuple[int, int]],
        decoding: Decoding,
    ) -> None:
        self.parsed = parsed
        self.is_file = parsed.scheme == "file"
        self.loop = loop and self.is_file
        self.rtsp_transport = rtsp_transport
        self.timeout = (open_timeout_s, read_timeout_s)
        self.size_for = size_for
        self.decoding = decoding
        self.wanted_decoder = decoding.decoder  # software from the first failure on
        self.pace_fps: float | None = 25.0 if self.is_file else None
        self.decoder = ""  # what decodes, once open: e.g. "h264 (software, 1 thread)"
        self.index = 0
        self._container: Any = None
        self._stream: Any = None
        self._ctx: Any = None
        self._packets: Iterator[Any] | None = None
        self._pending: deque[Any] = deque()
        self._scaler = VideoReformatter()

    @classmethod
    def for_file(
        cls, path: Path, config: TrackerConfig | None = None, *, loop: bool = False, **options: Any
    ) -> AvSource:
        """``path`` decoded as the service decodes a ``file:`` stream for a tracker with
        ``config`` (default: the defaults); ``options``: fields of :class:`Decoding`
        (``decoder``, ``threads``, ``thread_type``, ``fast``). For the benchmarks, the tests
        and checks that must see the frames the service's tracker sees."""
        cfg = config or TrackerConfig()
        return cls(
            ParsedUrl(path.as_uri(), "file", path),
            loop=loop,
            rtsp_transport="tcp",
            open_timeout_s=10.0,
            read_timeout_s=10.0,
            size_for=lambda w, h: reduced_size(w, h, cfg),
            decoding=Decoding(**options),
        )

    # -- Source ------------------------------------------------------------------------

    def open(self) -> None:
        self.close()
        container = self._open_container()
        if not container.streams.video:
            container.close()
            raise SourceError("the source has no video stream", fatal=self.is_file)
        self._container = container
        self._stream = container.streams.video[0]
        self._ctx = self._codec(self._stream)
        self._packets = container.demux(self._stream)
        self.index = 0
        if self.is_file:
            rate = self._stream.average_rate
            fps = float(rate) if rate else math.nan
            self.pace_fps = fps if math.isfinite(fps) and 1 <= fps <= 240 else 25.0
            if self._read_picture() is None:
                self.close()
                raise SourceError(f"{self._name} has no decodable frame", fatal=True)
            self._rewind()

    def read(self) -> Frame | None:
        if self._container is None:
            raise SourceError("source is not open")
        picture = self._read_picture()
        if picture is None and self.loop and self.index > 0:
            self._rewind()
            picture = self._read_picture()
        if picture is None:
            if self.is_file:
                return None
            raise SourceError("the stream ended")
        return self._frame(picture)

    def close(self) -> None:
        if self._container is not None:
            with contextlib.suppress(av.error.FFmpegError):
                self._container.close()
        self._container = self._stream = self._ctx = self._packets = None
        self._pending.clear()

    # -- internals ---------------------------------------------------------------------

    @property
    def _name(self) -> str:
        return self.parsed.path.name if self.parsed.path else "the source"

    def _open_container(self) -> Any:
        options: dict[str, str] = {}
        if self.parsed.scheme.startswith("rtsp"):
            options["rtsp_transport"] = self.rtsp_transport
        target = str(self.parsed.path) if self.is_file else self.parsed.url
        if self.is_file and not (self.parsed.path and self.parsed.path.is_file()):
            raise SourceError(f"file not found: {self._name}", fatal=True)
        try:
            return av.open(target, options=options, timeout=None if self.is_file else self.timeout)
        except av.error.InvalidDataError:
            if self.is_file:
                raise SourceError(
                    f"{self._name} is not a readable video file", fatal=True
                ) from None
            raise SourceError("the source does not send a video stream FFmpeg reads") from None
        except (av.error.FFmpegError, OSError) as e:
            raise SourceError(
                f"could not connect to the source ({_reason(e)}: unreachable, refused or "
                "timed out)",
                fatal=self.is_file,
            ) from None

    def _codec(self, stream: Any) -> Any:
        """The decoder: the one asked for if it opens on this stream, else the stream's own
        (software) one."""
        if self.wanted_decoder != SOFTWARE:
            ctx = self._asked_for(stream)
            if ctx is not None:
                return ctx
        ctx = stream.codec_context
        d = self.decoding
        if d.fast:
            ctx.options = dict(FAST_OPTIONS)
        if d.thread_type != "none":
            ctx.thread_type = d.thread_type.upper()
            ctx.thread_count = d.threads
        if not self.decoder:
            n = 1 if d.thread_type == "none" else d.threads
            fast = ", fast" if d.fast else ""
            self.decoder = f"{ctx.name} (software, {n} thread{'s' if n != 1 else ''}{fast})"
        return ctx

    def _asked_for(self, stream: Any) -> Any:
        """The ``decoder`` setting's decoder opened for ``stream``, or None (the reason is in
        :attr:`decoder` and the log)."""
        name = self.wanted_decoder
        try:
            codec = av.codec.Codec(name, "r")
            if codec.id != stream.codec_context.codec.id:  # h264_v4l2m2m on MJPEG
                raise ValueError(f"decodes {codec.canonical_name}, not this stream")
            ctx = codec.create()
            ctx.extradata = stream.codec_context.extradata
            ctx.open()
        except (av.error.FFmpegError, ValueError, OSError) as e:
            self.decoder = f"{stream.codec_context.name} (software: {name} {_reason(e)})"
            log.warning("decoder %s unavailable (%s): software", name, _reason(e))
            return None
        self.decoder = f"{name} (as asked)"
        return ctx

    def _read_picture(self) -> Any:
        """The next decoded picture, None at the end of the input."""
        assert self._packets is not None
        while not self._pending:
            try:
                packet = next(self._packets)
            except StopIteration:
                return None
            except av.error.FFmpegError as e:
                raise SourceError(f"read failed ({_reason(e)})") from None
            try:
                # An empty packet (the demuxer's last) drains the decoder.
                self._pending.extend(self._ctx.decode(packet if packet.size else None))
            except av.error.EOFError:
                return None
            except av.error.FFmpegError as e:
                if self.wanted_decoder != SOFTWARE and self._ctx is not self._stream.codec_context:
                    self._fall_back(e)
                    continue
                raise SourceError(f"decoding failed ({_reason(e)})") from None
            if not packet.size and not self._pending:
                return None
        return self._pending.popleft()

    def _fall_back(self, error: Exception) -> None:
        log.warning("decoder %s failed (%s): software", self.wanted_decoder, _reason(error))
        self.wanted_decoder = SOFTWARE
        self.decoder = ""
        self._ctx = self._codec(self._stream)
        self.decoder += f" (hardware decoder failed: {_reason(error)})"

    def _rewind(self) -> None:
        self._container.seek(0)
        self._ctx.flush_buffers()
        self._pending.clear()
        self._packets = self._container.demux(self._stream)
        self.index = 0

    def _frame(self, picture: Any) -> Frame:
        full = (int(picture.width), int(picture.height))
        w, h = self.size_for(*full)
        # One reformatter per source: it keeps its swscale context from frame to frame
        # (VideoFrame.reformat makes a new one each call, 3x the cost at 1080p).
        luma = self._scaler.reformat(picture, w, h, "gray", interpolation="AREA").to_ndarray()
        frame = Frame(self.index, time.time(), np.ascontiguousarray(luma), full, picture)
        self.index += 1
        return frame


def _reason(e: BaseException) -> str:
    """An FFmpeg error without the file name it quotes (a URL may hold a password)."""
    if isinstance(e, OSError | av.error.FFmpegError):  # the message without the file name
        return str(getattr(e, "strerror", None) or type(e).__name__)
    return str(e) or type(e).__name__
