"""``python -m tracker VIDEO``: run the tracker on a file or URL, offline.

Writes an annotated video (``--out``), JSON lines per frame (``--jsonl``) and
MOTChallenge-format tracks (``--mot``); shows progress on stderr. ``VIDEO`` may also be
``synthetic://demo`` (the project's synthetic scene).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import cv2
import numpy as np
import numpy.typing as npt

from . import Tracker, TrackerConfig
from .draw import draw_result
from .synth import demo_scene
from .types import FrameResult


def _frames(src: str, max_frames: int | None) -> tuple[Iterator[npt.NDArray[np.uint8]], int, float]:
    if src.startswith("synthetic://"):
        scene = demo_scene()
        n = len(scene) if max_frames is None else min(max_frames, len(scene))
        return (scene.frame(i) for i in range(n)), n, 25.0
    cap = cv2.VideoCapture(src)
    if not cap.isOpened():
        raise SystemExit(f"error: {src}: cannot be opened as a video (file path or URL)")
    total = int(cap.get(cv2.CAP_PROP_FRAME_COUNT)) or 0
    fps = float(cap.get(cv2.CAP_PROP_FPS)) or 25.0
    if max_frames is not None:
        total = min(total, max_frames) if total else max_frames

    def gen() -> Iterator[npt.NDArray[np.uint8]]:
        k = 0
        try:
            while max_frames is None or k < max_frames:
                ok, frame = cap.read()
                if not ok:
                    return
                k += 1
                yield frame
        finally:
            cap.release()

    return gen(), total, fps


def result_json(r: FrameResult) -> dict[str, object]:
    return {
        "frame_index": r.frame_index,
        "width": r.width,
        "height": r.height,
        "flags": list(r.flags),
        "global_motion": {
            "dx": r.global_motion.dx,
            "dy": r.global_motion.dy,
            "valid": r.global_motion.valid,
        },
        "tracks": [t.as_dict() for t in r.tracks],
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m tracker", description=__doc__.splitlines()[0])
    ap.add_argument("video", help="video file, stream URL, or synthetic://demo")
    ap.add_argument("--out", type=Path, help="annotated video to write (.mp4 or .avi)")
    ap.add_argument("--jsonl", type=Path, help="JSON lines, one per frame")
    ap.add_argument("--mot", type=Path, help="tracks in MOTChallenge format (1-based frames)")
    ap.add_argument("--max-frames", type=int, default=None)
    ap.add_argument("--points", action="store_true", help="draw the feature points too")
    ap.add_argument("--quiet", action="store_true", help="no progress output")
    args = ap.parse_args(argv)
    if args.max_frames is not None and args.max_frames < 1:
        ap.error("--max-frames must be >= 1")
    frames, total, fps = _frames(args.video, args.max_frames)
    tracker = Tracker(TrackerConfig())
    writer: cv2.VideoWriter | None = None
    jf = args.jsonl.open("w", encoding="utf-8") if args.jsonl else None
    mf = args.mot.open("w", encoding="utf-8") if args.mot else None
    t0 = time.perf_counter()
    n = 0
    try:
        for frame in frames:
            r = tracker.step(frame)
            n += 1
            if args.out is not None:
                img = draw_result(frame, r, points=args.points)
                if writer is None:
                    fourcc = cv2.VideoWriter.fourcc(
                        *("mp4v" if args.out.suffix == ".mp4" else "MJPG")
                    )
                    writer = cv2.VideoWriter(
                        str(args.out), fourcc, fps, (img.shape[1], img.shape[0])
                    )
                    if not writer.isOpened():
                        raise SystemExit(f"error: cannot write video {args.out}")
                writer.write(img)
            if jf:
                jf.write(json.dumps(result_json(r)) + "\n")
            if mf:
                for t in r.tracks:
                    x1, y1, x2, y2 = t.box
                    mf.write(
                        f"{r.frame_index + 1},{t.id},{x1:.2f},{y1:.2f},{x2 - x1:.2f},"
                        f"{y2 - y1:.2f},1,-1,-1,-1\n"
                    )
            if not args.quiet and (n % 25 == 0 or n == total):
                rate = n / max(time.perf_counter() - t0, 1e-9)
                of = f"/{total}" if total else ""
                print(
                    f"\rframe {n}{of}  {rate:.1f} fps  tracks {len(r.tracks)}",
                    end="",
                    file=sys.stderr,
                    flush=True,
                )
    finally:
        if writer is not None:
            writer.release()
        if jf:
            jf.close()
        if mf:
            mf.close()
    if not args.quiet:
        print(f"\n{n} frames in {time.perf_counter() - t0:.1f} s", file=sys.stderr)
    if n == 0:
        print(f"error: {args.video}: no frame could be read", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
