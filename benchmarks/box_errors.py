"""Where the boxes go wrong: each false box and each missed person given its kind.

    .venv/bin/python benchmarks/box_errors.py [--set name=value ...] [--only TEXT]

Runs the tracker (the defaults, or with ``--set`` that configuration) from frame 0 on every
clip of the suite with ground-truth boxes (the real clips, their variants, the synthetic,
nuisance and random scenes; ``--only`` keeps the rows whose name holds TEXT), pairs its
boxes with the truth frame by frame as the suite's IoU-0.5 F does
(:func:`flowsentry_eval.metrics.match`), and sorts what is not paired:

* a **false box** (one of the tracker's, paired with no truth box) is over **nothing** (IoU
  under 0.1 with every truth box), a **group** (the centres of two or more truth boxes
  inside it, each box at least half inside), a **piece** (under ``PIECE_AREA`` of the area
  of the truth box it overlaps most and ``PIECE_INSIDE`` of it inside that box: the top,
  the middle or the bottom of a person by where its centre lies), **too large** (over
  ``LARGE_AREA`` times that box's area) or **misplaced** (the rest: the size about right,
  the place off); the table also counts those held by the estimator (state
  ``estimated``: no point of the track moving);
* a **missed person** (a truth box paired with no box) is **in a group's box** (its centre
  inside a box that holds another truth box's centre too), **under a box that does not
  fit** (IoU 0.1-0.5 with one) or has **no box** near.

Prints two tables, false boxes and missed people: the real clips and their variants one by
one, the synthetic and the nuisance scenes with walkers together, the 40 random scenes
together. Clips from $FLOWSENTRY_DATA.
"""

from __future__ import annotations

import sys
from collections import Counter
from collections.abc import Sequence

import cv2
from flowsentry_eval.metrics import match
from flowsentry_eval.reasons import Changes, run_by_reason
from flowsentry_eval.runner import make_method
from flowsentry_eval.suite import clip_has_boxes, row_clips

from tracker import Box, boxes

PIECE_AREA = 0.6  # of the truth box's area: smaller is a piece ...
PIECE_INSIDE = 0.6  # ... when this share of it lies inside that box
PIECE_MIDDLE = 0.1  # of the truth box's height: a piece's centre this near its centre
LARGE_AREA = 1.6  # of the truth box's area: larger is too large
FALSE = (
    "nothing",
    "group",
    "piece, top",
    "piece, middle",
    "piece, bottom",
    "too large",
    "misplaced",
)
MISSED = ("in a group's box", "under a box that does not fit", "no box")
HELD = "held by the estimator"  # a count beside the false boxes' kinds


def _centre_in(person: Box, box: Box) -> bool:
    """Whether ``person``'s centre lies inside ``box``."""
    x, y = boxes.centre(person)
    return box[0] <= x <= box[2] and box[1] <= y <= box[3]


def _holds(box: Box, person: Box) -> bool:
    """Whether ``person``'s centre is inside ``box`` and at least half of it too."""
    return _centre_in(person, box) and boxes.cover(person, box) >= 0.5


def false_kind(box: Box, truth: list[Box]) -> str:
    """What the false box ``box`` is over (the module docstring)."""
    overlaps = [boxes.iou(box, t) for t in truth]
    if not truth or max(overlaps) < 0.1:
        return FALSE[0]
    if sum(_holds(box, t) for t in truth) >= 2:
        return FALSE[1]
    t = truth[overlaps.index(max(overlaps))]
    if boxes.area(box) < PIECE_AREA * boxes.area(t) and boxes.cover(box, t) >= PIECE_INSIDE:
        dy = (boxes.centre(box)[1] - boxes.centre(t)[1]) / max(boxes.height(t), 1.0)
        return FALSE[2] if dy < -PIECE_MIDDLE else FALSE[4] if dy > PIECE_MIDDLE else FALSE[3]
    return FALSE[5] if boxes.area(box) > LARGE_AREA * boxes.area(t) else FALSE[6]


def missed_kind(person: Box, found: list[Box], truth: list[Box]) -> str:
    """Why the truth box ``person`` has no box paired with it."""
    for b in found:
        if _centre_in(person, b) and any(t != person and _centre_in(t, b) for t in truth):
            return MISSED[0]
    if any(boxes.iou(b, person) >= 0.1 for b in found):
        return MISSED[1]
    return MISSED[2]


def sort_frame(found: Sequence[tuple[Box, str]], truth: list[Box]) -> Counter[str]:
    """One frame's paired boxes, false boxes by kind and state, missed people by kind."""
    out: Counter[str] = Counter()
    pairs = match(truth, [b for b, _ in found])
    paired_t, paired_f = {t for t, _ in pairs}, {f for _, f in pairs}
    out["boxes"] += len(found)
    out["people"] += len(truth)
    out["paired"] += len(pairs)
    for j, (b, state) in enumerate(found):
        if j not in paired_f:
            out[false_kind(b, truth)] += 1
            out[HELD] += state == "estimated"
    for i, t in enumerate(truth):
        if i not in paired_t:
            out[missed_kind(t, [b for b, _ in found], truth)] += 1
    return out


def _run(job: tuple[str, Changes]) -> tuple[str, Counter[str] | None]:
    """One clip's kinds (None: it has no ground-truth boxes)."""
    cv2.setNumThreads(1)
    name, params = job
    clips, _ = row_clips(name)
    if not clip_has_boxes(clips):
        return name, None
    tracker = make_method("proposed", dict(params))
    tracker.reset()
    out: Counter[str] = Counter()
    for i, frame in enumerate(clips[0].frames):
        found = [(t.box, t.state) for t in tracker.step(frame).tracks]
        out.update(sort_frame(found, [b for _, b in clips[0].gt.get(i, [])]))
    return name, out


def _share(c: Counter[str], key: str, of: int) -> str:
    return f"{c[key]} ({100 * c[key] / of:.0f} %)" if of else "0"


def tables(rows: dict[str, Counter[str]]) -> list[str]:
    """The two markdown tables: a row per real clip and variant, one per group of scenes."""
    out = []
    for title, kinds, total in (
        ("false boxes", (*FALSE, HELD), "boxes"),
        ("missed people", MISSED, "people"),
    ):
        head = ["row", total, title, *kinds]
        out += [f"\n{title.capitalize()} by kind:\n", "| " + " | ".join(head) + " |"]
        out.append("|" + "---|" * len(head))
        for g, c in rows.items():
            n = c[total] - c["paired"]
            cells = [g, str(c[total]), str(n)] + [_share(c, k, n) for k in kinds]
            out.append("| " + " | ".join(cells) + " |")
    return out


def main() -> int:
    """Run, sort, print."""
    rows, changed, seconds = run_by_reason(_run, __doc__, "box errors", "boxes")
    print(f"\nBoxes not paired at IoU 0.5, {changed}, from frame 0:")
    print("\n".join(tables(rows)))
    print(f"\n({seconds:.0f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
