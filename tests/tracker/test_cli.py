from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import cv2
from flowsentry_eval.datasets import read_mot


def test_offline_cli_writes_video_jsonl_and_mot(tmp_path: Path) -> None:
    out, jl, mot = tmp_path / "a.avi", tmp_path / "t.jsonl", tmp_path / "t.txt"
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "tracker",
            "synthetic://demo",
            "--max-frames",
            "80",
            "--out",
            str(out),
            "--jsonl",
            str(jl),
            "--mot",
            str(mot),
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert r.returncode == 0, r.stderr
    assert "80 frames" in r.stderr
    lines = [json.loads(x) for x in jl.read_text().splitlines()]
    assert len(lines) == 80 and lines[-1]["frame_index"] == 79
    assert any(line["tracks"] for line in lines)
    cap = cv2.VideoCapture(str(out))
    assert int(cap.get(cv2.CAP_PROP_FRAME_COUNT)) == 80
    tracks = read_mot(mot)
    assert tracks and max(tracks) <= 79


def test_offline_cli_reports_unreadable_input(tmp_path: Path) -> None:
    r = subprocess.run(
        [sys.executable, "-m", "tracker", str(tmp_path / "missing.mp4")],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert r.returncode != 0 and "cannot be opened" in r.stderr
