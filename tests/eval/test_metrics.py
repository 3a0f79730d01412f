from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
from flowsentry_eval.datasets import read_mot
from flowsentry_eval.metrics import TrackedBox, count, evaluate, hota, iou_matrix, match

from tracker.types import Box


def test_iou_hand_computed() -> None:
    m = iou_matrix([(0, 0, 10, 10)], [(5, 0, 15, 10), (0, 0, 10, 10), (20, 20, 30, 30)])
    np.testing.assert_allclose(m, [[50 / 150, 1.0, 0.0]])


def test_hungarian_is_one_to_one_and_maximises_total_iou() -> None:
    gt = [(0, 0, 10, 10), (8, 0, 18, 10)]
    # p0 overlaps gt0 best; p1 lies between: greedy on p1 first would steal gt0
    pred = [(0, 0, 10, 10), (6, 0, 16, 10)]
    assert sorted(match(gt, pred, "iou", 0.5)) == [(0, 0), (1, 1)]
    # one prediction, two gt: only one TP
    c = count({0: gt}, {0: [(0, 0, 10, 10)]}, [0])
    assert (c.tp, c.fp, c.fn) == (1, 0, 1)


def test_hit_rule_counts_centres_inside_one_to_one() -> None:
    gt = [(0, 0, 10, 20), (100, 0, 110, 20)]
    pred = [(2, 2, 6, 30), (3, 3, 5, 5), (50, 50, 60, 60)]  # two centres in gt0
    c = count({0: gt}, {0: pred}, [0], "hit")
    assert (c.tp, c.fp, c.fn) == (1, 2, 1)
    assert c.precision == pytest.approx(1 / 3) and c.recall == pytest.approx(0.5)
    assert c.f1 == pytest.approx(2 * (1 / 3) * 0.5 / (1 / 3 + 0.5))


def test_threshold_is_inclusive_and_empty_frames_count() -> None:
    gt = [(0, 0, 10, 10)]
    half = [(0, 0, 10, 5)]  # IoU exactly 0.5
    assert count({0: gt}, {0: half}, [0]).tp == 1
    c = count({0: gt}, {}, [0, 1])
    assert (c.tp, c.fp, c.fn) == (0, 0, 1)


def _mm() -> object:
    mm = pytest.importorskip("motmetrics")
    if not hasattr(np, "asfarray"):  # motmetrics 1.4.0 still calls it; NumPy 2 removed it
        setattr(np, "asfarray", lambda a, dtype=float: np.asarray(a, dtype=dtype))  # noqa: B010
    return mm


def _perturbed(
    gt: dict[int, list[tuple[int, Box]]],
    seed: int,
    drop: float,
    sigma: float,
    relabel: Callable[[int, int], int],
) -> dict[int, list[tuple[int, Box]]]:
    """Predictions made from the ground truth: boxes jittered by ``sigma`` px, a fraction
    ``drop`` left out, ids changed by ``relabel(frame, id)``, and in 30 % of the frames one
    false box (id 999)."""
    rng = np.random.default_rng(seed)
    pred: dict[int, list[tuple[int, Box]]] = {}
    for f, boxes in gt.items():
        out: list[tuple[int, Box]] = []
        for tid, b in boxes:
            if rng.random() < drop:
                continue
            d = rng.normal(0, sigma, 4)
            out.append((relabel(f, tid), tuple(float(v) for v in np.add(b, d))))  # type: ignore[misc]
        if rng.random() < 0.3:
            out.append((999, (10.0, 10.0, 40.0, 90.0)))
        pred[f] = out
    return pred


def test_counts_and_mota_match_motmetrics(data_root: Path) -> None:
    mm = _mm()
    gt_all = read_mot(data_root / "PETS2009/S2L1_View001/gt.txt")
    frames = list(range(0, 795, 3))
    gt = {f: [(g.track_id, g.box) for g in gt_all.get(f, [])] for f in frames}
    # Predictions: gt boxes jittered, some dropped, some false ones, ids partly swapped.
    noisy = _perturbed(
        gt, 0, 0.15, 4.0, lambda f, tid: tid + 100 if f > 400 and tid % 3 == 0 else tid
    )
    pred = {f: [TrackedBox(b, pid) for pid, b in v] for f, v in noisy.items()}
    ours = evaluate(gt, pred, frames, with_ids=True)

    acc = mm.MOTAccumulator(auto_id=True)  # type: ignore[attr-defined]
    for f in frames:
        g = gt[f]
        p = pred[f]
        to_xywh = lambda b: [b[0], b[1], b[2] - b[0], b[3] - b[1]]  # noqa: E731
        dist = mm.distances.iou_matrix(  # type: ignore[attr-defined]
            [to_xywh(b) for _, b in g], [to_xywh(t.box) for t in p], max_iou=0.5
        )
        acc.update([i for i, _ in g], [t.track_id for t in p], dist)
    mh = mm.metrics.create()  # type: ignore[attr-defined]
    s = mh.compute(
        acc,
        metrics=[
            "num_detections",
            "num_false_positives",
            "num_misses",
            "mota",
            "idf1",
            "num_switches",
        ],
        name="x",
    )
    assert int(s["num_detections"].iloc[0]) == ours.iou50.tp
    assert int(s["num_false_positives"].iloc[0]) == ours.iou50.fp
    assert int(s["num_misses"].iloc[0]) == ours.iou50.fn
    assert int(s["num_switches"].iloc[0]) == ours.id_switches
    assert float(s["mota"].iloc[0]) == pytest.approx(ours.mota, abs=1e-9)
    assert float(s["idf1"].iloc[0]) == pytest.approx(ours.idf1, abs=0.01)


def _trackeval_hota() -> object:
    # TrackEval is installed without its dependencies by scripts/test (it pins the
    # non-headless OpenCV wheel, which clashes with ours; its HOTA needs only numpy/scipy).
    metrics = pytest.importorskip("trackeval.metrics")
    return metrics.HOTA()


def test_hota_matches_trackeval(data_root: Path) -> None:
    hota_metric = _trackeval_hota()
    gt_all = read_mot(data_root / "PETS2009/S2L1_View001/gt.txt")
    frames = list(range(0, 795, 2))
    gt = {f: [(g.track_id, g.box) for g in gt_all.get(f, [])] for f in frames}
    # identity changes every other 100 frames for odd ids
    pred = _perturbed(
        gt, 1, 0.1, 6.0, lambda f, tid: tid + 50 if (f // 100) % 2 and tid % 2 else tid
    )
    ours = hota(gt, pred, frames)

    gt_ids = sorted({i for f in frames for i, _ in gt[f]})
    pr_ids = sorted({i for f in frames for i, _ in pred[f]})
    gmap = {v: k for k, v in enumerate(gt_ids)}
    pmap = {v: k for k, v in enumerate(pr_ids)}
    data = {
        "num_gt_ids": len(gt_ids),
        "num_tracker_ids": len(pr_ids),
        "num_gt_dets": sum(len(gt[f]) for f in frames),
        "num_tracker_dets": sum(len(pred[f]) for f in frames),
        "gt_ids": [np.array([gmap[i] for i, _ in gt[f]], int) for f in frames],
        "tracker_ids": [np.array([pmap[i] for i, _ in pred[f]], int) for f in frames],
        "similarity_scores": [
            iou_matrix([b for _, b in gt[f]], [b for _, b in pred[f]]) for f in frames
        ],
    }
    theirs = hota_metric.eval_sequence(data)  # type: ignore[attr-defined]
    assert ours[0] == pytest.approx(float(np.mean(theirs["HOTA"])), abs=1e-9)
    assert ours[1] == pytest.approx(float(np.mean(theirs["DetA"])), abs=1e-9)
    assert ours[2] == pytest.approx(float(np.mean(theirs["AssA"])), abs=1e-9)
    assert 0.3 < ours[0] < 0.9  # a partial tracker: neither trivial end


def test_hota_of_perfect_and_empty_predictions() -> None:
    gt = {0: [(1, (0.0, 0.0, 10.0, 20.0))], 1: [(1, (1.0, 0.0, 11.0, 20.0))]}
    assert hota(gt, gt, [0, 1]) == pytest.approx((1.0, 1.0, 1.0))
    assert hota(gt, {}, [0, 1]) == (0.0, 0.0, 0.0)
    # one identity split in two halves: detection perfect, association halved
    split = {0: [(7, gt[0][0][1])], 1: [(8, gt[1][0][1])]}
    h, det_a, ass_a = hota(gt, split, [0, 1])
    assert det_a == pytest.approx(1.0) and ass_a == pytest.approx(0.5)
    assert h == pytest.approx(np.sqrt(0.5))
