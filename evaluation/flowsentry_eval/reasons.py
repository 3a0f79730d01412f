"""What the per-reason benchmarks share (``benchmarks/count_errors.py``, ``box_errors.py``):
their command line, their run over the suite's clips, and the rows their tables sum into."""

from __future__ import annotations

import argparse
import sys
import time
from collections import Counter
from collections.abc import Callable
from typing import Any

import cv2

from tracker import TrackerConfig

from .paths import data_dir
from .runner import pool_map, setting
from .suite import NUISANCE_SCENES, RANDOM_SCENES, RANDOM_SEEDS, SCENES, discover, load

Changes = tuple[tuple[str, Any], ...]
"""``--set`` settings, as ``(name, value)`` pairs."""
ClipRun = Callable[[tuple[str, Changes]], tuple[str, Counter[str] | None]]
"""One clip's counts by reason (None: the clip has nothing of that kind to sort)."""


def summed_row(name: str) -> str:
    """The table row a clip is summed into: the real clips and the variants one by one,
    the synthetic and nuisance scenes together, the random scenes together."""
    if name in RANDOM_SCENES:
        return f"{RANDOM_SEEDS} random scenes"
    if name in SCENES or name in NUISANCE_SCENES:
        return "synthetic and nuisance scenes with walkers"
    return name


def run_by_reason(
    run: ClipRun, doc: str, label: str, needs: str
) -> tuple[dict[str, Counter[str]], str, float]:
    """A per-reason benchmark's command line (``--set name=value ...``, ``--only TEXT``,
    ``--workers N``; ``doc``'s first paragraph its description) and its run: ``run`` on
    every clip of the suite but CDnet's, in a pool of workers (progress as ``label``).
    Returns the counts summed into the tables' rows (:func:`summed_row`, in the suite's
    order), the settings in words and the seconds it took; exits with an error when no
    clip with ground-truth ``needs`` (boxes, tracks) matches ``--only``."""
    ap = argparse.ArgumentParser(description=doc.split("\n\n")[0])
    ap.add_argument("--set", type=setting, action="append", default=[], dest="changes")
    ap.add_argument("--only", default="", help="only the rows whose name holds this text")
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args()
    TrackerConfig().replace(**dict(args.changes))  # validated before anything runs
    cv2.setNumThreads(1)  # before the workers fork (flowsentry_eval.runner.pool_map)
    t0 = time.perf_counter()
    clips = [c for c in discover(data_dir()) if c.cdnet is None]
    names = [n for n in load(clips) if args.only in n]
    jobs = [(n, tuple(args.changes)) for n in names]
    results = dict((n, c) for n, c in pool_map(run, jobs, args.workers, label) if c)
    if not results:
        print(f"error: no clip with ground-truth {needs} matches {args.only!r}", file=sys.stderr)
        raise SystemExit(2)
    rows: dict[str, Counter[str]] = {}
    for name in names:
        if name in results:
            rows.setdefault(summed_row(name), Counter()).update(results[name])
    changed = ", ".join(f"`{k}` {v}" for k, v in args.changes) or "the defaults"
    return rows, changed, time.perf_counter() - t0
