"""``python -m tracker.eval suite``: the tracker on every clip, beside plain background
subtraction.

The clips are found, not listed: every folder of the data folder with a MOTChallenge
``seqinfo.ini``, a video and a ``gt.txt`` (its ``frameRate`` is the clip's rate; a
``gt_vis025.txt`` beside it is scored too and is the clip's headline ground truth, because
a motion tracker cannot see people the ground truth marks as hidden), every CAVIAR folder
with its video, and the synthetic scenes of :mod:`tracker.synth`. Each is scored with the
protocol of :mod:`tracker.eval.metrics` (Hungarian one-to-one per frame; IoU >= 0.5 and
the centre-hit rule), plus MOTA / IDF1 / HOTA and the time to the first correct box of
each person, for the tracker's defaults and for the MOG2 baseline
(:class:`tracker.baselines.MOG2Baseline`).

Variants of the real clips (another frame rate, another size, a swaying camera) are scored
beside them but kept out of the averages: they are the same people again.
"""

from __future__ import annotations

import configparser
import json
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from tracker import Box, TrackerConfig, boxes, demo_scene, street_scene

from .clip import Clip, prepare, scene_clip
from .datasets import GtBox, load_video
from .metrics import TrackedBox, evaluate, first_reports
from .paths import VIDEO_SUFFIXES, caviar_clips
from .runner import make_method, pool_map
from .variants import resize, sway

SYNTHETIC_FPS = 25.0
METHODS = ("proposed", "mog2")  # the tracker beside plain background subtraction


@dataclass(frozen=True)
class SuiteClip:
    """A clip of the suite: its video (None for a synthetic scene), its ground-truth files
    as ``(label, path)`` (the first is the headline one) and its frame rate."""

    name: str
    fps: float
    video: Path | None = None
    gts: tuple[tuple[str, Path], ...] = ()
    scene: str | None = None


@dataclass(frozen=True)
class Variant:
    """A clip seen another way: every ``step``-th frame (a lower frame rate), resized to
    ``size``, or under a camera that sways by ``sway_px``."""

    label: str
    clip: str
    step: int = 1
    size: tuple[int, int] | None = None
    sway_px: float = 0.0


SCENES: dict[str, Callable[[], Any]] = {
    "synthetic demo": demo_scene,
    "synthetic street": street_scene,
}
VARIANTS = (
    Variant("MOT17-09 at 10 fps (every 3rd frame)", "MOT17-09", step=3),
    Variant("MOT17-09 at 640x360", "MOT17-09", size=(640, 360)),
    Variant("PETS09-S2L1, camera swaying 5 px", "PETS09-S2L1", sway_px=5.0),
)


def discover(data: Path) -> list[SuiteClip]:
    """Every clip with ground truth under ``data`` (see the module docstring), then the
    synthetic scenes."""
    out: list[SuiteClip] = []
    for ini in sorted(data.rglob("seqinfo.ini")) if data.is_dir() else []:
        folder = ini.parent
        videos = sorted(f for f in folder.iterdir() if f.suffix.lower() in VIDEO_SUFFIXES)
        if not videos or not (folder / "gt.txt").is_file():
            continue
        info = configparser.ConfigParser()
        info.read(ini)
        seq = info["Sequence"] if info.has_section("Sequence") else {}
        name = folder.name if folder.name.startswith("MOT") else seq.get("name", folder.name)
        gts = [("all", folder / "gt.txt")]
        if (folder / "gt_vis025.txt").is_file():
            gts.insert(0, ("vis>=0.25", folder / "gt_vis025.txt"))
        out.append(SuiteClip(name, float(seq.get("frameRate", 25)), videos[0], tuple(gts)))
    for name, video, xml in caviar_clips(data):
        out.append(SuiteClip(name, 25.0, video, (("all", xml),)))
    out += [SuiteClip(name, SYNTHETIC_FPS, scene=name) for name in SCENES]
    return out


@dataclass
class _Loaded:
    """Clips in memory (filled before the worker processes fork, so they share it)."""

    clips: dict[str, list[Clip]] = field(default_factory=dict)  # one Clip per gt file


_LOADED = _Loaded()


def load(clips: list[SuiteClip], variants: tuple[Variant, ...] = VARIANTS) -> list[str]:
    """Decode every clip and variant into memory; returns the row names, in order."""
    names = []
    for c in clips:
        if c.scene is not None:
            _LOADED.clips[c.name] = [scene_clip(SCENES[c.scene](), c.name)]
        else:
            print(f"decoding {c.video} ...", file=sys.stderr)
            assert c.video is not None
            raw = [cv2.cvtColor(f, cv2.COLOR_BGR2GRAY) for f in load_video(c.video)]
            _LOADED.clips[c.name] = [prepare(c.video, p, raw_frames=raw) for _, p in c.gts]
        names.append(c.name)
    known = {c.name: c for c in clips}
    for v in variants:
        if v.clip in known:
            _LOADED.clips[v.label] = [_variant(clip, v) for clip in _LOADED.clips[v.clip]]
            names.append(v.label)
    return names


def _variant(clip: Clip, v: Variant) -> Clip:
    frames = clip.frames[:: v.step]
    gt = {i: clip.gt.get(f, []) for i, f in enumerate(range(0, len(clip.frames), v.step))}
    if v.size is not None:
        sx, sy = v.size[0] / clip.size[0], v.size[1] / clip.size[1]
        frames = [resize(f, v.size) for f in frames]
        gt = {
            f: [(i, (b[0] * sx, b[1] * sy, b[2] * sx, b[3] * sy)) for i, b in g]
            for f, g in gt.items()
        }
    if v.sway_px:
        moved = [sway(f, i, v.sway_px) for i, f in enumerate(frames)]
        frames = [f for f, _ in moved]
        gt = {
            f: [(i, boxes.shifted(b, *d)) for i, b in g]
            for (f, g), (_, d) in zip(sorted(gt.items()), moved, strict=False)
        }
    raw = {f: [GtBox(i, b) for i, b in g] for f, g in gt.items()}
    return Clip(v.label, list(frames), gt, raw)


Job = tuple[str, str, tuple[tuple[str, Any], ...], int]
"""``(clip or variant name, method, parameters, first frame)``: the method starts cold at
that frame and runs to the end of the clip."""


def _run(job: Job) -> dict[str, Any]:
    """Run one method on one clip; score it against each of the clip's ground truths."""
    cv2.setNumThreads(1)
    name, method, params, start = job
    clips = _LOADED.clips[name]
    m = make_method(method, dict(params))
    m.reset()
    pred: dict[int, list[TrackedBox]] = {}
    frames = list(range(start, len(clips[0].frames)))
    t0 = time.perf_counter()
    for i in frames:
        pred[i] = [TrackedBox(t.box, t.id) for t in m.step(clips[0].frames[i]).tracks]
    ms = (time.perf_counter() - t0) * 1000.0 / len(frames)
    pred_boxes: dict[int, list[Box]] = {f: [p.box for p in v] for f, v in pred.items()}
    scores = []
    for clip in clips:
        ev = evaluate(clip.gt, pred, frames, with_ids=method == "proposed")
        fr = first_reports(clip.gt, pred_boxes, frames)
        scores.append(
            {
                "hit": ev.hit.as_dict(),
                "iou50": ev.iou50.as_dict(),
                **ev.identity(),
                "first": {
                    "delays": list(fr.delays),
                    "missed": fr.missed,
                    "delays_at_start": list(fr.delays_at_start),
                    "missed_at_start": fr.missed_at_start,
                },
            }
        )
    return {
        "clip": name,
        "method": method,
        "params": dict(params),
        "start": start,
        "ms": ms,
        "scores": scores,
    }


def run_jobs(jobs: list[Job], workers: int, label: str) -> list[dict[str, Any]]:
    """Run jobs in a pool of forked workers (the clips loaded before)."""
    return pool_map(_run, jobs, workers, label)


def run_suite(data: Path, workers: int) -> dict[str, Any]:
    """Every clip and variant, the tracker's defaults and the MOG2 baseline's."""
    # Single-threaded OpenCV before the workers fork: a child inherits the parent's thread
    # pool state without its threads, and its first parallel call would wait forever.
    cv2.setNumThreads(1)
    clips = discover(data)
    names = load(clips)
    jobs: list[Job] = [(n, m, (), 0) for n in names for m in METHODS]
    runs = run_jobs(jobs, workers, "suite")
    info = {c.name: c for c in clips}
    rows = []
    for n in names:
        c = info.get(n) or info[next(v.clip for v in VARIANTS if v.label == n)]
        variant = next((v for v in VARIANTS if v.label == n), None)
        fps = c.fps / (variant.step if variant else 1)
        labels = [g for g, _ in c.gts] or ["exact"]
        by_method = {r["method"]: r for r in runs if r["clip"] == n}
        for k, gt_label in enumerate(labels):
            rows.append(
                {
                    "clip": n,
                    "gt": gt_label,
                    "headline": k == 0,
                    "kind": "variant" if variant else ("synthetic" if c.scene else "real"),
                    "fps": fps,
                    "frames": len(_LOADED.clips[n][0].frames),
                    "size": list(_LOADED.clips[n][0].size),
                    **{m: {"ms": r["ms"], **r["scores"][k]} for m, r in by_method.items()},
                }
            )
    return {"rows": rows, "tracker_defaults": TrackerConfig().to_dict()}


def _first(row: dict[str, Any], method: str) -> str:
    f = row[method]["first"]
    fps = row["fps"]

    def med(d: list[int]) -> str:
        return f"{np.median(d) / fps:.1f} s" if d else "—"

    start = f"{med(f['delays_at_start'])} ({len(f['delays_at_start'])}/" + (
        f"{len(f['delays_at_start']) + f['missed_at_start']})"
    )
    return f"{med(f['delays'])}; at start {start}"


def markdown(doc: dict[str, Any]) -> list[str]:
    """The suite's tables (per clip, then macro average and worst clip)."""
    rows = doc["rows"]
    lines = [
        "| clip | gt | size, fps | hit F | IoU-0.5 F (P / R) | MOTA | IDF1 | HOTA | "
        "first report, median (in view at start: median, found / there) | ms/frame |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        p = r["proposed"]
        lines.append(
            f"| {r['clip']} | {r['gt']} | {r['size'][0]}x{r['size'][1]}, {r['fps']:g} | "
            f"{p['hit']['f1']:.3f} | **{p['iou50']['f1']:.3f}** ({p['iou50']['precision']:.2f} / "
            f"{p['iou50']['recall']:.2f}) | {p['mota']:.3f} | {p['idf1']:.3f} | {p['hota']:.3f} | "
            f"{_first(r, 'proposed')} | {p['ms']:.2f} |"
        )
    lines += [
        "",
        "Beside the MOG2 baseline (same matcher, same frames):",
        "",
        "| clip | gt | tracker hit F | MOG2 hit F | tracker IoU-0.5 F | MOG2 IoU-0.5 F | gain | "
        "MOG2 first report | MOG2 ms/frame |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        p, b = r["proposed"], r["mog2"]
        lines.append(
            f"| {r['clip']} | {r['gt']} | {p['hit']['f1']:.3f} | {b['hit']['f1']:.3f} | "
            f"{p['iou50']['f1']:.3f} | {b['iou50']['f1']:.3f} | "
            f"**{p['iou50']['f1'] - b['iou50']['f1']:+.3f}** | {_first(r, 'mog2')} | "
            f"{b['ms']:.2f} |"
        )
    lines += ["", *summary_lines(rows)]
    return lines


def summary_lines(rows: list[dict[str, Any]]) -> list[str]:
    """Macro average and worst clip over the headline rows, real clips and synthetic
    scenes apart."""
    out = []
    for kind, title in (("real", "real clips"), ("synthetic", "synthetic scenes")):
        sel = [r for r in rows if r["headline"] and r["kind"] == kind]
        if not sel:
            continue
        for m, mname in (("proposed", "tracker"), ("mog2", "MOG2")):
            iou = [r[m]["iou50"]["f1"] for r in sel]
            hit = [r[m]["hit"]["f1"] for r in sel]
            worst = min(sel, key=lambda r: r[m]["iou50"]["f1"])
            out.append(
                f"* {mname}, {title} ({len(sel)}): macro IoU-0.5 F **{np.mean(iou):.3f}**, hit F "
                f"{np.mean(hit):.3f}; worst clip {worst['clip']} ({worst['gt']}): IoU-0.5 F "
                f"**{worst[m]['iou50']['f1']:.3f}**, hit F {worst[m]['hit']['f1']:.3f}"
            )
    return out


def run_command(
    data: Path, build: Callable[[Path, int], dict[str, Any]], workers: int
) -> dict[str, Any] | None:
    """``build(data, workers)`` for a command line, with its time in ``elapsed_s``; None,
    the reason printed, when the data folder is missing or a clip cannot be read."""
    if not data.is_dir():
        print(f"error: data folder {data} not found", file=sys.stderr)
        return None
    t0 = time.perf_counter()
    try:
        doc = build(data, workers)
    except (ValueError, OSError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return None
    doc["elapsed_s"] = round(time.perf_counter() - t0, 1)
    return doc


def main(data: Path, out: Path | None, workers: int) -> int:
    doc = run_command(data, run_suite, workers)
    if doc is None:
        return 2
    text = "\n".join(markdown(doc)) + "\n"
    print(text)
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
        (out / "suite.json").write_text(json.dumps(doc, indent=1))
        (out / "suite.md").write_text(text)
        print(f"wrote {out / 'suite.md'} and suite.json", file=sys.stderr)
    return 0
