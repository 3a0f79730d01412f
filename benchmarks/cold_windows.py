"""Short clips, started cold: what a camera the tracker has never seen gets in its first
seconds.

    .venv/bin/python benchmarks/cold_windows.py [--seconds 7] [--windows 10] [--set name=value ...]

The suite runs each real clip from its first frame to its last (17-60 s), so the first
seconds of a camera weigh little in it. Held-out clips are often short (a few seconds with
a handful of crossings), and a site's camera starts cold after every restart: there the
person scale is not learned yet, tracks are still being confirmed and a crossing made in
the first second is missed. This cuts the suite's real clips, the MOT17-09 variants
(10 fps, 640x360) and the synthetic street scene into ``--windows`` windows of
``--seconds`` each, spread evenly over the clip, runs the tracker on each from a cold start
and scores the window alone: IoU-0.5 F, hit F, IDF1, IoU-0.5 F per second of the window,
and its line counts (the suite's rule: the lines the window's ground truth crosses most,
vertical and horizontal; accuracy and the crossings matched one by one, with the true
crossings missed by the second of the window they happen in). With ``--set`` a changed
configuration runs on the same windows (a paired comparison). Clips are read from
$FLOWSENTRY_DATA.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Any

import cv2
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from flowsentry_eval import counting  # noqa: E402
from flowsentry_eval.metrics import TrackedBox, evaluate  # noqa: E402
from flowsentry_eval.runner import (  # noqa: E402
    make_method,
    pool_map,
    setting,
)
from flowsentry_eval.suite import row_clips  # noqa: E402

from benchmarks.start_spread import CHOSEN_VARIANTS, prepare  # noqa: E402
from tracker.counting import count_tracks  # noqa: E402

SECOND_BINS = (0, 1, 2, 3, 5)  # the missed crossings by second of the window: [0, 1), ...
Window = tuple[str, tuple[tuple[str, Any], ...], int, int]  # clip, params, first, frames


def _missed_at(
    truth: counting.Tracks,
    pred: counting.Tracks,
    origins: counting.Origins,
    lines: list[Any],
    wh: tuple[int, int],
) -> Any:
    """The frames of the true crossings that no crossing of the tracker's (its tracks
    started from their ``origins``) pairs off with (:func:`flowsentry_eval.counting.pairs`),
    and of those that one does."""
    missed: list[int] = []
    found: list[int] = []
    for line in lines:
        t = count_tracks(truth, counting.truth_line(line), *wh)
        paired = counting.pairs(t, count_tracks(pred, line, *wh, origins))
        for i, (frame, _, _) in enumerate(t.events):
            (found if i in paired else missed).append(frame)
    return missed, found


def run_window(job: Window) -> dict[str, Any]:
    """One cold run of the tracker over one window, scored on that window alone."""
    cv2.setNumThreads(1)
    name, params, first, length = job
    clips, _ = row_clips(name)
    clip = clips[0]
    method = make_method("proposed", dict(params))
    method.reset()
    frames = list(range(first, min(first + length, len(clip.frames))))
    per_frame, origins = counting.reported(method.step, ((i, clip.frames[i]) for i in frames))
    pred = {i: [TrackedBox(t.box, t.id) for t in now] for i, now in per_frame.items()}
    by_id = {f: [(p.track_id, p.box) for p in v] for f, v in pred.items()}
    # The window's truth only (the full ground truth's boxes, hidden people included).
    truth = counting.tracks_of({f: clips[-1].gt.get(f, []) for f in frames})
    tracks = counting.tracks_of(by_id)
    lines = counting.auto_lines(truth, *clip.size)
    counts = counting.score(truth, tracks, lines, *clip.size, origins) if lines else None
    missed, found = _missed_at(truth, tracks, origins, lines, clip.size)
    ev = evaluate(clip.gt, pred, frames, with_ids=True)
    return {
        "clip": name,
        "params": params,
        "first": first,
        "iou50": ev.iou50.f1,
        "hit": ev.hit.f1,
        "idf1": ev.idf1,
        "frames": frames,
        "pred": pred,
        "counts": counts,
        "missed": [f - first for f in missed],
        "found": [f - first for f in found],
    }


def _per_second(run: dict[str, Any], fps: float) -> list[float]:
    clip = row_clips(run["clip"])[0][0]
    step = max(int(round(fps)), 1)
    frames = run["frames"]
    return [
        evaluate(clip.gt, run["pred"], frames[k : k + step], with_ids=False).iou50.f1
        for k in range(0, len(frames) - step + 1, step)
    ]


def _row(runs: list[dict[str, Any]], fps: float) -> dict[str, Any]:
    counted = [r["counts"] for r in runs if r["counts"]]
    true = sum(c["crossings"] for c in counted)
    err = sum(
        abs(ln["truth"]["in"] - ln["tracker"]["in"])
        + abs(ln["truth"]["out"] - ln["tracker"]["out"])
        for c in counted
        for ln in c["lines"]
    )
    missed = [m / fps for r in runs for m in r["missed"]]
    found = [m / fps for r in runs for m in r["found"]]
    bins = []
    for lo, hi in zip(SECOND_BINS, (*SECOND_BINS[1:], float("inf")), strict=True):
        n_missed = sum(lo <= s < hi for s in missed)
        n_all = n_missed + sum(lo <= s < hi for s in found)
        bins.append(f"{n_missed}/{n_all}")
    return {
        "iou50": np.array([r["iou50"] for r in runs]),
        "hit": float(np.mean([r["hit"] for r in runs])),
        "idf1": float(np.mean([r["idf1"] for r in runs])),
        "per_second": np.mean([_per_second(r, fps) for r in runs], axis=0),
        "crossings": true,
        "counted": sum(c["counted"] for c in counted),
        "matched": sum(c["matched"] for c in counted),
        "accuracy": 1.0 - err / true if true else float("nan"),
        "missed_by_second": bins,
    }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seconds", type=float, default=7.0, help="window length (> 1 s)")
    ap.add_argument("--windows", type=int, default=10, help="windows per clip (>= 1)")
    ap.add_argument("--set", type=setting, action="append", default=[], dest="changes")
    args = ap.parse_args()
    if args.seconds <= 1 or args.windows < 1:
        ap.error("--seconds must be > 1 and --windows >= 1")
    t0 = time.perf_counter()
    clips, names, configs = prepare(args.changes)
    fps = {c.name: c.fps for c in clips}
    fps.update({v.label: fps[v.clip] / v.step for v in CHOSEN_VARIANTS if v.clip in fps})
    jobs: list[Window] = []
    for n in names:
        length = int(round(args.seconds * fps[n]))
        total = len(row_clips(n)[0][0].frames)
        firsts = np.linspace(0, max(total - length, 0), args.windows).round().astype(int)
        jobs += [(n, params, int(f), length) for params in configs for f in firsts]
    runs = pool_map(run_window, jobs, 2, "windows")
    print(
        f"{args.windows} cold windows of {args.seconds:g} s per clip: IoU-0.5 F (mean, worst "
        f"window), hit F, IDF1; line counts over the windows (true / counted / matched, "
        f"accuracy); IoU-0.5 F per second of the window; true crossings missed / true, by "
        f"second of the window ({', '.join(f'{s}-' for s in SECOND_BINS)} s)\n"
    )
    header = ["config", "clip", "IoU-0.5 F", "hit F", "IDF1", "counts", "F per second", "missed"]
    print("| " + " | ".join(header) + " |\n|" + "---|" * len(header))
    means: dict[tuple[Any, ...], list[float]] = {}
    for params in configs:
        label = ", ".join(f"{k}={v!r}" for k, v in params) or "defaults"
        for n in names:
            row = _row([r for r in runs if r["clip"] == n and r["params"] == params], fps[n])
            means.setdefault(params, []).append(float(row["iou50"].mean()))
            print(
                f"| {label} | {n} | {row['iou50'].mean():.3f} ({row['iou50'].min():.3f}) | "
                f"{row['hit']:.3f} | {row['idf1']:.3f} | {row['crossings']} / {row['counted']} / "
                f"{row['matched']}, {row['accuracy']:.2f} | "
                + " ".join(f"{v:.2f}" for v in row["per_second"])
                + f" | {' '.join(row['missed_by_second'])} |"
            )
    print()
    for params, per_clip in means.items():
        label = ", ".join(f"{k}={v!r}" for k, v in params) or "defaults"
        print(
            f"{label}: mean IoU-0.5 F over the clips {np.mean(per_clip):.3f}, "
            f"worst clip {min(per_clip):.3f}"
        )
    print(f"\n({time.perf_counter() - t0:.0f} s)", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
