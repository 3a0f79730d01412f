"""Decoding (service/av_source.py): PyAV hands the tracker the luma at its processing size,
the same picture OpenCV's path gives; colour on demand; a decoder that cannot open falls
back to software and says so; the former OpenCV path still runs."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import pytest

from service.av_source import AvSource
from service.frames import Frame, SourceError
from tracker import TrackerConfig, demo_scene

from .conftest import Server, wait_until

CFG = TrackerConfig()


def _source(path: Path, **kw: Any) -> AvSource:
    return AvSource.for_file(path, CFG, **kw)


@pytest.fixture(scope="module")
def video_720p(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("hd") / "hd.mp4"
    demo_scene(width=1280, height=720, frames=30).write_video(path, 25.0)
    return path


def test_the_tracker_gets_the_reduced_luma_that_opencvs_path_would_give(video_720p: Path) -> None:
    src = _source(video_720p)
    src.open()
    assert src.pace_fps == 25.0 and src.decoder == "mpeg4 (software, 1 thread)"
    cap = cv2.VideoCapture(str(video_720p), cv2.CAP_FFMPEG)
    n = 0
    while (frame := src.read()) is not None:
        ok, bgr = cap.read()
        assert ok
        assert frame.index == n and frame.full_size == (1280, 720)
        assert frame.image.shape == (240, 426) and frame.image.dtype == np.uint8
        old = cv2.resize(
            cv2.cvtColor(bgr, cv2.COLOR_BGR2GRAY), (426, 240), interpolation=cv2.INTER_AREA
        )
        # swscale's area reduction and luma against OpenCV's BGR, gray and INTER_AREA.
        assert float(np.mean(np.abs(frame.image.astype(int) - old))) < 2.0
        colour = frame.bgr()
        assert colour.shape == (720, 1280, 3)
        assert float(np.mean(np.abs(colour.astype(int) - bgr))) < 3.0
        # Reduced (an event snapshot's picture): converted at the smaller size.
        small = frame.bgr(640)
        assert small.shape == (360, 640, 3)
        want = cv2.resize(bgr, (640, 360), interpolation=cv2.INTER_AREA)
        assert float(np.mean(np.abs(small.astype(int) - want))) < 3.0
        n += 1
    assert n == 30
    src.close()


def test_a_looped_file_starts_again_and_a_broken_one_fails_for_good(
    video_720p: Path, tmp_path: Path
) -> None:
    src = _source(video_720p, loop=True)
    src.open()
    indices = []
    for _ in range(45):
        frame = src.read()
        assert frame is not None
        indices.append(frame.index)
    assert indices == list(range(30)) + list(range(15))
    src.close()
    junk = tmp_path / "junk.mp4"
    junk.write_bytes(np.random.default_rng(0).bytes(5000))
    for path, words in ((junk, "not a readable video"), (tmp_path / "none.mp4", "not found")):
        with pytest.raises(SourceError, match=words) as e:
            _source(path).open()
        assert e.value.fatal


def test_a_decoder_that_does_not_open_gives_way_to_software(video_720p: Path) -> None:
    src = _source(video_720p, decoder="h264_v4l2m2m")  # no V4L2 decoder device here
    src.open()
    assert src.decoder.startswith("mpeg4 (software: h264_v4l2m2m")
    assert src.read() is not None
    src.close()


@pytest.mark.parametrize(
    ("settings", "decoder"),
    [
        ({"decoder": "h264_v4l2m2m"}, "software: h264_v4l2m2m"),
        ({"capture": "opencv"}, "opencv (full-size BGR)"),
        ({"decode_threads": 2, "decode_thread_type": "frame"}, "(software, 2 threads)"),
        ({"decode_fast": True}, "(software, 1 thread, fast)"),
    ],
)
def test_the_stream_runs_and_its_counters_name_the_decoder(
    make_server: Callable[..., Server], demo_video: Path, settings: dict[str, object], decoder: str
) -> None:
    server = make_server(**settings)
    sid = server.http.post("/v1/streams", json={"url": "file:demo.mp4", "loop": True}).json()["id"]
    s = wait_until(lambda: (x := server.stream(sid))["counters"]["frames_processed"] > 10 and x, 30)
    assert s["state"] == "running"
    assert decoder in s["counters"]["decoder"]
    snap = server.http.get(f"/v1/streams/{sid}/snapshot.jpg")
    assert snap.status_code == 200
    image = cv2.imdecode(np.frombuffer(snap.content, np.uint8), cv2.IMREAD_COLOR)
    assert image.shape == (240, 320, 3)


def test_a_reduced_colour_copy_of_a_frame_opencv_decoded() -> None:
    bgr = np.zeros((720, 1280, 3), np.uint8)
    bgr[:, 640:] = (10, 20, 30)
    small = Frame(0, 0.0, bgr).bgr(640)
    assert small.shape == (360, 640, 3) and tuple(small[0, -1]) == (10, 20, 30)
    assert Frame(0, 0.0, bgr[:, :, 0]).bgr(320).shape == (180, 320, 3)  # gray: three channels
    assert Frame(0, 0.0, bgr).bgr(4000).shape == (720, 1280, 3)  # never enlarged
