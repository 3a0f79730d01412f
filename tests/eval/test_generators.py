"""The feature-generator study (evaluation/flowsentry_eval/generators.py): its sweep, its
measures on a clip whose ground truth is exact, its selection rule and its command."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
from flowsentry_eval import generators as gen
from flowsentry_eval.clip import scene_clip
from flowsentry_eval.suite import _LOADED

from tests.eval.written import write_mot_clip
from tracker import CORNER_GENERATORS, TrackerConfig, demo_scene, street_scene

DOCS = Path(__file__).resolve().parents[2] / "docs"


def test_the_sweep_holds_the_defaults_every_generator_and_no_duplicate() -> None:
    settings = gen.sweep()
    assert len(settings) == len(set(settings))
    assert gen.default_setting() in settings
    assert {s[0] for s in settings} == set(CORNER_GENERATORS)
    grid = [s for s in settings if s[0] == "grid"]  # max_corners does not apply to the grid
    assert {s[1] for s in grid} == {TrackerConfig().max_corners}
    for g in gen.DETECTORS:
        assert {(s[1], s[2]) for s in settings if s[0] == g and s[3] == 60 and s[4]} == {
            (mc, d) for mc in gen.MAX_CORNERS for d in gen.DISTANCES
        }
    assert all(gen.config(s).corner_generator == s[0] for s in settings)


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
