"""How much one run's score depends on the frame it starts at, and an A/B test that is not
fooled by it.

    .venv/bin/python benchmarks/start_spread.py [--starts 8] [--set name=value ...]

On a crowded clip a run of the tracker is a chain of discrete decisions (which blob a track
takes, when a track is born, merged or let go), and starting it one frame later changes
enough of them to move its IoU-0.5 F by a few hundredths. A single run per clip therefore
cannot tell two settings apart when they differ by less. This runs the suite's real clips,
the MOT17-09 variants (10 fps, 640x360) and the synthetic street scene from each of the
first ``--starts`` frames, cold, and prints per clip the mean, spread and range of IoU-0.5 F
and the mean hit F, IDF1 and line counts' accuracy, for the defaults and, with ``--set``,
for a changed configuration (the same start frames: a paired comparison). The CDnet clips
(per-pixel truth, from their originals and their video) follow in a table of their own:
false tracks and all tracks summed over the starts, the mean false boxes per 100 frames
and share of truth regions found (:mod:`flowsentry_eval.nuisance`); a camera started with
cars in view sees their ghosts, which a run from frame 0 may not. Clips are read from
$FLOWSENTRY_DATA.
"""

from __future__ import annotations

import argparse
import sys
import time
from typing import Any

import cv2
import numpy as np
from flowsentry_eval.paths import data_dir
from flowsentry_eval.runner import setting
from flowsentry_eval.suite import VARIANTS, Job, SuiteClip, discover, load, run_jobs

from tracker import TrackerConfig

CLIPS = ("PETS09-S2L1", "MOT17-09", "synthetic street")
CHOSEN_VARIANTS = tuple(v for v in VARIANTS if v.clip == "MOT17-09")


Configs = list[tuple[tuple[str, Any], ...]]


def prepare(changes: list[tuple[str, Any]]) -> tuple[list[SuiteClip], list[str], Configs]:
    """The changes validated, OpenCV single-threaded (before the workers fork), the clips
    and the MOT17-09 variants loaded; their row names and the configurations to run (the
    defaults, then the changed one)."""
    TrackerConfig().replace(**dict(changes))  # validated before anything runs
    cv2.setNumThreads(1)
    clips = [c for c in discover(data_dir()) if c.name in CLIPS or c.cdnet is not None]
    names = load(clips, CHOSEN_VARIANTS)
    return clips, names, [()] + ([tuple(changes)] if changes else [])


def _accuracy(run: dict[str, Any]) -> float:
    """A run's line counts' accuracy (NaN where its clip has no crossings)."""
    acc = run.get("counting", {}).get("accuracy")
    return float("nan") if acc is None else float(acc)


def nuisance_rows(runs: list[dict[str, Any]], names: list[str], configs: Configs) -> list[str]:
    """The CDnet clips' table: per configuration, false tracks / tracks summed over the
    starts, mean false boxes per 100 frames, mean share of truth regions found."""
    out = [
        "| CDnet clip | " + " | ".join(str(dict(c)) if c else "defaults" for c in configs) + " |"
    ]
    out.append("|---|" + "---|" * len(configs))
    for n in names:
        cells = []
        for params in configs:
            nz = [
                r["nuisance"]
                for r in runs
                if r["clip"] == n and tuple(r["params"].items()) == params
            ]
            cells.append(
                f"false {sum(z['false_tracks'] for z in nz)} / {sum(z['tracks'] for z in nz)}, "
                f"{np.mean([z['false_boxes_per_100'] for z in nz]):.1f} false boxes / 100 "
                f"frames, found {np.mean([z['found'] for z in nz]):.3f}"
            )
        out.append(f"| {n} | " + " | ".join(cells) + " |")
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--starts", type=int, default=8, help="start frames 0 .. N-1 (>= 1)")
    ap.add_argument("--set", type=setting, action="append", default=[], dest="changes")
    args = ap.parse_args()
    if args.starts < 1:
        ap.error("--starts must be >= 1")
    t0 = time.perf_counter()
    clips, names, configs = prepare(args.changes)
    cdnet = [c.name for c in clips if c.cdnet is not None]
    jobs: list[Job] = [
        (n, "proposed", params, s) for n in names for params in configs for s in range(args.starts)
    ]
    runs = run_jobs(jobs, 2, "start frames")
    print(
        f"IoU-0.5 F over start frames 0-{args.starts - 1} (mean ± sd, min-max), hit F, "
        "IDF1 and counts (line counts' accuracy) means\n"
    )
    header = "| clip | defaults |" + (
        f" {dict(args.changes)} | difference |" if args.changes else ""
    )
    print(header)
    print("|---|---|" + ("---|---|" if args.changes else ""))
    for n in (n for n in names if n not in cdnet):
        cells, means, idf1s, counts = [], [], [], []
        for params in configs:
            mine = sorted(
                (r for r in runs if r["clip"] == n and tuple(r["params"].items()) == params),
                key=lambda r: int(r["start"]),
            )
            sel = [r["scores"][0] for r in mine]
            iou = np.array([s["iou50"]["f1"] for s in sel])
            hit = np.mean([s["hit"]["f1"] for s in sel])
            idf1 = np.array([s["idf1"] for s in sel])
            count = np.array([_accuracy(r) for r in mine])
            means.append(iou)
            idf1s.append(idf1)
            counts.append(count)
            spread = f"{iou.mean():.3f} ± {iou.std():.3f} ({iou.min():.3f}-{iou.max():.3f})"
            cells.append(
                f"{spread}, hit {hit:.3f}, IDF1 {idf1.mean():.3f}, counts {count.mean():.2f}"
            )
        if args.changes:
            d, di = means[1] - means[0], idf1s[1] - idf1s[0]
            cells.append(
                f"{d.mean():+.3f} (better at {int((d > 0).sum())} of {len(d)} starts); "
                f"IDF1 {di.mean():+.3f} (better at {int((di > 0).sum())}); "
                f"counts {counts[1].mean() - counts[0].mean():+.2f}"
            )
        print(f"| {n} | " + " | ".join(cells) + " |")
    print("\n" + "\n".join(nuisance_rows(runs, cdnet, configs)))
    print(f"\n({time.perf_counter() - t0:.0f} s)", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
