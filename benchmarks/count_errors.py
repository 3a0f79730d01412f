"""Where the line counts go wrong: each missed and each extra crossing given its reason.

    .venv/bin/python benchmarks/count_errors.py [--set name=value ...] [--only TEXT]

Runs the tracker (the defaults, or with ``--set`` that configuration) from frame 0 on every
clip of the suite with ground-truth tracks (the real clips, their variants, the synthetic,
nuisance and random scenes; ``--only`` keeps the rows whose name holds TEXT), counts their
lines as ``flowsentry_eval`` does (the lines the truth crosses most, the product's rule,
crossings paired one-to-one within ``MATCH_FRAMES``: :mod:`flowsentry_eval.counting`), and
sorts what is not paired:

* a true crossing missed: **not tracked** (no box of the tracker's at IoU >= 0.3 on the
  person in the ``NEAR_FRAMES`` either side of it), **id changed** (two or more of the
  tracker's ids on them there: the crossing starts on one track and ends on another),
  **first reported after it** (one id on them, first reported no sooner than a frame
  before the crossing: confirmed while they crossed, and its origin did not count it,
  ``tracker.counting.seed``), or **tracked, not counted** (one id on them throughout: a
  box over a group that crosses as one, a count held back by the rule or made later than
  ``MATCH_FRAMES``);
* a crossing counted that is none: **no person** (its box at IoU < 0.1 with every truth
  box), **back and forth** (the same track counted the other way on the same line within
  ``BACK_FRAMES``), **piece** (IoU 0.1-0.5 with the nearest person), **late or early**
  (the person at IoU >= 0.5 crossed that way, but more than ``MATCH_FRAMES`` and at most
  ``LATE_FRAMES`` away), or **a person who did not cross** (that way, then: a box that
  took another person's id, or a bottom edge that jumped).

Prints three tables, the product's rule, the boxes alone (the same lines counted on the
boxes and on the truth's with ``counting.plain_line``, no origin: as whoever counts from
outside the service does) and the boxes alone on the vertical lines only (a line across
the walking direction, where the truth's own boxes hardly wobble across it: on the
horizontal lines of the random scenes a third of the truth's plain-rule crossings do,
``docs/tracker.md``, "Vertical and horizontal lines apart"); each: the real clips and
their variants one by one, the synthetic and the nuisance scenes with walkers together,
the 40 random scenes together.
Clips from $FLOWSENTRY_DATA.
"""

from __future__ import annotations

import sys
from collections import Counter
from typing import Any

import cv2
from flowsentry_eval import counting
from flowsentry_eval.reasons import Changes, run_by_reason
from flowsentry_eval.runner import make_method
from flowsentry_eval.suite import clip_has_boxes, row_clips

from tracker import boxes
from tracker.counting import Direction, count_tracks

NEAR_FRAMES = 15  # either side of a true crossing: who tracks the person there
BACK_FRAMES = 50  # a crossing the other way by the same track within this: back and forth
LATE_FRAMES = 40  # a true crossing of the same person within this: counted late or early
MISSED = ("not tracked", "id changed", "first reported after it", "tracked, not counted")
EXTRA = ("no person", "back and forth", "piece", "late or early", "a person who did not cross")

Per = dict[int, dict[int, Any]]  # {frame: {id: box}}


def _best(frame_boxes: dict[int, Any], box: Any) -> tuple[float, int | None]:
    """The highest IoU of ``box`` with ``frame_boxes`` and whose box it is."""
    scores = [(boxes.iou(box, b), i) for i, b in frame_boxes.items()]
    return max(scores) if scores else (0.0, None)


def _missed(gt: Per, pred: Per, frame: int, gid: int, first: dict[int, int]) -> str:
    """Why the true crossing of person ``gid`` at ``frame`` was not counted (``first``:
    each track's first reported frame)."""
    ids: set[int] = set()
    for f in range(frame - NEAR_FRAMES, frame + NEAR_FRAMES + 1):
        person = gt.get(f, {}).get(gid)
        if person is not None:
            v, pid = _best(pred.get(f, {}), person)
            if v >= 0.3 and pid is not None:
                ids.add(pid)
    if not ids:
        return MISSED[0]
    if len(ids) > 1:
        return MISSED[1]
    return MISSED[2] if first[ids.pop()] >= frame - 1 else MISSED[3]


Event = tuple[int, int, Direction]  # frame, id, way


def _extra(gt: Per, pred: Per, event: Event, counted: list[Event], truth: list[Event]) -> str:
    """Why the tracker's crossing ``event`` (frame, id, way) pairs with no true one."""
    frame, tid, way = event
    v, gid = _best(gt.get(frame, {}), pred[frame][tid])
    if v < 0.1:
        return EXTRA[0]
    if any(t == tid and w != way and abs(f - frame) <= BACK_FRAMES for f, t, w in counted):
        return EXTRA[1]
    if v < 0.5:
        return EXTRA[2]
    if any(g == gid and w == way and abs(f - frame) <= LATE_FRAMES for f, g, w in truth):
        return EXTRA[3]
    return EXTRA[4]


def attribute(
    by_id: Per,
    gt: Per,
    size: tuple[int, int],
    origins: counting.Origins | None = None,
    alone: bool = False,
    kinds: str = "vh",
) -> Counter[str]:
    """The true crossings, those counted, paired, and each reason, on one clip (the
    tracker's tracks started from their ``origins``, ``Track.origin``, where given; with
    ``alone``, both counted on the boxes alone, ``counting.plain_line``, and no origin;
    the lines of ``kinds`` only: "v" vertical, "h" horizontal)."""
    out: Counter[str] = Counter()
    truth_tracks = counting.tracks_of({f: list(v.items()) for f, v in gt.items()})
    pred_tracks = counting.tracks_of({f: list(v.items()) for f, v in by_id.items()})
    first = {tid: seq[0][0] for tid, seq in pred_tracks.items()}
    for line in counting.auto_lines(truth_tracks, *size):
        if line.name[0] not in kinds:
            continue
        if alone:
            t = count_tracks(truth_tracks, counting.plain_line(line), *size)
            p = count_tracks(pred_tracks, counting.plain_line(line), *size)
        else:
            t = count_tracks(truth_tracks, counting.truth_line(line), *size)
            p = count_tracks(pred_tracks, line, *size, origins)
        true_paired, counted_paired = counting.pairs(t, p), counting.pairs(p, t)
        out["true crossings"] += len(t.events)
        out["counted"] += len(p.events)
        out["paired"] += len(true_paired)
        for i, (f, gid, _) in enumerate(t.events):
            if i not in true_paired:
                out[_missed(gt, by_id, f, gid, first)] += 1
        for j, e in enumerate(p.events):
            if j not in counted_paired:
                out[_extra(gt, by_id, e, p.events, t.events)] += 1
    return out


def _run(job: tuple[str, Changes]) -> tuple[str, Counter[str] | None]:
    """One clip's reasons (None: it has no ground-truth boxes)."""
    cv2.setNumThreads(1)
    name, params = job
    clips, _ = row_clips(name)
    if not clip_has_boxes(clips):
        return name, None
    tracker = make_method("proposed", dict(params))
    tracker.reset()
    per_frame, origins = counting.reported(tracker.step, enumerate(clips[0].frames))
    by_id: Per = {i: {t.id: t.box for t in now} for i, now in per_frame.items()}
    gt: Per = {f: dict(v) for f, v in clips[-1].gt.items()}  # the full truth: hidden people count
    out = attribute(by_id, gt, clips[0].size, origins)
    vertical = attribute(by_id, gt, clips[0].size, alone=True, kinds="v")
    horizontal = attribute(by_id, gt, clips[0].size, alone=True, kinds="h")
    for k, v in (vertical + horizontal).items():
        out[ALONE + k] = v
    for k, v in vertical.items():
        out[VERTICAL + k] = v
    return name, out


ALONE = "boxes alone: "  # the key prefix of the counts on the boxes alone
VERTICAL = "vertical, boxes alone: "  # and of those on the vertical lines alone


def table(rows: dict[str, Counter[str]], prefix: str = "") -> list[str]:
    """The markdown table: a row per real clip and variant, one per group of scenes (the
    counts whose keys start with ``prefix``)."""
    head = ["row", "true crossings", "counted", "paired", *MISSED, *EXTRA]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for g, c in rows.items():
        cells = [g] + [str(c[prefix + k]) for k in head[1:]]
        lines.append("| " + " | ".join(cells) + " |")
    return lines


def main() -> int:
    """Run, sort, print."""
    rows, changed, seconds = run_by_reason(_run, __doc__, "count errors", "tracks")
    print(f"\nLine-count errors by reason, {changed}, from frame 0:\n")
    print("\n".join(table(rows)))
    print("\nThe same lines counted on the boxes alone (`counting.plain_line`, no origin):\n")
    print("\n".join(table(rows, ALONE)))
    print("\nOf those, the vertical lines alone (people crossing them walk across the view):\n")
    print("\n".join(table(rows, VERTICAL)))
    print(f"\n({seconds:.0f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
