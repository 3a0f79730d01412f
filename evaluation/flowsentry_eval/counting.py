"""Line counts as a measure: what a site acts on (PAPER.md, "How we measure", Counting).

The truth is the product's own rule (:mod:`tracker.counting`, with a fixed dead band of its
own, ``TRUTH_BAND``) applied to the ground-truth tracks (every box of the clip's full ground
truth: people hidden while they cross still count); the tracker's crossings are the same
rule, with the band the service uses, on its reported tracks. The lines are chosen from
the truth: the vertical and the horizontal line (on a grid of 0.05 of the frame) that the
ground truth crosses most.
Accuracy = 1 - (|d in| + |d out|) / (truth in + truth out), summed over the lines; beside
it, the crossings matched one by one (:func:`matched`): recall = matched / true crossings,
precision = matched / the tracker's.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Iterable, Mapping, Sequence
from typing import Any

from tracker import Box, FrameResult, Track
from tracker.counting import Counts, Line, count_tracks

GRID = tuple(round(0.1 + 0.05 * k, 2) for k in range(17))  # 0.10 .. 0.90
# The lines PAPER.md's protocol names for the real clips (the before-stop scoreboard's).
PROTOCOL_LINES = {
    "PETS09-S2L1": (Line("v50", (0.5, 0.0), (0.5, 1.0)), Line("h50", (0.0, 0.5), (1.0, 0.5))),
    "MOT17-09": (Line("v70", (0.7, 0.0), (0.7, 1.0)), Line("h65", (0.0, 0.65), (1.0, 0.65))),
}

# A tracker's crossing matches a true one at most this many frames apart (its rule counts
# a crossing two frames after the place crossed, and boxes lag or lead the truth a little).
MATCH_FRAMES = 10

Tracks = dict[int, list[tuple[int, Box]]]


def tracks_of(per_frame: Mapping[int, Sequence[tuple[int, Box]]]) -> Tracks:
    """``{frame: [(id, box), ...]}`` as ``{id: [(frame, box), ...]}``, frames in order."""
    out: Tracks = {}
    for f in sorted(per_frame):
        for tid, box in per_frame[f]:
            out.setdefault(tid, []).append((f, box))
    return out


class Origins(dict[int, Box | None]):
    """Each track's ``Track.origin`` as its first report gave it (the side of a line the
    product's rule starts it on: :func:`tracker.counting.seed`), for :func:`score`."""

    def note(self, tracks: Iterable[Track]) -> None:
        """Take the origins of this frame's tracks that were not reported before."""
        for t in tracks:
            self.setdefault(t.id, t.origin)


def reported(
    step: Callable[[Any], FrameResult], frames: Iterable[tuple[int, Any]]
) -> tuple[dict[int, tuple[Track, ...]], Origins]:
    """Each frame's reported tracks, ``step(frame).tracks`` for ``frames`` as ``(index,
    frame)`` in order, and the tracks' :class:`Origins`."""
    out: dict[int, tuple[Track, ...]] = {}
    origins = Origins()
    for i, frame in frames:
        out[i] = step(frame).tracks
        origins.note(out[i])
    return out, origins


# A ground-truth place within this fraction of its box's height of a line is on it: the
# truth's own dead band, fixed whatever band the tracker counts with. Annotated boxes wobble
# by a pixel or two; without it a person walking along a line made crossings no one would
# count (MOT17-09's y = 0.60 line: 11 of its 17, docs/tracker.md, "Counting lines").
TRUTH_BAND = 0.04


def truth_line(line: Line) -> Line:
    """``line`` as the truth counts it: its own band, and the exact boxes' bottom alone
    (the steadying second estimate of the feet is the tracker's, not the truth's)."""
    return dataclasses.replace(line, band=TRUTH_BAND, height_frames=0)


def plain_line(line: Line) -> Line:
    """``line`` as PAPER.md writes the rule, read off boxes alone: no dead band, no second
    estimate of the feet (and, where it is used, no origin): how anyone who takes the
    tracker's boxes and counts them would count."""
    return dataclasses.replace(line, band=0.0, height_frames=0)


def grid_line(kind: str, v: float) -> Line:
    """The full-frame line of the grid at ``v`` (a fraction of the frame): ``kind`` "v"
    vertical (x = v), "h" horizontal (y = v); named as the tables name it ("v70")."""
    a, b = ((v, 0.0), (v, 1.0)) if kind == "v" else ((0.0, v), (1.0, v))
    return Line(f"{kind}{int(round(v * 100))}", a, b)


def auto_lines(truth: Tracks, width: int, height: int) -> list[Line]:
    """The vertical and the horizontal line the truth crosses most (ties: nearer the
    middle); an orientation nobody crosses has none."""
    out = []
    for kind in ("v", "h"):
        best: tuple[int, float, Line] | None = None
        for v in GRID:
            line = grid_line(kind, v)
            c = count_tracks(truth, truth_line(line), width, height)
            key = (c.into + c.out, -abs(v - 0.5))
            if best is None or key > best[:2]:
                best = (key[0], key[1], line)
        if best is not None and best[0] > 0:
            out.append(best[2])
    return out


def pairs(truth: Counts, pred: Counts, within: int = MATCH_FRAMES) -> set[int]:
    """The indices of ``truth.events`` that one of the tracker's crossings pairs off with,
    one-to-one: same direction, at most ``within`` frames apart, nearest first."""
    gaps = sorted(
        (abs(pf - tf), i, j)
        for i, (tf, _, tw) in enumerate(truth.events)
        for j, (pf, _, pw) in enumerate(pred.events)
        if tw == pw and abs(pf - tf) <= within
    )
    used_t: set[int] = set()
    used_p: set[int] = set()
    for _, i, j in gaps:
        if i not in used_t and j not in used_p:
            used_t.add(i)
            used_p.add(j)
    return used_t


def errors(truth: Counts, pred: Counts) -> int:
    """A line's count errors, |d in| + |d out| (the numerator of the accuracy)."""
    return abs(truth.into - pred.into) + abs(truth.out - pred.out)


def matched(truth: Counts, pred: Counts, within: int = MATCH_FRAMES) -> int:
    """How many of the tracker's crossings of a line pair off one-to-one with a true one
    (:func:`pairs`). The accuracy nets errors out (a missed crossing and a false one in the
    same direction cancel); this does not."""
    return len(pairs(truth, pred, within))


def score(
    truth: Tracks,
    pred: Tracks,
    lines: Sequence[Line],
    width: int,
    height: int,
    origins: Mapping[int, Box | None] | None = None,
) -> dict[str, Any]:
    """Per line the true and the tracker's in / out counts; over all lines the accuracy,
    and the crossings matched one-to-one (:func:`matched`) with the tracker's total. The
    tracker's tracks start from their ``origins`` (their first report's ``Track.origin``).
    Beside it, ``boxes_accuracy``: the same lines counted on the tracker's boxes alone and
    on the truth's with :func:`plain_line` (``boxes_crossings`` true ones)."""
    per_line = []
    err = total = hits = counted = plain_err = plain_total = 0
    for line in lines:
        t = count_tracks(truth, truth_line(line), width, height)
        p = count_tracks(pred, line, width, height, origins)
        err += errors(t, p)
        total += t.into + t.out
        counted += p.into + p.out
        hits += matched(t, p)
        tb = count_tracks(truth, plain_line(line), width, height)
        pb = count_tracks(pred, plain_line(line), width, height)
        plain_err += errors(tb, pb)
        plain_total += tb.into + tb.out
        per_line.append(
            {
                "line": line.name,
                "truth": t.as_dict(),
                "tracker": p.as_dict(),
                "boxes_truth": tb.as_dict(),
                "boxes_tracker": pb.as_dict(),
            }
        )
    return {
        "lines": per_line,
        "crossings": total,
        "accuracy": 1.0 - err / total if total else None,
        "matched": hits,
        "counted": counted,
        "boxes_crossings": plain_total,
        "boxes_accuracy": 1.0 - plain_err / plain_total if plain_total else None,
    }
