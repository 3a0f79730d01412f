"""What the events and the zones add to a stream's frame, beside what the tracker costs.

On PETS09's first ``--frames`` frames (768x576, up to ~10 people): the tracker's tracks
are computed once; then, per frame, ``Tracker.step`` (timed on the first pass),
``Events.step`` alone (a stream without zones or lines), ``Analytics.update`` +
``Events.step`` with 4 zones and 2 lines across the picture, and the snapshot choice
(``Events.snapshots_due``). Separately, a snapshot's grab (``Frame.bgr`` reduced to
640 px, the default ``FLOWSENTRY_SNAPSHOT_MAX_PX``, from a BGR frame: the OpenCV path;
PyAV converts from YUV) and its encoding, at 768x576 and at 1920x1080 (PETS09 resized):
the grab runs on the tracking thread (when a view is 10 % better than the picture kept),
the encoding on the snapshot thread. Each row is the median over ``--repeats`` rounds,
with its ratio to the tracker in the same round.

Usage: python benchmarks/events.py [--frames 300] [--repeats 5]
"""

from __future__ import annotations

import argparse
import functools
import statistics
import sys
import time
from pathlib import Path

import cv2
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from flowsentry_eval.paths import pets_paths  # noqa: E402

from service.events import Events, SnapshotDue  # noqa: E402
from service.frames import Frame  # noqa: E402
from service.messages import TrackAnalytics  # noqa: E402
from service.model import WorkerTiming  # noqa: E402
from service.worker import encode_snapshot  # noqa: E402
from service.zones import Analytics, Line, Zone  # noqa: E402
from tracker import Track, Tracker, TrackerConfig  # noqa: E402

ZONES = [
    Zone(f"z{i}", ((x, 0.3), (x + 0.25, 0.3), (x + 0.25, 0.95), (x, 0.95)), loiter_s=5.0)
    for i, x in enumerate((0.0, 0.25, 0.5, 0.75))
]
LINES = [Line("h", (0.05, 0.6), (0.95, 0.6)), Line("v", (0.5, 0.1), (0.5, 0.95))]


def _frames(n: int) -> list[np.ndarray]:
    video, _ = pets_paths()
    cap = cv2.VideoCapture(str(video))
    out: list[np.ndarray] = []
    while len(out) < n:
        ok, f = cap.read()
        if not ok:
            break
        out.append(f)
    cap.release()
    if not out:
        raise SystemExit("PETS09 not found: set FLOWSENTRY_DATA (see ../shared/data/MANIFEST.md)")
    return out


def _round(frames: list[np.ndarray]) -> dict[str, float]:
    tracker = Tracker(TrackerConfig())
    per_frame: list[tuple[Track, ...]] = []
    t0 = time.perf_counter()
    for f in frames:
        per_frame.append(tracker.step(cv2.cvtColor(f, cv2.COLOR_BGR2GRAY)).tracks)
    ms = {"tracker": (time.perf_counter() - t0) * 1000 / len(frames)}
    ms["tracks per frame"] = sum(len(t) for t in per_frame) / len(frames)
    h, w = frames[0].shape[:2]
    for name, zones, lines in (("events", [], []), ("zones + lines + events", ZONES, LINES)):
        a, ev = Analytics(zones, lines), Events("bench")
        t0 = time.perf_counter()
        for i, tracks in enumerate(per_frame):
            t = i / 7.0
            per: dict[int, TrackAnalytics] = {}
            if a.active:
                per, _ = a.update(list(tracks), w, h, t)
            # The frame index stands for the picture.
            ev.step(list(tracks), per, t, w, h, grab=functools.partial(int, i))
            ev.snapshots_due(t)
        ms[name] = (time.perf_counter() - t0) * 1000 / len(frames)
    return ms


def _snapshot_ms(image: np.ndarray, repeats: int) -> tuple[float, float, int]:
    """The grab (a reduced colour copy, on the tracking thread) and the encoding (on the
    snapshot thread) of one snapshot of a BGR frame, ms (medians), and its size, bytes."""
    frame = Frame(0, 0.0, image)
    h, w = image.shape[:2]
    grabs, encodes = [], []
    for _ in range(repeats):
        t0 = time.perf_counter()
        picture = frame.bgr(WorkerTiming().snapshot_max_px)
        t1 = time.perf_counter()
        jpeg = encode_snapshot(
            SnapshotDue("bench", picture, (100.0, 100.0, 200.0, 300.0), w, h), 80
        )
        grabs.append((t1 - t0) * 1000)
        encodes.append((time.perf_counter() - t1) * 1000)
    return statistics.median(grabs), statistics.median(encodes), len(jpeg)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--frames", type=int, default=300)
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args()
    cv2.setNumThreads(1)
    frames = _frames(args.frames)
    rounds = [_round(frames) for _ in range(args.repeats)]
    print(f"PETS09 768x576, {len(frames)} frames, {args.repeats} rounds")
    print(f"{'per frame':<26} {'ms':>8} {'x tracker':>10}")
    print(f"{'tracks per frame':<26} {rounds[0]['tracks per frame']:8.1f}")
    for key in (k for k in rounds[0] if k != "tracks per frame"):
        ratio = statistics.median(r[key] / r["tracker"] for r in rounds)
        print(f"{key:<26} {statistics.median(r[key] for r in rounds):8.3f} {ratio:10.3f}")
    hd = cv2.resize(frames[0], (1920, 1080), interpolation=cv2.INTER_LINEAR)
    for label, f in (("768x576 -> 640x480", frames[0]), ("1920x1080 -> 640x360", hd)):
        grab, encode, size = _snapshot_ms(f, 20)
        print(f"snapshot {label}: grab {grab:.2f} ms, encode {encode:.2f} ms, {size / 1e3:.0f} kB")


if __name__ == "__main__":
    main()
