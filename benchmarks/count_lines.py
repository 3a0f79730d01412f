"""Counts on many lines per clip, settings side by side: the figures behind the box's place.

    .venv/bin/python benchmarks/count_lines.py [--config "name=value,name=value" ...]
        [--only TEXT] [--workers N]

Runs the tracker from frame 0 on every clip of the suite with ground-truth tracks (the real
clips and their variants, the synthetic and nuisance scenes with walkers, the random
scenes; ``--only`` keeps the clips whose name holds TEXT), once per ``--config`` (a comma-
separated list of TrackerConfig settings; none given, or an empty one: the defaults), and
counts every line of the 0.05 grid (:data:`flowsentry_eval.counting.GRID`, vertical and
horizontal) that the truth crosses at least ``MIN_CROSSINGS`` times, two ways:

* **boxes alone**: the reported boxes and the truth's both with PAPER.md's rule as written
  (:func:`flowsentry_eval.counting.plain_line`: no dead band, no second estimate of the
  feet, no origin), as whoever takes the boxes and counts them does;
* **the product's rule**: the service's band and second estimate of the feet and the
  tracks' origins, against the truth with its own band (``counting.truth_line``).

A clip's accuracy is 1 - (|d in| + |d out|) / crossings summed over its lines. Printed per
setting: the boxes-alone mean over the clips, the random scenes' worst tenth, the worst
clip, the share of true crossings paired one by one, the accuracy pooled over the clips'
vertical lines and over their horizontal ones (errors and crossings summed), the
product's mean, IoU-0.5 F (the
random scenes' mean and worst tenth, PETS09, MOT17-09 on its full truth) and the real
clips' boxes-alone accuracy; then, with two settings or more, which one each
leave-one-clip-out selection picks (the best boxes-alone mean on the other clips).
Clips from $FLOWSENTRY_DATA. Many more lines than the suite's one or two a clip: a
setting's effect on counts is measured on hundreds of crossings, not tens.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections import Counter
from dataclasses import dataclass

import cv2
import numpy as np
from flowsentry_eval import counting
from flowsentry_eval.metrics import TrackedBox, evaluate
from flowsentry_eval.paths import data_dir
from flowsentry_eval.reasons import Changes
from flowsentry_eval.runner import make_method, pool_map, setting
from flowsentry_eval.suite import RANDOM_SCENES, clip_has_boxes, discover, load, row_clips

from tracker import TrackerConfig
from tracker.counting import Counts, Line, count_tracks

MIN_CROSSINGS = 2  # a grid line is counted where the truth crosses it this often (boxes alone)
REAL = ("PETS09-S2L1", "MOT17-09")


@dataclass(frozen=True)
class ClipCounts:
    """One clip under one setting: crossings and errors summed over its lines."""

    clip: str
    changes: Changes
    crossings: int  # true crossings, boxes alone
    errors: int  # |d in| + |d out|, boxes alone
    paired: int  # true crossings paired one by one with the tracker's, boxes alone
    vertical_crossings: int  # of ``crossings``, those of the vertical lines
    vertical_errors: int
    product_crossings: int
    product_errors: int
    f1: float  # IoU-0.5 F

    @property
    def accuracy(self) -> float:
        return 1.0 - self.errors / self.crossings

    @property
    def product_accuracy(self) -> float:
        return 1.0 - self.product_errors / max(self.product_crossings, 1)


COUNTED = (
    "crossings",
    "errors",
    "paired",
    "vertical_crossings",
    "vertical_errors",
    "product_crossings",
    "product_errors",
)


def grid_lines(truth: counting.Tracks, width: int, height: int) -> list[tuple[Line, Counts]]:
    """Every grid line the truth crosses at least ``MIN_CROSSINGS`` times, boxes alone,
    with the truth's counts there."""
    out = []
    for kind in ("v", "h"):
        for v in counting.GRID:
            line = counting.grid_line(kind, v)
            c = count_tracks(truth, counting.plain_line(line), width, height)
            if c.into + c.out >= MIN_CROSSINGS:
                out.append((line, c))
    return out


def run(job: tuple[str, Changes]) -> ClipCounts | None:
    """One clip under one setting (None: no ground-truth tracks, or no line crossed)."""
    cv2.setNumThreads(1)
    name, changes = job
    clips, _ = row_clips(name)
    if not clip_has_boxes(clips):
        return None
    tracker = make_method("proposed", dict(changes))
    tracker.reset()
    per_frame, origins = counting.reported(tracker.step, enumerate(clips[0].frames))
    pred = counting.tracks_of({i: [(t.id, t.box) for t in now] for i, now in per_frame.items()})
    truth = counting.tracks_of(clips[-1].gt)
    w, h = clips[0].size
    lines = grid_lines(truth, w, h)
    if not lines:
        return None
    sums: Counter[str] = Counter(dict.fromkeys(COUNTED, 0))  # zeros: every field is given
    for line, t in lines:
        p = count_tracks(pred, counting.plain_line(line), w, h)
        sums["crossings"] += t.into + t.out
        sums["errors"] += counting.errors(t, p)
        if line.name.startswith("v"):
            sums["vertical_crossings"] += t.into + t.out
            sums["vertical_errors"] += counting.errors(t, p)
        sums["paired"] += counting.matched(t, p)
        t = count_tracks(truth, counting.truth_line(line), w, h)
        p = count_tracks(pred, line, w, h, origins)
        sums["product_crossings"] += t.into + t.out
        sums["product_errors"] += counting.errors(t, p)
    boxes = {i: [TrackedBox(t.box, t.id) for t in now] for i, now in per_frame.items()}
    ev = evaluate(clips[-1].gt, boxes, list(range(len(clips[0].frames))), with_ids=True)
    return ClipCounts(name, changes, f1=float(ev.iou50.f1), **sums)


def _worst_tenth(values: list[float]) -> float:
    values = sorted(values)
    return float(np.mean(values[: max(len(values) // 10, 1)]))


def _pooled(errors: int, crossings: int) -> str:
    return f"{1.0 - errors / crossings:.3f}" if crossings else "—"


def row(label: str, runs: list[ClipCounts]) -> str:
    """One setting's row of the table."""
    by = {r.clip: r for r in runs}
    rnd = [r for r in runs if r.clip in RANDOM_SCENES]
    worst = min(runs, key=lambda r: r.accuracy)
    cells = [
        label,
        f"{np.mean([r.accuracy for r in runs]):.3f}",
        f"{_worst_tenth([r.accuracy for r in rnd]):.3f}" if rnd else "—",
        f"{worst.clip}, {worst.accuracy:.2f}",
        f"{sum(r.paired for r in runs) / sum(r.crossings for r in runs):.3f}",
        _pooled(sum(r.vertical_errors for r in runs), sum(r.vertical_crossings for r in runs)),
        _pooled(
            sum(r.errors - r.vertical_errors for r in runs),
            sum(r.crossings - r.vertical_crossings for r in runs),
        ),
        f"{np.mean([r.product_accuracy for r in runs]):.3f}",
        (
            f"{np.mean([r.f1 for r in rnd]):.3f} ({_worst_tenth([r.f1 for r in rnd]):.3f})"
            if rnd
            else "—"
        ),
    ]
    cells += [f"{by[n].f1:.3f}, {by[n].accuracy:.2f}" if n in by else "—" for n in REAL]
    return "| " + " | ".join(cells) + " |"


def leave_one_out(runs: dict[Changes, list[ClipCounts]], labels: dict[Changes, str]) -> str:
    """Which setting each leave-one-clip-out selection picks (best boxes-alone mean on the
    other clips), as ``label: times`` in the settings' order."""
    clips = sorted({r.clip for rs in runs.values() for r in rs})
    acc = {c: {r.clip: r.accuracy for r in rs} for c, rs in runs.items()}
    picks: Counter[Changes] = Counter()
    for out in clips:
        picks[max(runs, key=lambda c: np.mean([a for n, a in acc[c].items() if n != out]))] += 1
    return ", ".join(f"{labels[c]}: {picks[c]} of {len(clips)}" for c in runs)


def _config(text: str) -> Changes:
    """``--config``: comma-separated ``name=value`` settings (an ``argparse`` type),
    validated by the config."""
    changes = tuple(setting(kv.strip()) for kv in text.split(",") if kv.strip())
    try:
        TrackerConfig().replace(**dict(changes))
    except (TypeError, ValueError) as e:
        raise argparse.ArgumentTypeError(f"{text!r}: {e}") from None
    return changes


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--config", type=_config, action="append", dest="configs")
    ap.add_argument("--only", default="", help="only the clips whose name holds this text")
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args()
    configs: list[Changes] = list(dict.fromkeys(args.configs or [()]))
    cv2.setNumThreads(1)  # before the workers fork (flowsentry_eval.runner.pool_map)
    t0 = time.perf_counter()
    clips = [c for c in discover(data_dir()) if c.cdnet is None]
    names = [n for n in load(clips) if args.only in n]
    jobs = [(n, c) for c in configs for n in names]
    results = [r for r in pool_map(run, jobs, args.workers, "count lines") if r]
    if not results:
        print(f"error: no clip with ground-truth tracks matches {args.only!r}", file=sys.stderr)
        return 2
    runs = {c: [r for r in results if r.changes == c] for c in configs}
    labels = {c: ", ".join(f"`{k}` {v}" for k, v in c) or "the defaults" for c in configs}
    head = [
        "setting",
        "boxes alone: mean",
        "random worst tenth",
        "worst clip",
        "crossings paired",
        "vertical lines, pooled",
        "horizontal lines, pooled",
        "product's rule: mean",
        "IoU-0.5 F random (worst tenth)",
        *(f"{n}: F, boxes alone" for n in REAL),
    ]
    n_clips = len({r.clip for r in results})
    print(f"\nEvery grid line the truth crosses >= {MIN_CROSSINGS} times, {n_clips} clips:\n")
    print("| " + " | ".join(head) + " |\n" + "|---" * len(head) + "|")
    for c in configs:
        print(row(labels[c], runs[c]))
    if len(configs) > 1:
        print(f"\nLeave one clip out, the setting picked: {leave_one_out(runs, labels)}")
    print(f"\n({time.perf_counter() - t0:.0f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
