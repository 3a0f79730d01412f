"""``python -m flowsentry_eval paper``: the paper's Tables 1-3 and parameter studies, regenerated,
then every clip beside the MOG2 baseline (:mod:`flowsentry_eval.suite`), the leave-one-clip-out
check of the defaults (:mod:`flowsentry_eval.loco`) and the feature-generator study
(:mod:`flowsentry_eval.generators`; ``python -m flowsentry_eval generators`` runs it alone).

Every run of the tables is one (method, parameters, size, noise, jitter) job on PETS 2009
S2.L1 view 1 (and on the CAVIAR clips when their videos are present). Jobs run in a process
pool (one process per core, each single-threaded OpenCV). Outputs: ``results.json``,
``results.md`` and the study plots as PNG, in ``--out``.
"""

from __future__ import annotations

import json
import os
import statistics
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from tracker import TrackerConfig

from . import generators
from .clip import Clip, prepare
from .datasets import load_video, read_ground_truth
from .loco import run_loco
from .paths import caviar_clips, pets_paths
from .report import merge_part, plots, render_markdown, speed_lines
from .runner import (
    SPEED_FRAMES,
    SPEED_REPEATS,
    Method,
    bare_lk_ms,
    make_method,
    pool_map,
    run,
    summary,
    time_method,
)
from .suite import run_suite
from .variants import NOISES

SMALL = (384, 288)
LARGE = (768, 576)


STUDIES: dict[str, tuple[str, list[Any]]] = {
    "window": ("window_frames", [1, 3, 5, 10, 15, 20, 30]),
    "alpha": ("distance_threshold_px", [1.0, 2.0, 3.0, 4.0, 6.0, 8.0, 12.0]),
    "tau": ("estimation_frames", [0, 5, 10, 20, 40, 80]),
}
TUNING: dict[str, tuple[str, list[Any]]] = {
    "lk": ("threshold_px", [0.5, 1.0, 2.0, 3.0]),
    "farneback": ("threshold_px", [0.5, 1.0, 2.0]),
    "mog2": ("var_threshold", [16.0, 32.0, 64.0]),
}


@dataclass(frozen=True)
class Job:
    group: str
    method: str
    params: tuple[tuple[str, Any], ...] = ()
    size: tuple[int, int] = SMALL
    noise: str | None = None
    jitter: float = 0.0
    clip: str = "PETS09-S2L1"
    moving_only: bool = False  # CAVIAR: only the boxes whose movement is not "inactive"


@dataclass
class _Sources:
    raw: dict[str, list[np.ndarray]] = field(default_factory=dict)
    gt: dict[str, Path] = field(default_factory=dict)
    cache: dict[tuple[str, tuple[int, int], str | None, float, bool], Clip] = field(
        default_factory=dict
    )


_SRC = _Sources()


def _clip(job: Job) -> Clip:
    key = (job.clip, job.size, job.noise, job.jitter, job.moving_only)
    if key not in _SRC.cache:
        if len(_SRC.cache) > 3:
            _SRC.cache.clear()
        _SRC.cache[key] = prepare(
            job.clip,
            _SRC.gt[job.clip],
            size=job.size,
            noise=job.noise,
            jitter_px=job.jitter,
            seed=0,
            raw_frames=_SRC.raw[job.clip],
            moving_only=job.moving_only,
        )
    return _SRC.cache[key]


def _run_job(job: Job) -> tuple[Job, dict[str, object]]:
    cv2.setNumThreads(1)
    clip = _clip(job)
    res = run(make_method(job.method, dict(job.params)), clip, job.method, job.method == "proposed")
    return job, res.as_dict()


def _pool_map(jobs: list[Job], workers: int, label: str) -> list[tuple[Job, dict[str, object]]]:
    # Jobs sharing a clip variant go to the same worker often enough to reuse its cache.
    jobs = sorted(jobs, key=lambda j: (j.size, j.noise or "", j.jitter))
    return pool_map(_run_job, jobs, workers, label)


def speed_table(
    repeats: int = SPEED_REPEATS, frames: int = SPEED_FRAMES
) -> dict[str, dict[str, object]]:
    """Per-method ms/frame at both sizes, with ratios to the bare-LK reference and to the
    plain-LK baseline.

    The reference and every method are timed in turn within each repeat, and a ratio is
    the median over the repeats of the ratio within a repeat: the speed of this shared
    machine drifts over seconds, and a ratio of two runs seconds apart carries that drift.
    """
    out: dict[str, dict[str, object]] = {}
    for size in (SMALL, LARGE):
        clip = _clip(Job("speed", "proposed", size=size))
        methods = ["proposed", "lk", "mog2"] + (["farneback"] if size == SMALL else [])
        times: dict[str, list[float]] = {m: [] for m in ["bare_lk", *methods]}
        for _ in range(repeats):
            times["bare_lk"].append(bare_lk_ms(clip.frames[:frames]))
            for m in methods:
                times[m] += time_method(_maker(m), clip, 1, frames)
        ref = summary(times["bare_lk"])
        row: dict[str, object] = {"bare_lk": {"mean_ms": ref[0], "sd_ms": ref[1]}}
        for m in methods:
            mean, sd = summary(times[m])
            row[m] = {
                "mean_ms": mean,
                "sd_ms": sd,
                "x_bare_lk": _median_ratio(times[m], times["bare_lk"]),
                "x_lk_baseline": _median_ratio(times[m], times["lk"]),
            }
        out[f"{size[0]}x{size[1]}"] = row
    return out


def _maker(method: str) -> Callable[[], Method]:
    return lambda: make_method(method, {})


def _median_ratio(a: list[float], b: list[float]) -> float:
    return float(statistics.median(x / y for x, y in zip(a, b, strict=True)))


CAVIAR_METHODS = ("proposed", "lk", "farneback", "mog2")


def build_jobs(tuned: dict[str, dict[str, Any]], caviar: tuple[str, ...] = ()) -> list[Job]:
    def p(name: str) -> tuple[tuple[str, Any], ...]:
        return tuple(sorted(tuned.get(name, {}).items()))

    jobs = [Job("table1", m, p(m), SMALL) for m in ("proposed", "lk", "farneback", "mog2")]
    jobs += [Job("table2", m, p(m), LARGE) for m in ("proposed", "hog", "haar", "mog2")]
    for noise in NOISES:
        jobs += [Job("table3", m, p(m), SMALL, noise) for m in ("proposed", "lk", "farneback")]
    jobs += [Job("jitter", m, p(m), SMALL, None, 2.0) for m in ("proposed", "lk")]
    for study, (param, values) in STUDIES.items():
        jobs += [Job(f"study_{study}", "proposed", ((param, v),), SMALL) for v in values]
    jobs += [
        Job("ablation", "lk", p("lk"), SMALL),
        Job("ablation", "proposed", (("estimation_frames", 0),), SMALL),
        Job("ablation", "proposed", (), SMALL),
    ]
    jobs += [
        Job("size_L_study_alpha", "proposed", (("distance_threshold_px", v),), LARGE)
        for v in STUDIES["alpha"][1]
    ]
    # CAVIAR (384x288 natively), all boxes and the "moving-only" count like the paper's.
    for name in caviar:
        for moving_only in (False, True):
            jobs += [
                Job("caviar", m, p(m), SMALL, clip=name, moving_only=moving_only)
                for m in CAVIAR_METHODS
            ]
    return jobs


def _load_sources(data: Path, caviar: list[tuple[str, Path, Path]]) -> bool:
    """Decode PETS09 and the ``caviar`` clips and read their ground truth into ``_SRC``
    before any run starts, so that a missing or broken file stops the command at once,
    saying which (False, the message printed)."""
    video, gt = pets_paths(data)
    if not video.exists() or not gt.exists():
        print(f"error: PETS09 not found under {data} (expected {video} and {gt})", file=sys.stderr)
        return False
    for name, cvideo, cgt in [("PETS09-S2L1", video, gt), *caviar]:
        print(f"decoding {cvideo} ...", file=sys.stderr)
        try:
            _SRC.raw[name] = load_video(cvideo)
            read_ground_truth(cgt)
        except (ValueError, OSError) as exc:
            print(f"error: {exc}", file=sys.stderr)
            return False
        _SRC.gt[name] = cgt
    return True


def main(data: Path, out: Path, workers: int) -> int:
    out.mkdir(parents=True, exist_ok=True)
    caviar = caviar_clips(data) if data.exists() else []
    if not _load_sources(data, caviar):
        return 2
    t_start = time.perf_counter()

    # 1. Baseline tuning (hit-rule F at 384x288), as the paper tuned its baselines.
    tune_jobs = [
        Job("tuning", m, ((param, v),), SMALL) for m, (param, vals) in TUNING.items() for v in vals
    ]
    tuning = _pool_map(tune_jobs, workers, "baseline tuning")
    tuned: dict[str, dict[str, Any]] = {}
    for m in TUNING:
        rows = [(j, r) for j, r in tuning if j.method == m]
        best = max(rows, key=lambda jr: jr[1]["hit"]["f1"])  # type: ignore[index]
        tuned[m] = dict(best[0].params)

    # 2. Tables and studies.
    results = _pool_map(
        build_jobs(tuned, tuple(name for name, _, _ in caviar)), workers, "tables and studies"
    )

    # 3. Speed, in this process, single-threaded.
    print("speed ...", file=sys.stderr)
    speed = speed_table()

    # 4. Every clip beside MOG2, and the leave-one-clip-out check of the defaults.
    suite = run_suite(data, workers)
    loco = run_loco(data, workers)
    study = generators.run_study(data, workers)
    elapsed = time.perf_counter() - t_start

    frames = len(_SRC.raw["PETS09-S2L1"])
    boxes = sum(len(v) for v in read_ground_truth(_SRC.gt["PETS09-S2L1"]).values())
    doc = {
        "clip": f"PETS09-S2L1 (PETS 2009 S2.L1 view 1, {frames} frames, {boxes} gt boxes)",
        "pets_gt": gt_stats(_SRC.gt["PETS09-S2L1"]),
        "caviar_clips": [{"name": n, "video": str(v), "gt": str(g)} for n, v, g in caviar],
        "caviar_dir": str(data / "CAVIAR"),
        "tuned_baselines": tuned,
        "tracker_defaults": TrackerConfig().to_dict(),
        "tuning": [{"job": _job_dict(j), **r} for j, r in tuning],
        "runs": [{"job": _job_dict(j), **r} for j, r in results],
        "speed": speed,
        "suite": suite,
        "loco": loco,
        "generators": study,
        "elapsed_s": round(elapsed, 1),
        "cpu_count": os.cpu_count(),
        "opencv": cv2.__version__,
    }
    (out / "results.json").write_text(json.dumps(doc, indent=1, default=str))

    plots(doc, out)
    generators.plots(study, out)
    (out / "results.md").write_text(render_markdown(doc))
    print(f"wrote {out / 'results.md'}, results.json and plots in {elapsed:.0f} s", file=sys.stderr)
    return 0


def generators_main(data: Path, out: Path, workers: int) -> int:
    """``python -m flowsentry_eval generators``: the feature-generator study alone. It replaces
    the study in ``out/results.json`` (the other results are kept) and renders
    ``results.md`` again; without a ``results.json`` there, it writes ``generators.json``
    and ``generators.md`` instead."""
    try:
        study = generators.run_study(data, workers)
    except (ValueError, OSError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    out.mkdir(parents=True, exist_ok=True)
    generators.plots(study, out)
    if merge_part(out, "generators", study):
        written = f"{out / 'results.json'} and results.md"
    else:
        (out / "generators.json").write_text(json.dumps(study, indent=1))
        (out / "generators.md").write_text("\n".join(generators.section(study)) + "\n")
        written = f"{out / 'generators.json'} and generators.md"
    print(f"wrote {written} and the plots in {study['elapsed_s']:.0f} s", file=sys.stderr)
    return 0


def gt_stats(gt_path: Path) -> dict[str, float]:
    """What the report's discussion says of the PETS09 ground truth (at 768x576, the
    file's own size): boxes flagged 0 (not to be scored by MOT's rules, counted here), the
    median box height, and the share of boxes shorter than HOG's 128 px window."""
    rows = [b for v in read_ground_truth(gt_path).values() for b in v]
    heights = np.array([b.box[3] - b.box[1] for b in rows])
    return {
        "flagged_zero": sum(b.ignore for b in rows),
        "median_height_px": float(np.median(heights)),
        "below_128_px": float(np.mean(heights < 128)),
    }


def speed_main(data: Path, repeats: int, frames: int) -> int:
    """``python -m flowsentry_eval speed``: the speed table on PETS09, printed as markdown."""
    if not _load_sources(data, []):
        return 2
    n = len(_SRC.raw["PETS09-S2L1"])
    if not 2 <= frames <= n:
        print(f"error: --frames must be in [2, {n}] (the clip's length)", file=sys.stderr)
        return 2
    print(f"timing {repeats} runs of {frames} frames per method and size ...", file=sys.stderr)

    print("\n".join(speed_lines({"speed": speed_table(repeats, frames)}, repeats, frames)))
    return 0


def _job_dict(j: Job) -> dict[str, object]:
    return {
        "group": j.group,
        "method": j.method,
        "params": dict(j.params),
        "size": f"{j.size[0]}x{j.size[1]}",
        "noise": j.noise,
        "jitter": j.jitter,
        "clip": j.clip,
        "moving_only": j.moving_only,
    }
