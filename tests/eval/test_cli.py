"""The evaluation CLI on real footage, and its errors."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np

from tests.eval.written import write_mot_clip


def _cli(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "flowsentry_eval", *args],
        capture_output=True,
        text=True,
        timeout=600,
    )


def test_clip_json_on_a_written_video(tmp_path: Path) -> None:
    from tracker.synth import demo_scene

    video, gt = tmp_path / "demo.avi", tmp_path / "gt.txt"
    write_mot_clip(demo_scene(frames=60), video, gt)
    for method in ("proposed", "mog2"):
        r = _cli("clip", "--video", str(video), "--gt", str(gt), "--method", method, "--json")
        assert r.returncode == 0, r.stderr
        d = json.loads(r.stdout)
        for k in (
            "method",
            "frames",
            "tp",
            "fp",
            "fn",
            "precision",
            "recall",
            "f1",
            "ms_per_frame",
        ):
            assert k in d
        assert d["frames"] == 60 and d["method"] == method
        if method == "proposed":  # a tracker with ids: identity metrics too
            assert {"mota", "idf1", "hota"} <= set(d) and 0.0 <= d["hota"] <= 1.0
        assert d["tp"] + d["fn"] == 120
    assert d["hit"]["tp"] > 0


def test_clip_errors_are_clear(tmp_path: Path) -> None:
    r = _cli("clip", "--video", str(tmp_path / "none.avi"), "--gt", str(tmp_path / "g.txt"))
    assert r.returncode == 2 and "no such file" in r.stderr
    bad = tmp_path / "bad.avi"
    bad.write_bytes(np.random.default_rng(0).bytes(1000))
    gt = tmp_path / "g.txt"
    gt.write_text("1,1,1,1,5,5\n")
    r = _cli("clip", "--video", str(bad), "--gt", str(gt))
    assert r.returncode == 2 and "error:" in r.stderr
    r = _cli("clip", "--video", str(bad), "--gt", str(gt), "--size", "big")
    assert r.returncode == 2 and "WxH" in r.stderr


def test_speed_prints_the_table_with_ratios(pets: tuple[Path, Path], data_root: Path) -> None:
    r = _cli("speed", "--data", str(data_root), "--repeats", "2", "--frames", "12")
    assert r.returncode == 0, r.stderr
    rows = [line for line in r.stdout.splitlines() if line.startswith("| 384x288 |")]
    assert len(rows) == 5  # bare LK, proposed, lk, mog2, farneback
    proposed = next(line for line in rows if "| proposed |" in line)
    ratio = float(proposed.split("|")[4])
    assert 0.2 < ratio < 50  # a measured ratio, whatever this machine does
    assert any(line.startswith("| 768x576 | proposed |") for line in r.stdout.splitlines())
    r = _cli("speed", "--data", str(data_root), "--frames", "796")  # PETS09 has 795
    assert r.returncode == 2 and "[2, 795]" in r.stderr, r.stderr


def test_speed_errors_are_clear(tmp_path: Path) -> None:
    r = _cli("speed", "--data", str(tmp_path))
    assert r.returncode == 2 and "PETS09 not found" in r.stderr
    r = _cli("speed", "--repeats", "0")
    assert r.returncode == 2 and "--repeats" in r.stderr
