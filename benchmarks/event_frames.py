"""How many frames a track should be reported in before it makes an event.

    .venv/bin/python benchmarks/event_frames.py [--frames 1,3,5,8] [--starts 8] [--set k=v ...]

The service starts an object's event once its track has been reported in
``FLOWSENTRY_EVENT_MIN_FRAMES`` frames (:class:`service.events.Events`); a shorter track
makes none. This runs the tracker's defaults (with ``--set``, that configuration) once on
every clip with ground-truth boxes from frame 0 (the real clips, their variants, the
synthetic and the 40 random scenes) and from each of the first ``--starts`` frames on the
CDnet clips, then on the nuisance scenes without walkers, and counts for each N of
``--frames`` the tracks reported in at least N frames: on the people clips those on
nobody (no box of the track at IoU >= 0.5 with a person) and the people with an event
(matched by such a track); on the clips with per-pixel truth the false ones
(:func:`flowsentry_eval.nuisance.box_is_false`, the suite's rule) among all. The table is
docs/service.md's ("Five frames before an event"). Clips from $FLOWSENTRY_DATA.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections import Counter, defaultdict
from typing import Any

import cv2
from flowsentry_eval.nuisance import box_is_false
from flowsentry_eval.paths import data_dir
from flowsentry_eval.runner import make_method, pool_map, setting
from flowsentry_eval.suite import NUISANCE_SCENES, clip_has_boxes, discover, load, row_clips

from tracker import TrackerConfig, boxes

Life = tuple[int, frozenset[int], bool]  # frames reported, people matched, false (pixel truth)
Job = tuple[str, int, tuple[tuple[str, Any], ...]]  # row, start frame, settings changed


def _lives(job: Job) -> tuple[str, list[Life]]:
    """Every track of one run: how long it was reported, whom it matched, whether false."""
    cv2.setNumThreads(1)
    name, start, changes = job
    clips, labels = row_clips(name)
    gt = clips[-1].gt if clip_has_boxes(clips) else {}  # the full truth
    tracker = make_method("proposed", dict(changes))
    tracker.reset()
    frames: Counter[int] = Counter()
    scored: Counter[int] = Counter()  # frames its box was scored on the pixel truth
    false: Counter[int] = Counter()
    people: defaultdict[int, set[int]] = defaultdict(set)
    for f in range(start, len(clips[0].frames)):
        for t in tracker.step(clips[0].frames[f]).tracks:
            frames[t.id] += 1
            scores = [(boxes.iou(t.box, box), gid) for gid, box in gt.get(f, [])]
            if scores and max(scores)[0] >= 0.5:
                people[t.id].add(max(scores)[1])
            verdict = None if labels is None else box_is_false(labels[f], t.box)
            if verdict is not None:
                scored[t.id] += 1
                false[t.id] += int(verdict)
    return name, [(n, frozenset(people[i]), 2 * false[i] > scored[i]) for i, n in frames.items()]


def _count(lives: list[Life], n: int, false: bool | None) -> int:
    """The tracks reported in at least ``n`` frames (only the false ones, or the true)."""
    return sum(1 for k, _, b in lives if k >= n and (false is None or b == false))


def _people_cell(runs: list[list[Life]], n: int) -> str:
    """Tracks on nobody and people with an event (of those any track matched), summed over
    the runs of a row, for events after ``n`` reported frames."""
    nobody = sum(1 for lives in runs for k, p, _ in lives if k >= n and not p)
    found = sum(len(set().union(*(p for k, p, _ in lives if k >= n))) for lives in runs)
    everyone = sum(len(set().union(*(p for _, p, _ in lives))) for lives in runs)
    return f"{nobody} on nobody; {found} / {everyone}"


def _frame_counts(text: str) -> list[int]:
    """``--frames``: comma-separated frame counts, each at least 1."""
    try:
        ns = [int(v) for v in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a list of whole numbers: {text!r}") from None
    if min(ns) < 1:
        raise argparse.ArgumentTypeError(f"a track is reported in at least 1 frame: {text!r}")
    return ns


def _group(name: str) -> str:
    if name.startswith("random"):
        return "40 random scenes"
    return name


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument(
        "--frames", type=_frame_counts, default=[1, 3, 5, 8], help="the Ns, comma-separated"
    )
    ap.add_argument("--starts", type=int, default=8, help="start frames of the CDnet clips")
    ap.add_argument("--set", type=setting, action="append", default=[], dest="changes")
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args()
    TrackerConfig().replace(**dict(args.changes))  # validated before anything runs
    ns: list[int] = args.frames
    changes = tuple(args.changes)
    cv2.setNumThreads(1)  # before the workers fork (flowsentry_eval.runner.pool_map)
    t0 = time.perf_counter()
    names = load(discover(data_dir()))
    people = [n for n in names if clip_has_boxes(row_clips(n)[0])]
    cdnet = [n for n in names if n.startswith("CDnet")]
    alone = [n for n in names if n in NUISANCE_SCENES and "walkers" not in n]
    jobs = [(n, 0, changes) for n in people + alone]
    jobs += [(n, s, changes) for n in cdnet for s in range(args.starts)]
    runs: defaultdict[str, list[list[Life]]] = defaultdict(list)  # row -> runs
    for name, lives in pool_map(_lives, jobs, args.workers, "event frames"):
        runs[_group(name)].append(lives)
    head = " | ".join(f"N = {n}" for n in ns)
    which = ", ".join(f"`{k}` {v}" for k, v in changes) or "the defaults"
    print(f"\nTracks with an event after N reported frames, {which}:\n\n| clip | {head} |")
    print("|---" * (len(ns) + 1) + "|")
    for name in dict.fromkeys(_group(n) for n in people):
        print(f"| {name} | " + " | ".join(_people_cell(runs[name], n) for n in ns) + " |")
    for name in cdnet + alone:
        lives = [life for run in runs[name] for life in run]
        cells = [f"{_count(lives, n, True)} / {_count(lives, n, None)}" for n in ns]
        over = f", over start frames 0-{args.starts - 1}" if name in cdnet else ""
        print(f"| {name}{over}: false / all | " + " | ".join(cells) + " |")
    print(f"\n({time.perf_counter() - t0:.0f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
