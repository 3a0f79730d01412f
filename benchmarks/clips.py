"""PETS09 re-encoded as a camera would send it: H.264 (libx264 ``veryfast``, yuv420p, one
keyframe every 2 s), at a chosen size and 25 fps, cached by size and length under a folder.
Used by the decoding and service benchmarks."""

from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from flowsentry_eval.__main__ import parse_size as eval_size  # noqa: E402
from flowsentry_eval.paths import pets_paths  # noqa: E402

FPS = 25


def parse_size(text: str) -> tuple[int, int]:
    """``WxH`` -> (W, H) as ``flowsentry_eval`` reads a size, both even too (what libx264's
    yuv420p needs)."""
    try:
        w, h = eval_size(text)
    except argparse.ArgumentTypeError as e:
        raise SystemExit(f"error: {e}") from None
    if w % 2 or h % 2:
        raise SystemExit(f"error: {text}: width and height must be even")
    return w, h


def pets_h264(
    folder: Path, size: tuple[int, int], frames: int | None = None, fps: int | None = FPS
) -> Path:
    """The clip at ``size`` (all of PETS09 unless ``frames``), made once. At ``fps`` (PETS09's
    file is 10 fps: 25 repeats frames, as a camera at 25 fps filming it would); ``None`` keeps
    the frames one for one, aligned with the ground truth."""
    video, _ = pets_paths()
    if not video.exists():
        sys.exit(f"PETS09 video not found at {video} (set FLOWSENTRY_DATA)")
    if shutil.which("ffmpeg") is None:
        sys.exit("ffmpeg is needed (apt-get install ffmpeg)")
    w, h = size
    out = folder / f"pets_{w}x{h}_{frames or 'all'}_{fps or 'native'}.mp4"
    if out.exists():
        return out
    count = ["-frames:v", str(frames)] if frames else []
    rate = ["-r", str(fps)] if fps else []
    subprocess.run(
        ["ffmpeg", "-loglevel", "error", "-y", "-i", str(video), "-vf",
         f"scale={w}:{h}:flags=area", *rate, *count, "-c:v", "libx264", "-preset",
         "veryfast", "-g", str(2 * FPS), "-pix_fmt", "yuv420p", str(out)],
        check=True,
    )  # fmt: skip
    return out
