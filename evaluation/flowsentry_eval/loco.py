"""``python -m flowsentry_eval loco``: are the defaults chosen across clips? A leave-one-clip-out
check.

The tracker's main parameters are swept one at a time around the defaults (:data:`GRID`)
on every clip of the suite (real clips on their headline ground truth, and the synthetic
scenes; not the variants, which are the same people again). Then, for each clip, the
values are selected on the *other* clips (per parameter, the value with the best mean
IoU-0.5 F there, the others at their defaults) and that configuration is scored on the clip
left out, beside the defaults. The selection on all clips together is reported too: where
it differs from a default, the default was not chosen across clips.

A clip's score is the mean over runs started cold at :data:`STARTS` (fractions of the
clip): a run of this tracker on a crowded clip moves by a few hundredths when it starts a
frame later (MOT17-09: IoU-0.5 F 0.41-0.55 over its first 8 start frames), more than most
parameter changes do, and one run per clip would select on that noise.
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from tracker import TrackerConfig

from .suite import _LOADED, Job, discover, load, run_command, run_jobs

STARTS = (0.0, 0.2, 0.4)
# A value replaces a default only when its mean IoU-0.5 F is higher by more than this: the
# spread that remains between start frames after averaging three of them.
MARGIN = 0.005
GRID: dict[str, tuple[Any, ...]] = {
    "distance_threshold_px": (2.0, 3.0, 4.0, 6.0),
    "window_frames": (5, 10, 20),
    "estimation_frames": (5, 10, 20, 40),
    "track_min_moving_frames": (2, 3, 5),
    "min_object_area_fraction": (2e-4, 4e-4, 6e-4, 8e-4),
    "processing_width_px": (320, 384, 480),
    "foreground_close_fraction": (0.025, 0.035, 0.05, 0.07),
    "foreground_gain_compensation": (False, True),
}


Params = tuple[tuple[str, Any], ...]


def _f(run: dict[str, Any]) -> float:
    return float(run["scores"][0]["iou50"]["f1"])


def _scored(runs: list[dict[str, Any]]) -> dict[tuple[str, Params], float]:
    """``{(clip, params): mean IoU-0.5 F over its starts}``."""
    acc: dict[tuple[str, Params], list[float]] = {}
    for r in runs:
        acc.setdefault((r["clip"], tuple(sorted(r["params"].items()))), []).append(_f(r))
    return {k: float(np.mean(v)) for k, v in acc.items()}


def select(scores: dict[tuple[str, Any], dict[str, float]], clips: list[str]) -> dict[str, Any]:
    """Per parameter, the value with the best mean IoU-0.5 F over ``clips`` (``scores``:
    ``{(parameter, value): {clip: F}}``); the default stays unless another value beats it
    by more than :data:`MARGIN`."""
    defaults = TrackerConfig().to_dict()
    chosen: dict[str, Any] = {}
    for param, values in GRID.items():

        def mean(v: Any, param: str = param) -> float:
            return float(np.mean([scores[(param, v)][c] for c in clips]))

        best = max(values, key=mean)
        keep = mean(best) - mean(defaults[param]) <= MARGIN
        chosen[param] = defaults[param] if keep else best
    return chosen


def _held_out(
    scores: dict[tuple[str, Any], dict[str, float]],
    clips: list[str],
    by_job: dict[tuple[str, Params], float],
    length: dict[str, int],
    workers: int,
) -> list[dict[str, Any]]:
    """For each clip, the values selected on the others, and their score on it (run only
    where the selection is not the defaults)."""
    defaults = TrackerConfig().to_dict()
    changed: dict[str, Params] = {}
    for c in clips:
        chosen = select(scores, [o for o in clips if o != c])
        changed[c] = tuple(sorted((p, v) for p, v in chosen.items() if v != defaults[p]))
    jobs: list[Job] = [
        (c, "proposed", ch, int(s * length[c])) for c, ch in changed.items() if ch for s in STARTS
    ]
    held = _scored(run_jobs(jobs, workers, "loco held-out")) if jobs else {}
    rows = [
        {
            "clip": c,
            "chosen": dict(ch),
            "default_f": by_job[(c, ())],
            "selected_f": held.get((c, ch), by_job[(c, ())]),
        }
        for c, ch in changed.items()
    ]
    return rows


def run_loco(data: Path, workers: int) -> dict[str, Any]:
    cv2.setNumThreads(1)
    found = [c for c in discover(data, "basic") if c.cdnet is None]
    clips = load(found, variants=())
    length = {c: len(_LOADED.clips[c][0].frames) for c in clips}
    defaults = TrackerConfig().to_dict()
    configs = list(
        dict.fromkeys(  # the defaults once
            ((p, v),) if v != defaults[p] else () for p, values in GRID.items() for v in values
        )
    )
    jobs: list[Job] = [
        (c, "proposed", params, int(s * length[c]))
        for c in clips
        for params in configs
        for s in STARTS
    ]
    by_job = _scored(run_jobs(jobs, workers, "loco sweep"))
    scores: dict[tuple[str, Any], dict[str, float]] = {}
    for p, values in GRID.items():
        for v in values:
            key = ((p, v),) if v != defaults[p] else ()
            scores[(p, v)] = {c: by_job[(c, key)] for c in clips}
    rows = _held_out(scores, clips, by_job, length, workers)
    everywhere = select(scores, clips)
    return {
        "grid": {p: list(v) for p, v in GRID.items()},
        "scores": [
            {"param": p, "value": v, "f": scores[(p, v)]}
            for p, values in GRID.items()
            for v in values
        ],
        "starts": list(STARTS),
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
    doc = run_command(data, run_loco, workers)
    if doc is None:
        return 2
    print("\n".join(markdown(doc)))
    print(f"({doc['elapsed_s']:.0f} s)", file=sys.stderr)
    return 0
