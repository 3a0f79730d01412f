"""Does the decoding path change what the tracker finds? The tracker's scores on every real
clip with ground truth, its frames decoded three ways:

- ``opencv``: ``cv2.VideoCapture`` -> BGR -> the tracker's own gray and INTER_AREA
  reduction (the evaluation's path, and the service's before PyAV);
- ``pyav``: ``service.av_source.AvSource``, the luma reduced by swscale (the default);
- ``pyav fast``: the same without the deblocking filter (``FAST_OPTIONS``).

Clips: MOT17-09 as published (1920x1080 H.264, ``gt_vis025.txt``), and PETS09-S2L1
re-encoded as a camera sends it (H.264, libx264 ``veryfast``, its own 768x576;
``benchmarks/clips.py``) since its AVI is MPEG-4 Part 2, which has no deblocking filter.
Scores: IoU-0.5 F and hit-rule F (``flowsentry_eval.metrics``), each the mean of runs started
cold at ``--starts`` frames spread over the first half of the clip (one run moves by up to
0.1 with its start frame on MOT17-09, more than the decoding paths differ by).

Usage: python benchmarks/decode_accuracy.py [--starts 8]
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from flowsentry_eval.paths import MOT17_09_DIR, data_dir, pets_paths  # noqa: E402

from benchmarks.clips import pets_h264  # noqa: E402

MODES = ("opencv", "pyav", "pyav fast")


def frames(video: Path, mode: str) -> tuple[list[Any], tuple[int, int]]:
    """Every frame at the tracker's processing size, decoded the ``mode`` way, and the full
    size (the OpenCV way is reduced as the tracker itself reduces a full frame, which gives
    the tracker's results on the full frame: tests/tracker/test_reduced_input.py)."""
    import cv2

    from service.av_source import AvSource
    from tracker import TrackerConfig, as_gray, reduced_size

    cfg = TrackerConfig()
    out = []
    if mode == "opencv":
        cap = cv2.VideoCapture(str(video), cv2.CAP_FFMPEG)
        while True:
            ok, image = cap.read()
            if not ok:
                break
            full = (image.shape[1], image.shape[0])
            size = reduced_size(*full, cfg)
            out.append(cv2.resize(as_gray(image), size, interpolation=cv2.INTER_AREA))
        return out, full
    src = AvSource.for_file(video, cfg, fast=mode == "pyav fast")
    src.open()
    while (frame := src.read()) is not None:
        out.append(frame.image)
        assert frame.full_size is not None
        full = frame.full_size
    src.close()
    return out, full


def score(video: Path, gt_path: Path, mode: str, starts: list[float]) -> dict[str, Any]:
    """IoU-0.5 and hit F from each of ``starts`` (fractions of the clip)."""
    import cv2
    from flowsentry_eval.datasets import read_ground_truth
    from flowsentry_eval.metrics import TrackedBox, evaluate

    from tracker import Tracker

    cv2.setNumThreads(1)
    gt = {f: [(g.track_id, g.box) for g in v] for f, v in read_ground_truth(gt_path).items()}
    images, full = frames(video, mode)
    iou, hit = [], []
    for frac in starts:
        tracker = Tracker()
        pred = {}
        for i in range(int(frac * len(images)), len(images)):
            pred[i] = [TrackedBox(t.box, t.id) for t in tracker.step(images[i], full).tracks]
        ev = evaluate(gt, pred, sorted(pred), with_ids=False)
        iou.append(ev.iou50.f1)
        hit.append(ev.hit.f1)
    return {"frames": len(images), "iou50": iou, "hit": hit}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--starts", type=int, default=8, help="start frames per clip (>= 1)")
    args = ap.parse_args()
    if args.starts < 1:
        sys.exit("error: --starts must be >= 1")
    starts = [0.5 * k / args.starts for k in range(args.starts)]  # over the first half
    data = data_dir()
    mot = data / MOT17_09_DIR
    _, pets_gt = pets_paths(data)
    with tempfile.TemporaryDirectory() as tmp:
        print("encoding PETS09 as H.264 ...", file=sys.stderr)
        clips = [
            ("MOT17-09 (1920x1080 H.264)", mot / "MOT17-09.mp4", mot / "gt_vis025.txt"),
            ("PETS09-S2L1 (768x576 H.264)", pets_h264(Path(tmp), (768, 576), fps=None), pets_gt),
        ]
        print(
            f"| clip | decoding | frames | IoU-0.5 F: mean (min-max over {len(starts)} starts) "
            "| hit F: mean |"
        )
        print("|---|---|---|---|---|")
        for name, video, gt in clips:
            for mode in MODES:
                r = score(video, gt, mode, starts)
                each = f"{min(r['iou50']):.3f}-{max(r['iou50']):.3f}"
                print(
                    f"| {name} | {mode} | {r['frames']} | {np.mean(r['iou50']):.3f} ({each}) "
                    f"| {np.mean(r['hit']):.3f} |",
                    flush=True,
                )


if __name__ == "__main__":
    main()
