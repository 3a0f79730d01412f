"""A change scored on many random scenes, the suite's and ones it does not hold, paired.

    .venv/bin/python benchmarks/random_scenes.py [--seeds 0-39] [--set name=value ...]

Runs the tracker from frame 0 on the random scenes drawn from the seeds given (``A-B``,
both included; the suite holds 0-39, so ``--seeds 40-119`` are 80 scenes no choice was
made on: ``tracker.synth.random_scene`` draws any seed), with the defaults and, with
``--set``, the changed configuration, each scene run the same way as its row of
``python -m flowsentry_eval suite``. Prints per configuration the mean and the worst tenth
(the mean of the lowest tenth of the scenes) of IoU-0.5 F, precision, recall, hit F, IDF1
and the line counts' accuracy (scenes whose truth crosses no line left out), the crossings
matched one to one pooled over the scenes (recall and precision: the accuracy nets a
missed crossing against a false one, this does not), and with a
change the scenes it makes better and worse by more than ``MARGIN`` in IoU-0.5 F, with
the most changed scenes. 40 scenes take about 70 s on two cores, per configuration.

The mean over 40 scenes moves by about 0.03 when the scenes are drawn again
(``docs/tracker.md``, "The synthetic truth"): a change that wins the suite's 40 by less is
checked on the held-out seeds before it is believed.
"""

from __future__ import annotations

import argparse
import re
import sys
import time
from typing import Any

import cv2
import numpy as np
from flowsentry_eval.runner import setting
from flowsentry_eval.suite import RANDOM_SEEDS, Job, random_name, run_jobs

from tracker import TrackerConfig

MARGIN = 0.01
MEASURES = {
    "IoU-0.5 F": "f",
    "P": "p",
    "R": "r",
    "hit F": "hit",
    "IDF1": "idf1",
    "line counts": "counts",
}


def seeds(text: str) -> range:
    """``A-B`` (both included) or one seed, as an ``argparse`` type."""
    m = re.fullmatch(r"(\d+)(?:-(\d+))?", text)
    if not m or (m.group(2) and int(m.group(2)) < int(m.group(1))):
        raise argparse.ArgumentTypeError(f"expected seeds as A-B (A <= B) or A, got {text!r}")
    first = int(m.group(1))
    return range(first, int(m.group(2) or first) + 1)


def scores(run: dict[str, Any]) -> dict[str, float | None]:
    s, counted = run["scores"][0], run.get("counting", {})
    return {
        # the crossings: true ones, the tracker's, and those paired one to one
        "crossings": counted.get("crossings", 0),
        "counted": counted.get("counted", 0),
        "matched": counted.get("matched", 0),
        "f": s["iou50"]["f1"],
        "p": s["iou50"]["precision"],
        "r": s["iou50"]["recall"],
        "hit": s["hit"]["f1"],
        "idf1": s["idf1"],
        "counts": counted.get("accuracy"),
    }


def mean_and_worst(values: list[float | None]) -> str:
    v = sorted(x for x in values if x is not None)
    if not v:
        return "—"
    tenth = v[: max(len(v) // 10, 1)]
    return f"{np.mean(v):.3f} ({np.mean(tenth):.3f})"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seeds", type=seeds, default=range(RANDOM_SEEDS), help="A-B, both included")
    ap.add_argument("--set", type=setting, action="append", default=[], dest="changes")
    args = ap.parse_args()
    TrackerConfig().replace(**dict(args.changes))  # validated before anything runs
    cv2.setNumThreads(1)  # before the workers fork
    t0 = time.perf_counter()
    configs = [()] + ([tuple(args.changes)] if args.changes else [])
    names = [random_name(s) for s in args.seeds]
    jobs: list[Job] = [(n, "proposed", c, 0) for c in configs for n in names]
    runs = run_jobs(jobs, 2, "random scenes")
    by: dict[tuple[Any, ...], dict[str, dict[str, float | None]]] = {c: {} for c in configs}
    for r in runs:
        by[tuple(r["params"].items())][r["clip"]] = scores(r)
    print(
        f"\n{len(names)} random scenes, seeds {args.seeds.start}-{args.seeds.stop - 1}, "
        "from frame 0: mean (worst tenth)\n"
    )
    print("| configuration | " + " | ".join(MEASURES) + " |")
    print("|---|" + "---|" * len(MEASURES))
    for c in configs:
        cells = [mean_and_worst([by[c][n][k] for n in names]) for k in MEASURES.values()]
        print(f"| {dict(c) if c else 'defaults'} | " + " | ".join(cells) + " |")
    for c in configs:
        n_true, n_counted, n_matched = (
            int(sum(by[c][n][k] or 0 for n in names)) for k in ("crossings", "counted", "matched")
        )
        print(
            f"\n{dict(c) if c else 'defaults'}: crossings matched one to one, pooled: "
            f"recall {n_matched / max(n_true, 1):.3f} ({n_matched} of {n_true} true ones), "
            f"precision {n_matched / max(n_counted, 1):.3f} (of {n_counted} counted)"
        )
    if args.changes:
        base, new = by[()], by[configs[1]]
        delta = {n: float(new[n]["f"] or 0) - float(base[n]["f"] or 0) for n in names}
        better = sorted((n for n in names if delta[n] > MARGIN), key=lambda n: -delta[n])
        worse = sorted((n for n in names if delta[n] < -MARGIN), key=lambda n: delta[n])
        print(
            f"\nIoU-0.5 F better by more than {MARGIN} on {len(better)} scenes, worse on "
            f"{len(worse)}"
        )
        for label, group in (("better", better[:5]), ("worse", worse[:5])):
            shown = ", ".join(f"{n} {base[n]['f']:.3f} -> {new[n]['f']:.3f}" for n in group)
            print(f"most {label}: {shown or 'none'}")
    print(f"\n({time.perf_counter() - t0:.0f} s)", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
