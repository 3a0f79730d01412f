"""What decoding a camera's H.264 costs, per frame: OpenCV's capture (the former path) beside
PyAV's (the service's default, ``service/av_source.py``), at 384x288, 1280x720 and 1920x1080.

PETS09 is re-encoded as a camera sends it (``benchmarks/clips.py``: libx264 ``veryfast``,
keyframe every 50 frames, 25 fps, ``--frames`` frames). Each measurement runs in a fresh
process pinned to one core (``--cores``), rows interleaved over ``--repeats`` rounds (the
machine's speed drifts; the median is printed, with each row's ratio to the OpenCV read of
the same round). Rows:

- ``opencv read``: ``cv2.VideoCapture.read()``, full-size BGR;
- ``opencv read + gray + reduce``: the same, then gray and the INTER_AREA reduction to the
  tracker's processing size, which is what the service paid before PyAV;
- ``pyav <threading>``: ``AvSource.read()``, the luma at the processing size (one swscale
  call), for the decoder threading given (``slice:1`` = the default).

Memory: the peak RSS of the measuring process above its RSS before the source was opened
(OpenCV and PyAV both loaded by then).

Usage: python benchmarks/decode.py [--sizes 384x288,1280x720,1920x1080] [--frames 300]
       [--repeats 3] [--cores 1] [--threads slice:1,frame:2,auto:2]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from benchmarks.clips import parse_size, pets_h264  # noqa: E402


def _rss_kb(field: str) -> int:
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith(field):
            return int(line.split()[1])
    return 0


def measure(video: Path, method: str) -> dict[str, Any]:
    """One row, in this process: ms per frame over the whole clip, and memory."""
    import cv2

    from service.av_source import AvSource  # both libraries loaded before the baseline
    from tracker import TrackerConfig, as_gray, reduced_size

    cv2.setNumThreads(1)
    cfg = TrackerConfig()
    before = _rss_kb("VmRSS")
    n = 0
    if method.startswith("opencv"):
        reduce = method != "opencv read"
        cap = cv2.VideoCapture(str(video), cv2.CAP_FFMPEG)
        t0 = time.perf_counter()
        while True:
            ok, image = cap.read()
            if not ok:
                break
            if reduce:
                gray = as_gray(image)
                size = reduced_size(gray.shape[1], gray.shape[0], cfg)
                cv2.resize(gray, size, interpolation=cv2.INTER_AREA)
            n += 1
        elapsed = time.perf_counter() - t0
        cap.release()
    else:
        kind, threads = method.removeprefix("pyav ").split(":")
        src = AvSource.for_file(video, cfg, threads=int(threads), thread_type=kind)
        src.open()
        t0 = time.perf_counter()
        while src.read() is not None:
            n += 1
        elapsed = time.perf_counter() - t0
        src.close()
    return {
        "ms": 1000.0 * elapsed / max(n, 1),
        "frames": n,
        "mb": (_rss_kb("VmHWM") - before) / 1024.0,
    }


def run_one(video: Path, method: str, cores: int) -> dict[str, Any]:
    cmd = [sys.executable, __file__, "--one", method, "--video", str(video)]
    cpus = sorted(os.sched_getaffinity(0))[:cores]
    out = subprocess.run(
        ["taskset", "-c", ",".join(map(str, cpus)), *cmd],
        capture_output=True,
        text=True,
        check=True,
    )
    return dict(json.loads(out.stdout.strip().splitlines()[-1]))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--sizes", default="384x288,1280x720,1920x1080")
    ap.add_argument("--frames", type=int, default=300)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--cores", type=int, default=1)
    ap.add_argument("--threads", default="slice:1,frame:2,auto:2")
    ap.add_argument("--one", help=argparse.SUPPRESS)
    ap.add_argument("--video", type=Path, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.one:
        print(json.dumps(measure(args.video, args.one)))
        return
    if args.frames < 10 or args.repeats < 1 or args.cores < 1:
        sys.exit("error: --frames >= 10, --repeats >= 1 and --cores >= 1")
    sizes = [parse_size(s) for s in args.sizes.split(",")]
    methods = ["opencv read", "opencv read + gray + reduce"]
    methods += [f"pyav {t}" for t in args.threads.split(",")]
    folder = Path(tempfile.gettempdir()) / "flowsentry-bench"
    folder.mkdir(exist_ok=True)
    print(f"{args.frames} frames, {args.repeats} rounds, {args.cores} core(s)", file=sys.stderr)
    rows: dict[tuple[str, str], list[dict[str, Any]]] = {}
    for w, h in sizes:
        video = pets_h264(folder, (w, h), args.frames)
        for _ in range(args.repeats):
            for m in methods:
                rows.setdefault((f"{w}x{h}", m), []).append(run_one(video, m, args.cores))
                print(".", end="", file=sys.stderr, flush=True)
    print(file=sys.stderr)
    print_table(rows, [f"{w}x{h}" for w, h in sizes], methods)


def print_table(
    rows: dict[tuple[str, str], list[dict[str, Any]]], sizes: list[str], methods: list[str]
) -> None:
    print("| per frame | " + " | ".join(sizes) + " |")
    print("|---|" + "---|" * len(sizes))
    for m in methods:
        cells = []
        for s in sizes:
            runs, base = rows[(s, m)], rows[(s, "opencv read")]
            ms = statistics.median(r["ms"] for r in runs)
            ratio = statistics.median(r["ms"] / b["ms"] for r, b in zip(runs, base, strict=True))
            mb = statistics.median(r["mb"] for r in runs)
            cells.append(f"{ms:.2f} ms ({ratio:.2f}x), {mb:.0f} MB")
        print(f"| {m} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
