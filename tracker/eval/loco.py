"""``python -m tracker.eval loco``: are the defaults chosen across clips? A leave-one-clip-out
check.

The tracker's main parameters are swept one at a time around the defaults (:data:`GRID`)
on every clip of the suite (real clips on their headline ground truth, and the synthetic
scenes; not the variants, which are the same people again). Then, for each clip, the
values are selected on the *other* clips (per parameter, the value with the best mean
IoU-0.5 F there, the others at their defaults) and that configuration is scored on the clip
left out, beside the defaults. The selection on all clips together is reported too: where
it differs from a default, the default was not chosen across clips.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from ..config import TrackerConfig
from .suite import Job, discover, load, run_jobs

GRID: dict[str, tuple[Any, ...]] = {
    "distance_threshold_px": (2.0, 3.0, 4.0, 6.0),
    "window_frames": (5, 10, 20),
    "estimation_frames": (5, 10, 20, 40),
    "track_min_moving_frames": (2, 3, 5),
    "min_object_area_fraction": (2e-4, 4e-4, 8e-4),
    "processing_width_px": (320, 384, 480),
}


def _f(run: dict[str, Any]) -> float:
    return float(run["scores"][0]["iou50"]["f1"])


def select(scores: dict[tuple[str, Any], dict[str, float]], clips: list[str]) -> dict[str, Any]:
    """Per parameter, the value with the best mean IoU-0.5 F over ``clips`` (``scores``:
    ``{(parameter, value): {clip: F}}``); the default wins ties."""
    defaults = TrackerConfig().to_dict()
    chosen: dict[str, Any] = {}
    for param, values in GRID.items():

        def mean(v: Any, param: str = param) -> float:
            return float(np.mean([scores[(param, v)][c] for c in clips]))

        best = max(values, key=lambda v: (round(mean(v), 4), v == defaults[param]))
        chosen[param] = best
    return chosen


def run_loco(data: Path, workers: int) -> dict[str, Any]:
    cv2.setNumThreads(1)
    clips = [c.name for c in discover(data)]
    load(discover(data), variants=())
    defaults = TrackerConfig().to_dict()
    jobs: list[Job] = [
        (c, "proposed", ((p, v),) if v != defaults[p] else ())
        for c in clips
        for p, values in GRID.items()
        for v in values
    ]
    jobs = list(dict.fromkeys(jobs))  # the defaults once per clip
    runs = run_jobs(jobs, workers, "loco sweep")
    by_job = {(r["clip"], tuple(sorted(r["params"].items()))): _f(r) for r in runs}
    scores: dict[tuple[str, Any], dict[str, float]] = {}
    for p, values in GRID.items():
        for v in values:
            key = ((p, v),) if v != defaults[p] else ()
            scores[(p, v)] = {c: by_job[(c, key)] for c in clips}
    rows = []
    held_jobs: list[Job] = []
    for c in clips:
        chosen = select(scores, [o for o in clips if o != c])
        changed = tuple(sorted((p, v) for p, v in chosen.items() if v != defaults[p]))
        rows.append({"clip": c, "chosen": dict(changed), "default_f": by_job[(c, ())]})
        if changed:
            held_jobs.append((c, "proposed", changed))
    held = {r["clip"]: _f(r) for r in run_jobs(held_jobs, workers, "loco held-out")}
    for r in rows:
        r["selected_f"] = held.get(r["clip"], r["default_f"])
    everywhere = select(scores, clips)
    return {
        "grid": {p: list(v) for p, v in GRID.items()},
        "scores": [
            {"param": p, "value": v, "f": scores[(p, v)]}
            for p, values in GRID.items()
            for v in values
        ],
        "rows": rows,
        "selected_on_all": everywhere,
        "defaults": {p: defaults[p] for p in GRID},
    }


def markdown(doc: dict[str, Any]) -> list[str]:
    rows = doc["rows"]
    clips = [r["clip"] for r in rows]
    lines = [
        "| held-out clip | values selected on the other clips (where not the default) | "
        "IoU-0.5 F, defaults | IoU-0.5 F, selected on the others |",
        "|---|---|---|---|",
    ]
    for r in rows:
        chosen = ", ".join(f"`{p}` {v}" for p, v in r["chosen"].items()) or "the defaults"
        lines.append(f"| {r['clip']} | {chosen} | {r['default_f']:.3f} | {r['selected_f']:.3f} |")
    same = [p for p, v in doc["selected_on_all"].items() if v == doc["defaults"][p]]
    differ = {p: v for p, v in doc["selected_on_all"].items() if v != doc["defaults"][p]}
    lines += [
        "",
        f"Selected on all {len(clips)} clips: the defaults for {', '.join(f'`{p}`' for p in same)}"
        + (
            "; " + ", ".join(f"`{p}` {v} (default {doc['defaults'][p]})" for p, v in differ.items())
            if differ
            else ""
        )
        + ".",
        "",
        "The sweep (IoU-0.5 F per clip; one parameter changed at a time):",
        "",
        "| parameter | value | " + " | ".join(clips) + " | mean |",
        "|---|---|" + "---|" * len(clips) + "---|",
    ]
    for s in doc["scores"]:
        fs = [s["f"][c] for c in clips]
        mark = " (default)" if s["value"] == doc["defaults"][s["param"]] else ""
        lines.append(
            f"| `{s['param']}` | {s['value']}{mark} | "
            + " | ".join(f"{f:.3f}" for f in fs)
            + f" | {np.mean(fs):.3f} |"
        )
    return lines


def main(data: Path, workers: int) -> int:
    if not data.is_dir():
        print(f"error: data folder {data} not found", file=sys.stderr)
        return 2
    t0 = time.perf_counter()
    try:
        doc = run_loco(data, workers)
    except (ValueError, OSError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print("\n".join(markdown(doc)))
    print(f"({time.perf_counter() - t0:.0f} s)", file=sys.stderr)
    return 0
