"""Matching and metrics: the one protocol behind every figure of this project (the home of
its definition; docs/results.md points here).

Per frame, predictions are matched one-to-one to ground-truth boxes with the Hungarian
algorithm (``scipy.optimize.linear_sum_assignment``):

* IoU rule: maximum total IoU over the pairs with IoU >= threshold; each such pair is a true
  positive (this is the CLEAR-MOT counting that ``motmetrics`` does with an IoU distance).
* hit rule: a ground-truth box is found when a prediction's centre lies inside it; matched
  one-to-one by maximising the number of hits.

Unmatched ground truth boxes are false negatives, unmatched predictions false positives;
counts are summed over all frames, then P, R and F. For predictions with track ids, MOTA
(Bernardin & Stiefelhagen 2008) and IDF1 (Ristani et al. 2016) come from the IoU matching,
and HOTA (Luiten et al. 2021) from its own matching over localisation thresholds.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt
from scipy.optimize import linear_sum_assignment

from tracker import Box
from tracker.boxes import centres_inside
from tracker.boxes import iou_matrix as boxes_iou


def iou_matrix(a: Sequence[Box], b: Sequence[Box]) -> npt.NDArray[np.float64]:
    """(len(a), len(b)) IoU of every pair of ``(x1, y1, x2, y2)`` boxes (the tracker's own
    :func:`tracker.boxes.iou_matrix`, for sequences that may be empty)."""
    if not a or not b:
        return np.zeros((len(a), len(b)))
    return boxes_iou(np.asarray(a, np.float64), np.asarray(b, np.float64))


def hit_matrix(gt: Sequence[Box], pred: Sequence[Box]) -> npt.NDArray[np.float64]:
    """(len(gt), len(pred)) 1.0 where the prediction's centre lies inside the gt box."""
    if not gt or not pred:
        return np.zeros((len(gt), len(pred)))
    p = np.asarray(pred, np.float64)
    centres = np.stack([(p[:, 0] + p[:, 2]) / 2, (p[:, 1] + p[:, 3]) / 2], axis=1)
    inside = centres_inside(np.asarray(gt, np.float64), centres)
    return inside.astype(np.float64)


def match(
    gt: Sequence[Box], pred: Sequence[Box], rule: str = "iou", iou_threshold: float = 0.5
) -> list[tuple[int, int]]:
    """One-to-one matches ``(gt index, pred index)`` for one frame.

    ``rule`` is ``"iou"`` (pairs with IoU >= ``iou_threshold``) or ``"hit"`` (centre inside).
    """
    if rule == "iou":
        score = iou_matrix(gt, pred)
        score = np.where(score >= iou_threshold, score, 0.0)
    elif rule == "hit":
        score = hit_matrix(gt, pred)
    else:
        raise ValueError(f"rule: expected 'iou' or 'hit', got {rule!r}")
    if score.size == 0 or not score.any():
        return []
    rows, cols = linear_sum_assignment(score, maximize=True)
    return [(int(r), int(c)) for r, c in zip(rows, cols, strict=True) if score[r, c] > 0]


@dataclass
class Counts:
    """TP/FP/FN summed over frames, with P, R, F."""

    tp: int = 0
    fp: int = 0
    fn: int = 0

    @property
    def precision(self) -> float:
        return self.tp / (self.tp + self.fp) if self.tp + self.fp else 0.0

    @property
    def recall(self) -> float:
        return self.tp / (self.tp + self.fn) if self.tp + self.fn else 0.0

    @property
    def f1(self) -> float:
        p, r = self.precision, self.recall
        return 2 * p * r / (p + r) if p + r else 0.0

    def as_dict(self) -> dict[str, float]:
        return {
            "tp": self.tp,
            "fp": self.fp,
            "fn": self.fn,
            "precision": round(self.precision, 4),
            "recall": round(self.recall, 4),
            "f1": round(self.f1, 4),
        }


@dataclass
class TrackedBox:
    """A prediction: its box and (for trackers) its track id, -1 if none."""

    box: Box
    track_id: int = -1


@dataclass
class Evaluation:
    """Everything measured on one clip."""

    frames: int
    iou50: Counts  # the headline rule, at ``iou_threshold`` (0.5 unless asked otherwise)
    iou30: Counts
    hit: Counts
    mota: float | None = None
    idf1: float | None = None
    id_switches: int | None = None
    hota: float | None = None
    iou_threshold: float = 0.5
    extra: dict[str, float] = field(default_factory=dict)

    def as_dict(self) -> dict[str, object]:
        d: dict[str, object] = {"frames": self.frames}
        for name in ("iou50", "iou30", "hit"):
            d[name] = getattr(self, name).as_dict()
        d.update(self.identity())
        d.update(self.extra)
        return d

    def identity(self) -> dict[str, object]:
        """MOTA, IDF1, identity switches and HOTA, rounded; empty without track ids."""
        if self.mota is None:
            return {}
        return {
            "mota": round(self.mota, 4),
            "idf1": round(self.idf1 or 0.0, 4),
            "id_switches": self.id_switches,
            "hota": round(self.hota or 0.0, 4),
        }


def count(
    gt: Mapping[int, Sequence[Box]],
    pred: Mapping[int, Sequence[Box]],
    frames: Sequence[int],
    rule: str = "iou",
    iou_threshold: float = 0.5,
) -> Counts:
    """TP/FP/FN over ``frames`` under one rule."""
    c = Counts()
    for f in frames:
        g = list(gt.get(f, ()))
        p = list(pred.get(f, ()))
        m = len(match(g, p, rule, iou_threshold))
        c.tp += m
        c.fp += len(p) - m
        c.fn += len(g) - m
    return c


def identity_metrics(
    gt: Mapping[int, Sequence[tuple[int, Box]]],
    pred: Mapping[int, Sequence[tuple[int, Box]]],
    frames: Sequence[int],
    iou_threshold: float = 0.5,
) -> tuple[float, float, int]:
    """``(MOTA, IDF1, identity switches)`` for ``{frame: [(id, box), ...]}`` inputs.

    MOTA follows CLEAR-MOT: per frame, correspondences from the previous frame are kept
    while their IoU stays >= threshold, the rest are matched by Hungarian on IoU; a switch
    is a gt id matched to a different prediction id than at its last match. IDF1 is the
    ID-level F-score of the best one-to-one assignment between gt and predicted ids.
    """
    n_gt = sum(len(gt.get(f, ())) for f in frames)
    n_pred = sum(len(pred.get(f, ())) for f in frames)
    fp = fn = sw = 0
    last: dict[int, int] = {}
    gt_ids = sorted({i for f in frames for i, _ in gt.get(f, ())})
    pr_ids = sorted({i for f in frames for i, _ in pred.get(f, ())})
    gi = {v: k for k, v in enumerate(gt_ids)}
    pi = {v: k for k, v in enumerate(pr_ids)}
    overlap = np.zeros((len(gt_ids), len(pr_ids)))
    for f in frames:
        g = list(gt.get(f, ()))
        p = list(pred.get(f, ()))
        ious = iou_matrix([b for _, b in g], [b for _, b in p])
        # ID-level overlap counts (IDF1): any pair with IoU >= threshold, one-to-one per frame.
        if ious.size:
            valid = np.where(ious >= iou_threshold, ious, 0.0)
            if valid.any():
                r, c = linear_sum_assignment(valid, maximize=True)
                for a, b in zip(r, c, strict=True):
                    if valid[a, b] > 0:
                        overlap[gi[g[a][0]], pi[p[b][0]]] += 1
        # CLEAR-MOT: keep last frame's correspondences when still valid.
        score = np.where(ious >= iou_threshold, ious, 0.0) if ious.size else ious
        pairs: list[tuple[int, int]] = []
        used_g: set[int] = set()
        used_p: set[int] = set()
        for a, (gid, _) in enumerate(g):
            if gid in last:
                for b, (pid, _) in enumerate(p):
                    if pid == last[gid] and b not in used_p and score[a, b] > 0:
                        pairs.append((a, b))
                        used_g.add(a)
                        used_p.add(b)
                        break
        rest_g = [a for a in range(len(g)) if a not in used_g]
        rest_p = [b for b in range(len(p)) if b not in used_p]
        if rest_g and rest_p:
            sub = score[np.ix_(rest_g, rest_p)]
            if sub.any():
                r, c = linear_sum_assignment(sub, maximize=True)
                pairs += [
                    (rest_g[a], rest_p[b]) for a, b in zip(r, c, strict=True) if sub[a, b] > 0
                ]
        for a, b in pairs:
            gid, pid = g[a][0], p[b][0]
            if gid in last and last[gid] != pid:
                sw += 1
            last[gid] = pid
        fp += len(p) - len(pairs)
        fn += len(g) - len(pairs)
    mota = 1.0 - (fn + fp + sw) / n_gt if n_gt else 0.0
    idtp = 0.0
    if overlap.size:
        r, c = linear_sum_assignment(overlap, maximize=True)
        idtp = float(overlap[r, c].sum())
    idf1 = 2 * idtp / (n_gt + n_pred) if n_gt + n_pred else 0.0
    return mota, idf1, sw


@dataclass(frozen=True)
class FirstReports:
    """How long each ground-truth identity waits for its first correct box.

    ``delays`` are frames from an identity's first ground-truth box to its first match at
    IoU >= 0.5 (one-to-one per frame), for the identities that were ever matched;
    ``missed`` counts the others. ``at_start`` splits the same figures for the identities in
    view in the first frame (a camera switched on with people already there)."""

    delays: tuple[int, ...]
    missed: int
    delays_at_start: tuple[int, ...]
    missed_at_start: int

    def median_s(self, fps: float, at_start: bool = False) -> float | None:
        d = self.delays_at_start if at_start else self.delays
        return float(np.median(d)) / fps if d else None


def first_reports(
    gt: Mapping[int, Sequence[tuple[int, Box]]],
    pred: Mapping[int, Sequence[Box]],
    frames: Sequence[int],
    iou_threshold: float = 0.5,
) -> FirstReports:
    """:class:`FirstReports` of ``pred`` (boxes per frame) against ``gt`` (``(id, box)``
    per frame), over ``frames`` in order."""
    first_seen: dict[int, int] = {}
    first_match: dict[int, int] = {}
    start = frames[0] if frames else 0
    for f in frames:
        g = list(gt.get(f, ()))
        for gid, _ in g:
            first_seen.setdefault(gid, f)
        for a, _ in match([b for _, b in g], list(pred.get(f, ())), "iou", iou_threshold):
            first_match.setdefault(g[a][0], f)
    delays = {i: first_match[i] - f0 for i, f0 in first_seen.items() if i in first_match}
    at_start = {i for i, f0 in first_seen.items() if f0 == start}
    return FirstReports(
        delays=tuple(sorted(delays.values())),
        missed=len(first_seen) - len(delays),
        delays_at_start=tuple(sorted(d for i, d in delays.items() if i in at_start)),
        missed_at_start=len(at_start - set(delays)),
    )


HOTA_ALPHAS = tuple(np.round(np.arange(0.05, 0.96, 0.05), 2))


def hota(
    gt: Mapping[int, Sequence[tuple[int, Box]]],
    pred: Mapping[int, Sequence[tuple[int, Box]]],
    frames: Sequence[int],
) -> tuple[float, float, float]:
    """``(HOTA, DetA, AssA)``, each averaged over the localisation thresholds
    ``alpha = 0.05 .. 0.95`` (Luiten et al., "HOTA: A Higher Order Metric for Evaluating
    Multi-Object Tracking", IJCV 129, 2021).

    Per frame, gt and predictions are matched one-to-one (Hungarian) on IoU weighted by how
    well their two whole tracks align (the Jaccard index of their soft co-occurrence counts),
    so a match that keeps an identity is preferred; a pair counts at ``alpha`` if its IoU is
    at least ``alpha``. DetA = TP / (TP + FN + FP); AssA = the mean over true positives of
    the track-level Jaccard index TPA / (TPA + FNA + FPA); HOTA = sqrt(DetA * AssA).
    """
    gt_ids = sorted({i for f in frames for i, _ in gt.get(f, ())})
    pr_ids = sorted({i for f in frames for i, _ in pred.get(f, ())})
    n_gt_dets = sum(len(gt.get(f, ())) for f in frames)
    n_pr_dets = sum(len(pred.get(f, ())) for f in frames)
    if not n_gt_dets or not n_pr_dets:
        return 0.0, 0.0, 0.0
    gi = {v: k for k, v in enumerate(gt_ids)}
    pi = {v: k for k, v in enumerate(pr_ids)}
    per_frame: list[tuple[npt.NDArray[np.int64], npt.NDArray[np.int64], npt.NDArray[np.float64]]]
    per_frame = []
    soft = np.zeros((len(gt_ids), len(pr_ids)))
    gt_count = np.zeros((len(gt_ids), 1))
    pr_count = np.zeros((1, len(pr_ids)))
    for f in frames:
        g = list(gt.get(f, ()))
        p = list(pred.get(f, ()))
        ga = np.array([gi[i] for i, _ in g], np.int64)
        pa = np.array([pi[i] for i, _ in p], np.int64)
        sim = iou_matrix([b for _, b in g], [b for _, b in p])
        per_frame.append((ga, pa, sim))
        gt_count[ga, 0] += 1
        pr_count[0, pa] += 1
        if sim.size:
            # each pair's share of the two detections' total similarity
            denom = sim.sum(0, keepdims=True) + sim.sum(1, keepdims=True) - sim
            soft[np.ix_(ga, pa)] += np.where(denom > 1e-12, sim / np.maximum(denom, 1e-12), 0.0)
    alignment = soft / (gt_count + pr_count - soft)
    k = len(HOTA_ALPHAS)
    tp = np.zeros(k)
    matches = np.zeros((k, len(gt_ids), len(pr_ids)))
    for ga, pa, sim in per_frame:
        if not sim.size:
            continue
        rows, cols = linear_sum_assignment(alignment[np.ix_(ga, pa)] * sim, maximize=True)
        s = sim[rows, cols]
        for a, alpha in enumerate(HOTA_ALPHAS):
            ok = s >= alpha - 1e-12
            tp[a] += int(ok.sum())
            matches[a, ga[rows[ok]], pa[cols[ok]]] += 1
    det_a = tp / (n_gt_dets + n_pr_dets - tp)
    ass_a = np.zeros(k)
    for a in range(k):
        m = matches[a]
        jaccard = m / np.maximum(1.0, gt_count + pr_count - m)
        ass_a[a] = float((m * jaccard).sum() / max(1.0, tp[a]))
    h = np.sqrt(det_a * ass_a)
    return float(h.mean()), float(det_a.mean()), float(ass_a.mean())


def evaluate(
    gt: Mapping[int, Sequence[tuple[int, Box]]],
    pred: Mapping[int, Sequence[TrackedBox]],
    frames: Sequence[int],
    with_ids: bool,
    iou_threshold: float = 0.5,
) -> Evaluation:
    """All the rules on one clip: IoU >= ``iou_threshold`` (headline), IoU 0.3, hit;
    MOTA/IDF1 (at the headline threshold) if ``with_ids``."""
    gt_boxes = {f: [b for _, b in v] for f, v in gt.items()}
    pr_boxes = {f: [t.box for t in v] for f, v in pred.items()}
    ev = Evaluation(
        frames=len(frames),
        iou50=count(gt_boxes, pr_boxes, frames, "iou", iou_threshold),
        iou30=count(gt_boxes, pr_boxes, frames, "iou", 0.3),
        hit=count(gt_boxes, pr_boxes, frames, "hit"),
        iou_threshold=iou_threshold,
    )
    if with_ids:
        pr_ids = {f: [(t.track_id, t.box) for t in v] for f, v in pred.items()}
        ev.mota, ev.idf1, ev.id_switches = identity_metrics(gt, pr_ids, frames, iou_threshold)
        ev.hota = hota(gt, pr_ids, frames)[0]
    return ev
