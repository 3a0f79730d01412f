"""Line counts through the real service, beside the library's and the truth's.

    .venv/bin/python benchmarks/service_counts.py        # ~4 min

For PETS09-S2L1 and MOT17-09: starts ``python -m service`` as a separate process (its
media folder the clip's own folder), adds the clip as a ``file:`` stream with
``realtime: false`` and, as its lines, PAPER.md's lines and the lines the ground truth
crosses most (``flowsentry_eval.counting``), waits for the end of the file and reads the
stream's ``lines`` counters. Then the same clip through ``flowsentry_eval`` (frames decoded by
OpenCV, the library's ``Tracker`` with the same defaults, the same counting rule of
``tracker/counting.py``) and the crossings of the ground-truth tracks. Prints per line the
truth's, the service's and the library's in / out, and per clip the accuracy of each
(1 - (|d in| + |d out|) / crossings) and how far the service's counts are from the
library's. The two decode differently (the service's PyAV reduces frames to the
processing size in the decoder; the library reduces OpenCV's frames with INTER_AREA), so
they may differ by a crossing or two; everything after the frame is the same code.

The data folder is $FLOWSENTRY_DATA (default ../shared/data). Prints markdown tables.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import cv2
import httpx

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from flowsentry_eval import counting  # noqa: E402
from flowsentry_eval.clip import prepare  # noqa: E402
from flowsentry_eval.paths import MOT17_09_DIR, data_dir, pets_paths  # noqa: E402

from benchmarks.service_streams import free_port  # noqa: E402
from tracker import Tracker  # noqa: E402
from tracker.counting import Line  # noqa: E402


def clips(data: Path) -> list[tuple[str, Path, Path]]:
    """``(name, video, full ground truth)`` of the clips with a line protocol."""
    pets_video, pets_gt = pets_paths(data)
    mot = data / MOT17_09_DIR
    return [
        ("PETS09-S2L1", pets_video, pets_gt),
        ("MOT17-09", mot / "MOT17-09.mp4", mot / "gt.txt"),
    ]


def service_counts(video: Path, lines: list[Line]) -> dict[str, dict[str, int]]:
    """The ``lines`` counters of a real service that tracked ``video`` once, to its end."""
    port = free_port()
    base = f"http://127.0.0.1:{port}"
    with tempfile.TemporaryDirectory() as tmp:
        env = {k: v for k, v in os.environ.items() if not k.startswith("FLOWSENTRY_")}
        env.update(
            FLOWSENTRY_DB=str(Path(tmp) / "counts.db"),
            FLOWSENTRY_MEDIA_DIR=str(video.parent),
            FLOWSENTRY_PORT=str(port),
            FLOWSENTRY_DEMO="0",
            FLOWSENTRY_LOG_LEVEL="warning",
        )
        server = subprocess.Popen([sys.executable, "-m", "service"], env=env)
        try:
            _wait(lambda: _healthy(base), 60, "the service")
            body = {
                "url": f"file:{video.name}",
                "realtime": False,
                "lines": [_line_in(line) for line in lines],
            }
            r = httpx.post(base + "/v1/streams", json=body, timeout=10)
            r.raise_for_status()
            sid = r.json()["id"]

            def done() -> dict[str, Any] | None:
                s: dict[str, Any] = httpx.get(f"{base}/v1/streams/{sid}", timeout=10).json()
                print(f"  {s['state']}: {s['counters']['frames_processed']} frames", end="\r")
                return s if s["state"] in ("stopped", "failed") else None

            stream = _wait(done, 900, "the end of the file")
            print(file=sys.stderr)
            if stream["state"] != "stopped":
                raise RuntimeError(f"stream {stream['state']}: {stream['detail']}")
            return dict(stream["counters"]["lines"])
        finally:
            server.send_signal(signal.SIGTERM)
            server.wait(30)


def _line_in(line: Line) -> dict[str, Any]:
    return {
        "name": line.name,
        "a": list(line.a),
        "b": list(line.b),
        "inbound": line.inbound,
        "min_crossing": line.min_crossing,
        "band": line.band,
        "height_frames": line.height_frames,
    }


def _healthy(base: str) -> bool:
    try:
        return httpx.get(base + "/healthz", timeout=1).status_code == 200
    except httpx.HTTPError:
        return False


def _wait(cond: Any, timeout_s: float, what: str) -> Any:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        got = cond()
        if got:
            return got
        time.sleep(0.5)
    raise TimeoutError(f"no {what} within {timeout_s} s")


def library_tracks(
    video: Path, gt: Path
) -> tuple[counting.Tracks, counting.Tracks, counting.Origins, int, int]:
    """The ground truth's tracks on the clip, the library's and their origins, and the
    frame size."""
    clip = prepare(video, gt)
    tracker = Tracker()
    per_frame, origins = counting.reported(tracker.step, enumerate(clip.frames))
    pred = {i: [(t.id, t.box) for t in now] for i, now in per_frame.items()}
    w, h = clip.size
    return counting.tracks_of(clip.gt), counting.tracks_of(pred), origins, w, h


Counts = dict[str, dict[str, int]]  # line -> {"in", "out"}


def apart(a: Counts, b: Counts) -> int:
    """Crossings by which two counts of the same lines differ."""
    return sum(abs(a[n]["in"] - b[n]["in"]) + abs(a[n]["out"] - b[n]["out"]) for n in a)


def accuracy(truth: Counts, got: Counts) -> float:
    total = sum(t["in"] + t["out"] for t in truth.values())
    return 1.0 - apart(truth, got) / total if total else float("nan")


def main() -> int:
    cv2.setNumThreads(1)
    data = data_dir()
    rows = [
        "| clip | line | truth in / out | service in / out | library in / out |",
        "|---|---|---|---|---|",
    ]
    summary = [
        "| clip | crossings | service accuracy | library accuracy | service - library, crossings |",
        "|---|---|---|---|---|",
    ]
    for name, video, gt in clips(data):
        if not video.exists() or not gt.exists():
            print(f"error: {name} not found ({video}, {gt})", file=sys.stderr)
            return 2
        print(f"{name}: the library ...", file=sys.stderr)
        truth, pred, origins, w, h = library_tracks(video, gt)
        lines = list(counting.PROTOCOL_LINES[name])
        lines += [
            x for x in counting.auto_lines(truth, w, h) if x.name not in {y.name for y in lines}
        ]
        scored = counting.score(truth, pred, lines, w, h, origins)
        t_counts = {d["line"]: d["truth"] for d in scored["lines"]}
        l_counts = {d["line"]: d["tracker"] for d in scored["lines"]}
        print(f"{name}: the service ...", file=sys.stderr)
        s_counts = service_counts(video, lines)
        for line in lines:
            t, s, lib = t_counts[line.name], s_counts[line.name], l_counts[line.name]
            rows.append(
                f"| {name} | {line.name} | {t['in']} / {t['out']} | {s['in']} / {s['out']} | "
                f"{lib['in']} / {lib['out']} |"
            )
        summary.append(
            f"| {name} | {scored['crossings']} | {accuracy(t_counts, s_counts):.2f} | "
            f"{accuracy(t_counts, l_counts):.2f} | {apart(s_counts, l_counts)} |"
        )
    print("\n".join(rows) + "\n\n" + "\n".join(summary))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
