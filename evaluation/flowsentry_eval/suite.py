"""``python -m flowsentry_eval suite``: the tracker on every clip, beside plain background
subtraction.

The clips are found, not listed: every folder of the data folder with a MOTChallenge
``seqinfo.ini``, a video and a ``gt.txt`` (its ``frameRate`` is the clip's rate; a
``gt_vis025.txt`` beside it is scored too and is the clip's headline ground truth, because
a motion tracker cannot see people the ground truth marks as hidden), every CAVIAR folder
with its video, and the synthetic scenes of :mod:`tracker.synth`. Each is scored with the
protocol of :mod:`flowsentry_eval.metrics` (Hungarian one-to-one per frame; IoU >= 0.5 and
the centre-hit rule), plus MOTA / IDF1 / HOTA and the time to the first correct box of
each person, for the tracker's defaults and for the MOG2 baseline
(:class:`flowsentry_eval.baselines.MOG2Baseline`).

Variants of the real clips (another frame rate, another size, a swaying camera) are scored
beside them but kept out of the averages: they are the same people again.
"""

from __future__ import annotations

import configparser
import functools
import json
import re
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from tracker import (
    NUISANCE_KINDS,
    Box,
    TrackerConfig,
    boxes,
    demo_scene,
    nuisance_scene,
    random_scene,
    street_scene,
)

from . import counting, nuisance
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
    # A CDnet-layout folder (per-pixel truth, no boxes); its frames from ``video`` if set.
    cdnet: Path | None = None

    @property
    def kind(self) -> str:
        if self.cdnet is not None or self.scene in NUISANCE_SCENES:
            return "nuisance"
        if self.scene in RANDOM_SCENES:
            return "random"
        return "synthetic" if self.scene else "real"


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
# The nuisance scenes (60 s each, with and without walkers); branches at three sways.
_BRANCHES = {"slow, wide": (15.0, 0.2), "medium": (6.0, 0.6), "fast, small": (2.0, 2.0)}
NUISANCE_SCENES: dict[str, Callable[[], Any]] = {
    f"nuisance {kind}{label}{' + walkers' if walkers else ''}": functools.partial(
        nuisance_scene, kind, walkers, amplitude_px=af[0], freq_hz=af[1]
    )
    for kind in NUISANCE_KINDS
    for label, af in (
        {f" ({k})": v for k, v in _BRANCHES.items()} if kind == "branches" else {"": (6.0, 0.6)}
    ).items()
    for walkers in (False, True)
}
RANDOM_SEEDS = 40


def random_name(seed: int) -> str:
    """The row name of the random scene drawn from ``seed`` (any seed: those past
    ``RANDOM_SEEDS`` are the held-out scenes of ``benchmarks/random_scenes.py``)."""
    return f"random {seed:02d}"


RANDOM_SCENES: dict[str, Callable[[], Any]] = {
    random_name(seed): functools.partial(random_scene, seed) for seed in range(RANDOM_SEEDS)
}
ALL_SCENES = {**SCENES, **NUISANCE_SCENES, **RANDOM_SCENES}
VARIANTS = (
    Variant("MOT17-09 at 10 fps (every 3rd frame)", "MOT17-09", step=3),
    Variant("MOT17-09 at 640x360", "MOT17-09", size=(640, 360)),
    Variant("PETS09-S2L1, camera swaying 5 px", "PETS09-S2L1", sway_px=5.0),
)


SCENE_SETS = {"all": ALL_SCENES, "basic": SCENES}
"""The synthetic scenes a run takes: every one (the suite), or the demo and street scenes
(the leave-one-clip-out sweep, quick checks)."""


def discover(data: Path, scenes: str = "all") -> list[SuiteClip]:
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
    for folder in sorted(data.rglob("groundtruth")) if data.is_dir() else []:
        cd = folder.parent
        if (cd / "input").is_dir():
            out.append(SuiteClip(f"CDnet {cd.name}", 25.0, cdnet=cd))
            # The same frames as a camera sends them: the folder's compressed copy, if any.
            for video in sorted(f for f in cd.iterdir() if f.suffix.lower() in VIDEO_SUFFIXES)[:1]:
                out.append(SuiteClip(f"CDnet {cd.name} ({video.name})", 25.0, video, cdnet=cd))
    out += [SuiteClip(name, SYNTHETIC_FPS, scene=name) for name in SCENE_SETS[scenes]]
    return out


@dataclass
class _Loaded:
    """Clips in memory (filled before the worker processes fork, so they share it)."""

    clips: dict[str, list[Clip]] = field(default_factory=dict)  # one Clip per gt file
    labels: dict[str, list[nuisance.Labels]] = field(default_factory=dict)  # per-pixel truth


_LOADED = _Loaded()


def load(clips: list[SuiteClip], variants: tuple[Variant, ...] = VARIANTS) -> list[str]:
    """Decode every clip and variant into memory; returns the row names, in order."""
    names = []
    for c in clips:
        if c.scene is not None:
            if c.scene in SCENES:  # the rest are rendered in the workers (memory)
                _LOADED.clips[c.name] = [scene_clip(SCENES[c.scene](), c.name)]
        elif c.cdnet is not None:
            print(f"reading {c.cdnet} ...", file=sys.stderr)
            frames, labels = nuisance.read_cdnet(c.cdnet)
            if c.video is not None:
                frames = [cv2.cvtColor(f, cv2.COLOR_BGR2GRAY) for f in load_video(c.video)]
                if len(frames) != len(labels):
                    raise ValueError(f"{c.video}: {len(frames)} frames, {len(labels)} truth masks")
            _LOADED.clips[c.name] = [Clip(c.name, frames, {}, {})]
            _LOADED.labels[c.name] = labels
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


def row_clips(name: str) -> tuple[list[Clip], list[nuisance.Labels] | None]:
    """The clip(s) of a row and its per-pixel truth (None: none)."""
    if name in _LOADED.clips:
        return _LOADED.clips[name], _LOADED.labels.get(name)
    if name in ALL_SCENES:
        scene = ALL_SCENES[name]()
    elif held_out := re.fullmatch(r"random (\d+)", name):
        scene = random_scene(int(held_out.group(1)))
    else:
        raise KeyError(f"no clip or scene named {name!r}")
    labels = nuisance.scene_labels(scene) if name in NUISANCE_SCENES else None
    return [scene_clip(scene, name)], labels


def _run(job: Job) -> dict[str, Any]:
    """Run one method on one clip; score it against each of the clip's ground truths (and
    its per-pixel truth, and its line counts where its ground truth has tracks)."""
    cv2.setNumThreads(1)
    name, method, params, start = job
    clips, labels = row_clips(name)
    m = make_method(method, dict(params))
    m.reset()
    frames = list(range(start, len(clips[0].frames)))
    t0 = time.perf_counter()
    per_frame, origins = counting.reported(m.step, ((i, clips[0].frames[i]) for i in frames))
    pred = {i: [TrackedBox(t.box, t.id) for t in now] for i, now in per_frame.items()}
    ms = (time.perf_counter() - t0) * 1000.0 / len(frames)
    pred_boxes: dict[int, list[Box]] = {f: [p.box for p in v] for f, v in pred.items()}
    by_id = {f: [(p.track_id, p.box) for p in v] for f, v in pred.items()}
    with_ids = method == "proposed"  # the baselines' boxes carry no track ids
    extra: dict[str, Any] = {}
    if labels is not None:
        extra["nuisance"] = nuisance.score(labels, by_id, frames, with_ids=with_ids)
    if with_ids:  # crossings need tracks
        truth = counting.tracks_of(clips[-1].gt)  # the full ground truth: hidden people count
        lines = counting.auto_lines(truth, *clips[0].size)
        if lines:
            tracks = counting.tracks_of(by_id)
            extra["counting"] = counting.score(truth, tracks, lines, *clips[0].size, origins)
    scores = []
    for clip in clips if clip_has_boxes(clips) else []:
        ev = evaluate(clip.gt, pred, frames, with_ids=with_ids)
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
        "frames": len(clips[0].frames),
        "size": list(clips[0].size),
        **extra,
    }


def clip_has_boxes(clips: list[Clip]) -> bool:
    """Whether a row has ground-truth boxes (a CDnet clip has per-pixel truth only; a
    nuisance scene without walkers has none, and every box there is false)."""
    return any(clip.gt.get(f) for clip in clips for f in clip.gt)


def run_jobs(jobs: list[Job], workers: int, label: str) -> list[dict[str, Any]]:
    """Run jobs in a pool of forked workers (the clips loaded before)."""
    return pool_map(_run, jobs, workers, label)


def run_suite(
    data: Path, workers: int, scenes: str = "all", changes: dict[str, Any] | None = None
) -> dict[str, Any]:
    """Every clip and variant, the tracker's defaults (with ``changes``, that
    configuration) and the MOG2 baseline's."""
    # Single-threaded OpenCV before the workers fork: a child inherits the parent's thread
    # pool state without its threads, and its first parallel call would wait forever.
    cv2.setNumThreads(1)
    clips = discover(data, scenes)
    names = load(clips)
    settings = tuple(sorted((changes or {}).items()))
    jobs: list[Job] = [
        (n, m, settings if m == "proposed" else (), 0) for n in names for m in METHODS
    ]
    runs = run_jobs(jobs, workers, "suite")
    info = {c.name: c for c in clips}
    rows = []
    for n in names:
        c = info.get(n) or info[next(v.clip for v in VARIANTS if v.label == n)]
        variant = next((v for v in VARIANTS if v.label == n), None)
        fps = c.fps / (variant.step if variant else 1)
        by_method = {r["method"]: r for r in runs if r["clip"] == n}
        first = next(iter(by_method.values()))
        n_scores = len(first["scores"])
        labels = ([g for g, _ in c.gts] or ["exact"])[:n_scores] or ["none"]
        for k, gt_label in enumerate(labels):
            per_method = {}
            for m, r in by_method.items():
                d = {"ms": r["ms"], **(r["scores"][k] if r["scores"] else {})}
                if k == 0:
                    d.update({key: r[key] for key in ("nuisance", "counting") if key in r})
                per_method[m] = d
            rows.append(
                {
                    "clip": n,
                    "gt": gt_label,
                    "headline": k == 0,
                    "kind": "variant" if variant else c.kind,
                    "fps": fps,
                    "frames": first["frames"],
                    "size": first["size"],
                    **per_method,
                }
            )
    return {
        "rows": rows,
        "tracker_defaults": TrackerConfig().to_dict(),
        "tracker_changes": dict(settings),
    }


def _first(row: dict[str, Any], method: str) -> str:
    f = row[method]["first"]
    fps = row["fps"]

    def med(d: list[int]) -> str:
        return f"{np.median(d) / fps:.1f} s" if d else "—"

    start = f"{med(f['delays_at_start'])} ({len(f['delays_at_start'])}/" + (
        f"{len(f['delays_at_start']) + f['missed_at_start']})"
    )
    return f"{med(f['delays'])}; at start {start}"


def _boxed(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    return [r for r in rows if "iou50" in r["proposed"]]


def markdown(doc: dict[str, Any]) -> list[str]:
    """The suite's tables (per clip, then line counts, nuisance motion, macro averages and
    worst clips)."""
    rows = doc["rows"]
    boxed = _boxed(rows)
    changes = doc.get("tracker_changes") or {}
    lines = [f"The tracker with {_changed(changes)}.", ""] if changes else []
    lines += [
        "| clip | gt | size, fps | hit F | IoU-0.5 F (P / R) | MOTA | IDF1 | HOTA | "
        "first report, median (in view at start: median, found / there) | ms/frame |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in boxed:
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
    for r in boxed:
        p, b = r["proposed"], r["mog2"]
        lines.append(
            f"| {r['clip']} | {r['gt']} | {p['hit']['f1']:.3f} | {b['hit']['f1']:.3f} | "
            f"{p['iou50']['f1']:.3f} | {b['iou50']['f1']:.3f} | "
            f"**{p['iou50']['f1'] - b['iou50']['f1']:+.3f}** | {_first(r, 'mog2')} | "
            f"{b['ms']:.2f} |"
        )
    lines += ["", *counting_lines(rows), "", *nuisance_lines(rows), "", *summary_lines(rows)]
    return lines


def _changed(changes: dict[str, Any]) -> str:
    return ", ".join(f"`{k}` = {v!r}" for k, v in changes.items())


def counting_lines(rows: list[dict[str, Any]]) -> list[str]:
    """Line counts per clip (:mod:`flowsentry_eval.counting`), with identity beside them."""
    out = [
        "Line counts (the lines the ground truth crosses most; truth = the same rule on the "
        f"ground-truth tracks, with a dead band of {counting.TRUTH_BAND:g} of the box height; "
        f"matched: the tracker's crossings paired one by one with true ones in the same "
        f"direction, at most {counting.MATCH_FRAMES} frames apart; boxes alone: the same "
        "lines counted on the reported boxes alone and on the truth's, as PAPER.md writes "
        "the rule, no dead band, no second estimate of the feet, no origin):",
        "",
        "| clip | lines | crossings | truth in / out | tracker in / out | accuracy | "
        "matched: recall / precision | boxes alone: truth in / out, tracker, accuracy | "
        "IDF1 | ID switches per crossing |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        c = r["proposed"].get("counting")
        if not r["headline"] or not c or not c["crossings"]:
            continue
        names = ", ".join(x["line"] for x in c["lines"])
        tin, pin = _in_out(c, "truth"), _in_out(c, "tracker")
        sw = r["proposed"].get("id_switches")
        per = f"{sw / c['crossings']:.2f}" if sw is not None else "—"
        idf1 = f"{r['proposed']['idf1']:.3f}" if "idf1" in r["proposed"] else "—"
        prec = f"{c['matched'] / c['counted']:.2f}" if c["counted"] else "—"
        out.append(
            f"| {r['clip']} | {names} | {c['crossings']} | {tin} | {pin} | "
            f"**{c['accuracy']:.2f}** | {c['matched'] / c['crossings']:.2f} / {prec} | "
            f"{_boxes_alone(c)} | {idf1} | {per} |"
        )
    return out


def _in_out(c: dict[str, Any], key: str) -> str:
    """A clip's ``key`` counts (:func:`counting.score`) as ``in / out`` per line."""
    return "; ".join(f"{x[key]['in']} / {x[key]['out']}" for x in c["lines"])


def _boxes_alone(c: dict[str, Any]) -> str:
    """The ``boxes alone`` cell of a clip's line counts (:func:`counting.score`)."""
    acc = c.get("boxes_accuracy")
    if acc is None:
        return "—"
    return f"{_in_out(c, 'boxes_truth')}, {_in_out(c, 'boxes_tracker')}, **{acc:.2f}**"


def nuisance_lines(rows: list[dict[str, Any]]) -> list[str]:
    """Nuisance motion per clip (:mod:`flowsentry_eval.nuisance`), MOG2 beside the tracker."""
    out = [
        "Nuisance motion (false track: a box under 5 % truth-moving in most of its frames; "
        "found: truth regions matched by a box at IoU >= 0.5):",
        "",
        "| clip | tracker false tracks / tracks | false boxes per 100 frames | regions found "
        "(by one box) | MOG2 false tracks / tracks | MOG2 false boxes per 100 | MOG2 found |",
        "|---|---|---|---|---|---|---|",
    ]

    def found(v: float | None) -> str:
        return "—" if v is None else f"{v:.2f}"

    def tracks(n: dict[str, Any]) -> str:
        return "—" if n["tracks"] is None else f"{n['false_tracks']} / {n['tracks']}"

    for r in rows:
        p, b = r["proposed"].get("nuisance"), r["mog2"].get("nuisance")
        if not p or not b:
            continue
        out.append(
            f"| {r['clip']} | **{p['false_tracks']}** / {p['tracks']} | "
            f"{p['false_boxes_per_100']:.1f} | {found(p['found'])} ({found(p['found_once'])}) | "
            f"{tracks(b)} | {b['false_boxes_per_100']:.1f} | "
            f"{found(b['found'])} |"
        )
    return out


def summary_lines(rows: list[dict[str, Any]]) -> list[str]:
    """Macro average and worst clip over the headline rows, by kind of clip; for the random
    scenes also their worst tenth; the worst line counts."""
    out = []
    kinds = (
        ("real", "real clips"),
        ("synthetic", "synthetic scenes"),
        ("random", "random scenes"),
        ("nuisance", "nuisance scenes with walkers"),
    )
    for kind, title in kinds:
        sel = [r for r in _boxed(rows) if r["headline"] and r["kind"] == kind]
        if not sel:
            continue
        for m, mname in (("proposed", "tracker"), ("mog2", "MOG2")):
            iou = sorted(r[m]["iou50"]["f1"] for r in sel)
            hit = [r[m]["hit"]["f1"] for r in sel]
            worst = min(sel, key=lambda r: r[m]["iou50"]["f1"])
            tenth = (
                f"; worst tenth {np.mean(iou[: max(1, len(iou) // 10)]):.3f}"
                if len(sel) >= 10
                else ""
            )
            out.append(
                f"* {mname}, {title} ({len(sel)}): macro IoU-0.5 F **{np.mean(iou):.3f}**, hit F "
                f"{np.mean(hit):.3f}; worst clip {worst['clip']} ({worst['gt']}): IoU-0.5 F "
                f"**{worst[m]['iou50']['f1']:.3f}**, hit F {worst[m]['hit']['f1']:.3f}{tenth}"
            )
    for kind, title in kinds[:3]:
        counted = [
            (r["clip"], r["proposed"]["counting"])
            for r in rows
            if r["headline"]
            and r["kind"] == kind
            and r["proposed"].get("counting", {}).get("crossings")
        ]
        if counted:
            recall = np.mean([c["matched"] / c["crossings"] for _, c in counted])
            out.append(
                f"* line counts, {title} ({len(counted)}): "
                f"{_worst_counts(counted, 'accuracy')}; crossings matched, mean recall "
                f"{recall:.2f}; boxes alone: {_worst_counts(counted, 'boxes_accuracy')}"
            )
    return out


def _worst_counts(counted: list[tuple[str, dict[str, Any]]], key: str) -> str:
    """Mean accuracy ``key`` over ``(clip, counting)``, the worst clip and, over 10 clips or
    more, the worst tenth."""
    acc = sorted((c[key], clip) for clip, c in counted if c.get(key) is not None)
    if not acc:
        return "—"
    tenth = (
        f"; worst tenth {np.mean([a for a, _ in acc[: max(1, len(acc) // 10)]]):.2f}"
        if len(acc) >= 10
        else ""
    )
    mean = np.mean([a for a, _ in acc])
    return f"mean accuracy **{mean:.2f}**; worst {acc[0][1]} **{acc[0][0]:.2f}**{tenth}"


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


def main(
    data: Path,
    out: Path | None,
    workers: int,
    scenes: str = "all",
    changes: dict[str, Any] | None = None,
) -> int:
    """``python -m flowsentry_eval suite [--out DIR] [--set NAME=VALUE ...]``: where
    ``DIR/results.json`` exists (the docs folder) and no setting is changed, its suite part
    is replaced and ``results.md`` rendered again; otherwise ``suite.json`` and ``suite.md``
    are written there."""
    run = functools.partial(run_suite, scenes=scenes, changes=changes)
    doc = run_command(data, run, workers)
    if doc is None:
        return 2
    text = "\n".join(markdown(doc)) + "\n"
    print(text)
    if out is not None:
        from .report import merge_part  # report renders the suite's tables: imports it

        out.mkdir(parents=True, exist_ok=True)
        if not changes and merge_part(out, "suite", doc):
            print(f"wrote {out / 'results.json'} and results.md", file=sys.stderr)
        else:
            (out / "suite.json").write_text(json.dumps(doc, indent=1))
            (out / "suite.md").write_text(text)
            print(f"wrote {out / 'suite.md'} and suite.json", file=sys.stderr)
    return 0
