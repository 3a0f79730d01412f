"""The feature-generator study (evaluation/flowsentry_eval/generators.py): its sweep, its
measures on a clip whose ground truth is exact, its selection rule and its command."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from flowsentry_eval import generators as gen
from flowsentry_eval.clip import scene_clip
from flowsentry_eval.suite import _LOADED

from tests.eval.written import write_mot_clip
from tests.tracker.test_corners import min_pairwise, texture
from tracker import Tracker, TrackerConfig, boxes, demo_scene, street_scene
from tracker.corners import seed_corners

DOCS = Path(__file__).resolve().parents[2] / "docs"


def test_the_sweep_holds_the_defaults_every_generator_and_no_duplicate() -> None:
    settings = gen.sweep()
    assert len(settings) == len(set(settings))
    assert gen.default_setting() in settings
    assert {s[0] for s in settings} == set(gen.CORNER_GENERATORS)
    grid = [s for s in settings if s[0] == "grid"]  # max_corners does not apply to the grid
    assert {s[1] for s in grid} == {TrackerConfig().max_corners}
    for g in gen.DETECTORS:
        assert {(s[1], s[2]) for s in settings if s[0] == g and s[3] == 60 and s[4]} == {
            (mc, d) for mc in gen.MAX_CORNERS for d in gen.DISTANCES
        }
    assert all(gen.tracker(s).points is gen.GENERATORS[s[0]] for s in settings)
    assert all(gen.config(s).max_corners == s[1] for s in settings)


def test_points_in_counts_a_point_on_the_left_edge_not_on_the_right() -> None:
    xy = np.array([[10.0, 10.0]], np.float32)
    assert gen.points_in(xy, (10.0, 0.0, 20.0, 20.0))
    assert not gen.points_in(xy, (0.0, 0.0, 10.0, 20.0))
    assert not gen.points_in(np.zeros((0, 2), np.float32), (0.0, 0.0, 99.0, 99.0))


def test_dense_points_miss_fewer_boxes_and_reach_newcomers_sooner() -> None:
    _LOADED.clips["street"] = [scene_clip(street_scene(), "street")]  # 3 walkers come in
    dense = gen.run(("street", ("grid", 150, 5.0, 60, 3), 0))
    sparse = gen.run(("street", ("shi-tomasi", 50, 20.0, 60, 3), 0))
    frames = len(_LOADED.clips["street"][0].frames)
    assert len(dense["missing_every10"]) == -(-frames // gen.SERIES_FRAMES)
    assert dense["missing_per_frame"] < sparse["missing_per_frame"]
    assert dense["live_points"] > 5 * sparse["live_points"]
    for r in (dense, sparse):
        n_gt = sum(len(v) for v in _LOADED.clips["street"][0].gt.values())
        # Both are rounded (to 0.001 per frame, 0.0001 as a share).
        tol = 0.0005 * frames / n_gt + 0.0001
        assert abs(r["missing_share"] - r["missing_per_frame"] * frames / n_gt) <= tol
        fp = r["first_point"]
        assert fp["people"] == len(fp["delays"]) + fp["missed"]
        assert fp["people"] == 3 and fp["missed"] == 0
        assert all(d >= 0 for d in fp["delays"])


def _study(default: float, other: dict[str, float]) -> dict[str, object]:
    d = list(gen.default_setting())
    o = ["harris", 100, 5.0, 60, 3]
    return {
        "clips": ["a", "b"],
        "default": d,
        "confirmed": [
            {"setting": d, "clips": {c: {"iou50_f1": default, "hit_f1": 0.9} for c in "ab"}},
            {"setting": o, "clips": {c: {"iou50_f1": v, "hit_f1": 0.9} for c, v in other.items()}},
        ],
    }


def test_a_setting_replaces_the_defaults_only_when_clearly_better_on_every_clip() -> None:
    assert gen.decision(_study(0.5, {"a": 0.6, "b": 0.6})) == (["harris", 100, 5.0, 60, 3], True)
    assert gen.decision(_study(0.5, {"a": 0.9, "b": 0.5}))[1] is False  # not on b
    assert gen.decision(_study(0.5, {"a": 0.503, "b": 0.503}))[1] is False  # within the margin
    assert gen.decision(_study(0.5, {"a": 0.4, "b": 0.4})) == (list(gen.default_setting()), False)


def test_the_command_merges_its_study_into_results_json(tmp_path: Path) -> None:
    data, out = tmp_path / "data", tmp_path / "out"
    for name, frames in (("CAM-A", 60), ("CAM-B", 50)):
        folder = data / name
        folder.mkdir(parents=True)
        write_mot_clip(demo_scene(frames=frames), folder / "clip.avi", folder / "gt.txt")
        (folder / "seqinfo.ini").write_text(f"[Sequence]\nname={name}\nframeRate=25\n")
    out.mkdir()
    shutil.copy(DOCS / "results.json", out / "results.json")
    cmd = [sys.executable, "-m", "flowsentry_eval", "generators", "--data", str(data)]
    r = subprocess.run([*cmd, "--out", str(out)], capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    doc = json.loads((out / "results.json").read_text())
    study = doc["generators"]
    assert study["clips"] == ["CAM-A", "CAM-B"]
    assert len(study["runs"]) == 2 * len(gen.sweep())
    assert [row["clip"] for row in study["loco"]] == ["CAM-A", "CAM-B"]
    assert doc["suite"] == json.loads((DOCS / "results.json").read_text())["suite"]  # kept
    text = (out / "results.md").read_text()
    assert "## Feature generators" in text and "CAM-B" in text
    for f in gen.FIGURES:
        assert (out / f).stat().st_size > 1000
    r = subprocess.run([*cmd[:-1], str(tmp_path / "none")], capture_output=True, text=True)
    assert r.returncode == 2 and "no clip" in r.stderr


@pytest.mark.parametrize("name", gen.CORNER_GENERATORS)
def test_points_lie_in_the_frame_and_keep_their_distances(name: str) -> None:
    points = gen.GENERATORS[name]
    cfg = TrackerConfig(max_corners=60, min_distance_px=10.0)
    live = np.array([[40.0, 40.0], [100.0, 80.0]], np.float32)
    xy = seed_corners(texture(), live, cfg, np.random.default_rng(0), points)
    assert len(xy) > 10
    assert len(xy) <= points.capacity(cfg, 160, 120) - len(live)
    assert (xy[:, 0] >= 0).all() and (xy[:, 0] <= 159).all()
    assert (xy[:, 1] >= 0).all() and (xy[:, 1] <= 119).all()
    # Away from the live points (the mask radius is the minimum distance, rounded).
    assert np.linalg.norm(xy[:, None] - live[None], axis=2).min() >= 9.0
    if name != "random":  # random points keep only one per grid cell
        assert min_pairwise(xy) >= 10.0 - 1e-3


def test_the_grid_fills_every_cell_and_ignores_max_corners() -> None:
    cfg = TrackerConfig(max_corners=5, min_distance_px=10.0)
    grid = gen.GENERATORS["grid"]
    assert grid.capacity(cfg, 160, 120) == 16 * 12
    xy = seed_corners(texture(), np.zeros((0, 2), np.float32), cfg, np.random.default_rng(0), grid)
    assert len(xy) == 16 * 12
    assert sorted(set(xy[:, 0].tolist()))[:3] == [4.5, 14.5, 24.5]


def test_random_points_are_seeded_and_differ_from_the_corners() -> None:
    cfg = TrackerConfig(max_corners=40)
    rand = gen.GENERATORS["random"]
    none = np.zeros((0, 2), np.float32)
    a = seed_corners(texture(), none, cfg, np.random.default_rng(1), rand)
    b = seed_corners(texture(), none, cfg, np.random.default_rng(1), rand)
    c = seed_corners(texture(), none, cfg, np.random.default_rng(2), rand)
    assert len(a) == 40
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)
    # On a flat frame the corner detectors find nothing; random and grid points still come.
    flat = np.full((120, 160), 128, np.uint8)
    assert len(seed_corners(flat, none, cfg, np.random.default_rng(0), rand)) == 40


def test_harris_and_shi_tomasi_rank_corners_differently() -> None:
    none = np.zeros((0, 2), np.float32)
    cfg = TrackerConfig(max_corners=30)
    st = seed_corners(texture(), none, cfg, np.random.default_rng(0))
    ha = seed_corners(texture(), none, cfg, np.random.default_rng(0), gen.GENERATORS["harris"])
    assert len(st) == len(ha) == 30
    assert not np.array_equal(np.sort(st, axis=0), np.sort(ha, axis=0))


@pytest.mark.parametrize("name", gen.CORNER_GENERATORS)
def test_every_generator_tracks_the_demo_walkers(name: str) -> None:
    """The demo scene's walkers are each covered by a reported box at some frame, whatever
    places the points (seeding inside moving regions included)."""
    scene = demo_scene()
    tracker = Tracker(TrackerConfig(), points=gen.GENERATORS[name])
    found: set[int] = set()
    for i, frame in enumerate(scene):
        tracks = tracker.step(frame).tracks
        gt = scene.ground_truth(i)
        if tracks and gt:
            iou = boxes.iou_matrix(
                np.array([g.box for g in gt], float), np.array([t.box for t in tracks], float)
            )
            found |= {g.id for g, row in zip(gt, iou, strict=True) if row.max() >= 0.5}
    assert found == {g.id for i in range(len(scene)) for g in scene.ground_truth(i)}
