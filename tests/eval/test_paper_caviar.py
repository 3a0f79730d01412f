"""The ``paper`` command picks up a CAVIAR clip as soon as its video is next to its XML."""

from __future__ import annotations

from pathlib import Path

from flowsentry_eval import paper
from flowsentry_eval.datasets import load_video
from flowsentry_eval.paths import caviar_clips
from flowsentry_eval.report import _caviar_section

from tracker.synth import Scene, SceneObject


def _write_caviar_clip(folder: Path, frames: int = 80) -> Scene:
    """A synthetic walker written as a CAVIAR clip: a video and its XML ground truth
    (0-based frames, centre + size boxes, "walking" then "inactive" once it stops)."""
    obj = SceneObject(1, (16, 40), ((10, -16.0, 120.0), (60, 200.0, 120.0)))
    scene = Scene(width=384, height=288, frames=frames, objects=(obj,))
    folder.mkdir(parents=True)
    scene.write_video(folder / f"{folder.name}.avi", fps=25.0)
    rows = ["<dataset>"]
    for i in range(frames):
        rows.append(f'<frame number="{i}"><objectlist>')
        for g in scene.ground_truth(i):
            x1, y1, x2, y2 = g.box
            if x2 <= 0:
                continue
            mv = "walking" if g.moving else "inactive"
            rows.append(
                f'<object id="{g.id}"><box h="{y2 - y1}" w="{x2 - x1}" xc="{(x1 + x2) / 2}" '
                f'yc="{(y1 + y2) / 2}"/><hypothesislist><hypothesis id="1">'
                f"<movement>{mv}</movement></hypothesis></hypothesislist></object>"
            )
        rows.append("</objectlist></frame>")
    rows.append("</dataset>")
    (folder / f"{folder.name.lower()}gt.xml").write_text("\n".join(rows))
    return scene


def test_caviar_clips_need_a_video_and_an_xml(tmp_path: Path) -> None:
    _write_caviar_clip(tmp_path / "CAVIAR" / "Walk1")
    (tmp_path / "CAVIAR" / "Browse1").mkdir()
    (tmp_path / "CAVIAR" / "Browse1" / "br1gt.xml").write_text("<dataset/>")  # no video
    clips = caviar_clips(tmp_path)
    assert [(n, v.name, g.name) for n, v, g in clips] == [("Walk1", "Walk1.avi", "walk1gt.xml")]
    assert caviar_clips(tmp_path / "nowhere") == []


def test_caviar_jobs_run_and_render(tmp_path: Path) -> None:
    scene = _write_caviar_clip(tmp_path / "CAVIAR" / "Walk1")
    visible = [g for i in range(len(scene)) for g in scene.ground_truth(i) if g.box[2] > 0]
    moving = [g for g in visible if g.moving]
    assert 0 < len(moving) < len(visible)
    ((name, video, gt),) = caviar_clips(tmp_path)
    jobs = [j for j in paper.build_jobs({}, (name,)) if j.group == "caviar"]
    assert {(j.method, j.moving_only) for j in jobs} == {
        (m, mo) for m in paper.CAVIAR_METHODS for mo in (False, True)
    }
    paper._SRC.raw[name] = load_video(video)
    paper._SRC.gt[name] = gt
    try:
        runs = []
        for job in jobs:
            if job.method in ("proposed", "mog2"):
                j, res = paper._run_job(job)
                runs.append({"job": paper._job_dict(j), **res})
    finally:
        del paper._SRC.raw[name], paper._SRC.gt[name]
        paper._SRC.cache.clear()
    by = {(r["method"], r["job"]["moving_only"]): r for r in runs}
    # the walker stops at frame 60: its "inactive" boxes are left out of the moving count
    assert by["proposed", False]["hit"]["tp"] + by["proposed", False]["hit"]["fn"] == len(visible)
    assert by["proposed", True]["hit"]["tp"] + by["proposed", True]["hit"]["fn"] == len(moving)
    assert by["proposed", True]["hit"]["f1"] > 0.6
    text = "\n".join(_caviar_section({"runs": runs}))
    assert "| Walk1 (3) | proposed (ours) |" in text and "MOG2" in text


def test_missing_caviar_videos_are_said_not_run() -> None:
    text = "\n".join(_caviar_section({"runs": [], "caviar_dir": "/data/CAVIAR"}))
    assert "Not run" in text and "/data/CAVIAR" in text


def test_a_broken_caviar_video_stops_paper_at_once(data_root: Path, tmp_path: Path) -> None:
    import subprocess
    import sys

    data = tmp_path / "data"
    (data / "CAVIAR" / "Walk1").mkdir(parents=True)
    (data / "PETS2009").symlink_to(data_root / "PETS2009")
    (data / "CAVIAR" / "Walk1" / "Walk1.mpg").write_bytes(b"\0not a video" * 100)
    (data / "CAVIAR" / "Walk1" / "wk1gt.xml").write_text("<dataset/>")
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "flowsentry_eval",
            "paper",
            "--data",
            str(data),
            "--out",
            str(tmp_path / "out"),
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert r.returncode == 2
    assert "error:" in r.stderr and "Walk1.mpg" in r.stderr and "Traceback" not in r.stderr
