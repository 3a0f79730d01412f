"""The suite (every clip beside MOG2), its first-report measure and the leave-one-clip-out
selection."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from flowsentry_eval.loco import GRID, select
from flowsentry_eval.metrics import first_reports
from flowsentry_eval.reasons import summed_row
from flowsentry_eval.suite import (
    ALL_SCENES,
    NUISANCE_SCENES,
    RANDOM_SCENES,
    RANDOM_SEEDS,
    SCENES,
    discover,
    random_name,
    row_clips,
)

from tests.eval.written import write_mot_clip
from tracker.synth import demo_scene, random_scene


def test_first_reports_count_frames_to_the_first_correct_box() -> None:
    a, b = (0.0, 0.0, 10.0, 20.0), (50.0, 0.0, 60.0, 20.0)
    gt = {0: [(1, a)], 1: [(1, a)], 2: [(1, a), (2, b)], 3: [(1, a), (2, b)], 4: [(2, b)]}
    pred = {0: [], 1: [(1.0, 1.0, 11.0, 21.0)], 2: [], 3: [b], 4: []}
    fr = first_reports(gt, pred, [0, 1, 2, 3, 4])
    assert fr.delays == (1, 1)  # id 1: seen at 0, found at 1; id 2: seen at 2, found at 3
    assert fr.missed == 0
    assert fr.delays_at_start == (1,) and fr.missed_at_start == 0
    assert fr.median_s(10.0) == pytest.approx(0.1)
    never = first_reports(gt, {f: [] for f in gt}, [0, 1, 2, 3, 4])
    assert never.delays == () and never.missed == 2 and never.median_s(10.0) is None
    # a box that is not a match (IoU < 0.5) does not count
    off = first_reports({0: [(1, a)]}, {0: [(5.0, 10.0, 15.0, 30.0)]}, [0])
    assert off.missed == 1


def test_the_per_reason_tables_sum_the_scenes_and_keep_the_real_clips_apart() -> None:
    rows = {summed_row(n) for n in [*SCENES, *NUISANCE_SCENES]}
    assert rows == {"synthetic and nuisance scenes with walkers"}
    assert {summed_row(n) for n in RANDOM_SCENES} == {f"{len(RANDOM_SCENES)} random scenes"}
    assert summed_row("MOT17-09") == "MOT17-09"
    assert summed_row("MOT17-09 at 640x360") == "MOT17-09 at 640x360"


def _mot_folder(root: Path, name: str, frames: int = 40) -> Path:
    """A MOTChallenge-style clip folder: a video, gt.txt and seqinfo.ini."""
    folder = root / name
    folder.mkdir(parents=True)
    write_mot_clip(demo_scene(frames=frames), folder / "clip.avi", folder / "gt.txt")
    (folder / "seqinfo.ini").write_text(f"[Sequence]\nname={name}\nframeRate=12\n")
    return folder


def test_a_random_scene_past_the_suites_seeds_is_a_row_too() -> None:
    # benchmarks/random_scenes.py runs held-out seeds through the suite's own runner.
    seed = RANDOM_SEEDS + 5
    assert random_name(seed) not in ALL_SCENES
    (clip,), labels = row_clips(random_name(seed))
    scene = random_scene(seed)
    assert labels is None and clip.size == (scene.width, scene.height)
    assert len(clip.frames) == scene.frames and (clip.frames[7] == scene.frame(7)).all()
    with pytest.raises(KeyError):
        row_clips("no such clip")


def test_discover_finds_clips_with_seqinfo_video_and_gt(tmp_path: Path) -> None:
    _mot_folder(tmp_path, "CAM-A")
    b = _mot_folder(tmp_path / "more", "CAM-B")
    (b / "gt_vis025.txt").write_text((b / "gt.txt").read_text())
    (tmp_path / "no-video").mkdir()
    (tmp_path / "no-video" / "seqinfo.ini").write_text("[Sequence]\nframeRate=30\n")
    (tmp_path / "no-video" / "gt.txt").write_text("")
    clips = discover(tmp_path)
    real = {c.name: c for c in clips if c.scene is None}
    assert set(real) == {"CAM-A", "CAM-B"}
    assert real["CAM-A"].fps == 12.0 and [g for g, _ in real["CAM-A"].gts] == ["all"]
    assert [g for g, _ in real["CAM-B"].gts] == ["vis>=0.25", "all"]  # headline first
    assert [c.name for c in clips if c.scene] == list(ALL_SCENES)
    assert [c.name for c in discover(tmp_path, "basic") if c.scene] == list(SCENES)
    cdnet = tmp_path / "CDnet" / "tree"
    (cdnet / "input").mkdir(parents=True)
    (cdnet / "groundtruth").mkdir()
    assert [c.name for c in discover(tmp_path) if c.cdnet] == ["CDnet tree"]
    (cdnet / "tree.mp4").write_bytes(b"")  # a compressed copy: scored as a row of its own
    both = [c for c in discover(tmp_path) if c.cdnet]
    assert [(c.name, c.video) for c in both] == [
        ("CDnet tree", None),
        ("CDnet tree (tree.mp4)", cdnet / "tree.mp4"),
    ]


def test_suite_command_scores_every_clip_beside_mog2(tmp_path: Path) -> None:
    _mot_folder(tmp_path / "data", "CAM-A")
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "flowsentry_eval",
            "suite",
            "--data",
            str(tmp_path / "data"),
            "--out",
            str(tmp_path / "out"),
            "--scenes",
            "basic",
        ],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert r.returncode == 0, r.stderr
    doc = json.loads((tmp_path / "out" / "suite.json").read_text())
    rows = {(row["clip"], row["gt"]): row for row in doc["rows"]}
    assert set(rows) == {("CAM-A", "all"), *((s, "exact") for s in SCENES)}
    for row in rows.values():
        for method in ("proposed", "mog2"):
            assert 0.0 <= row[method]["iou50"]["f1"] <= 1.0
            assert row[method]["ms"] > 0
        assert {"mota", "idf1", "hota"} <= set(row["proposed"])
    assert rows[("CAM-A", "all")]["fps"] == 12.0
    text = (tmp_path / "out" / "suite.md").read_text()
    assert "CAM-A" in text and "macro IoU-0.5 F" in text and "worst clip" in text
    assert "Line counts" in text and rows[("synthetic demo", "exact")]["proposed"]["counting"]
    assert text.strip() in r.stdout


def test_suite_set_runs_another_configuration_and_keeps_the_docs(tmp_path: Path) -> None:
    (tmp_path / "data").mkdir()
    out = tmp_path / "out"
    out.mkdir()
    (out / "results.json").write_text('{"suite": "the committed run"}')
    args = [sys.executable, "-m", "flowsentry_eval", "suite", "--data", str(tmp_path / "data")]
    r = subprocess.run(
        [*args, "--out", str(out), "--scenes", "basic", "--set", "window_frames=5"],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert r.returncode == 0, r.stderr
    assert json.loads((out / "results.json").read_text()) == {"suite": "the committed run"}
    doc = json.loads((out / "suite.json").read_text())
    assert doc["tracker_changes"] == {"window_frames": 5}
    assert "The tracker with `window_frames` = 5." in (out / "suite.md").read_text()
    bad = subprocess.run(
        [*args, "--set", "window_frames=0"], capture_output=True, text=True, timeout=60
    )
    assert bad.returncode == 2 and "window_frames" in bad.stderr
    unknown = subprocess.run(
        [*args, "--set", "no_such_setting=1"], capture_output=True, text=True, timeout=60
    )
    assert unknown.returncode == 2 and "TrackerConfig field" in unknown.stderr


def test_suite_command_errors_on_a_missing_folder(tmp_path: Path) -> None:
    r = subprocess.run(
        [sys.executable, "-m", "flowsentry_eval", "suite", "--data", str(tmp_path / "none")],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert r.returncode == 2 and "not found" in r.stderr


def test_loco_selection_keeps_a_default_unless_another_value_is_clearly_better() -> None:
    from tracker import TrackerConfig

    defaults = TrackerConfig().to_dict()
    clips = ["a", "b", "c"]
    scores = {(p, v): {c: 0.5 for c in clips} for p, values in GRID.items() for v in values}
    alpha = "distance_threshold_px"
    other = next(v for v in GRID[alpha] if v != defaults[alpha])
    scores[(alpha, other)] = {"a": 0.9, "b": 0.9, "c": 0.1}  # better on a and b only
    assert select(scores, clips)[alpha] == other  # mean 0.633 > 0.5
    assert select(scores, ["c"])[alpha] == defaults[alpha]
    assert select(scores, ["a", "b"])[alpha] == other
    scores[(alpha, other)] = {c: 0.503 for c in clips}  # within the margin: the default stays
    assert select(scores, clips)[alpha] == defaults[alpha]
    assert all(select(scores, clips)[p] == defaults[p] for p in GRID)
