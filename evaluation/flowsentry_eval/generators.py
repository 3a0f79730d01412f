"""``python -m flowsentry_eval generators``: the paper's feature-generator study (its section
4.1, Figs. 6-11), on every clip with ground truth.

The paper compares Shi-Tomasi corners, Harris corners and random points over the maximum
number of corners and the minimum distance between them (one panel per generator and
distance), and a regular grid over the distance (Fig. 11), on one CAVIAR clip, by the
number of *missing boxes* (ground-truth boxes with no feature point inside), the features
generated, recall, precision and speed. The library places Shi-Tomasi corners; the other
generators are the study's own (:data:`GENERATORS`, each a ``tracker.PointGenerator`` given
to the tracker). Here, on each clip of the suite (real clips on their headline ground truth;
the CAVIAR videos are not available):

1. the sweep, started at frame 0: every generator x :data:`MAX_CORNERS` x
   :data:`DISTANCES` at the default reset interval (the grid: :data:`DISTANCES` only, its
   number of points is fixed by the distance), and :data:`RESETS` for each generator at the
   default corners and distance. That samples the paper's grid of settings where it varies
   most (corners and distance) and the reset interval only around the defaults, which keeps
   the whole study to a few minutes on 2 cores. Per run: missing boxes per frame (and per
   10 frames over time, Fig. 8), live points and new points per frame (Fig. 7), precision
   and recall under both matching rules (Figs. 9-10), ms per frame, and, beyond the paper,
   the *time to first point*: frames from a person's first ground-truth box to the first
   frame with a feature point inside it (people who appear after the first frame), beside
   the time to the first correct box (IoU >= 0.5);
2. the confirmation: each generator's best setting of the sweep (worst clip's IoU-0.5 F)
   and the defaults, run again from the start frames of :mod:`flowsentry_eval.loco` (a run of
   this tracker moves by a few hundredths when it starts a frame later), scored as the mean
   over the starts; a setting replaces the defaults only where it beats them by more than
   ``loco.MARGIN`` on every clip;
3. leave-one-clip-out: the setting the sweep selects on the other clips, scored on the clip
   left out beside the defaults.

Results go into ``results.json`` (key ``generators``; the file is created when missing),
``results.md`` is rendered again from it, and the plots (``fig06``-``fig11``, reset
interval) are written beside them.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import numpy.typing as npt

from tracker import Box, PointGenerator, Tracker, TrackerConfig
from tracker.corners import SHI_TOMASI, good_features

from .clip import Clip
from .loco import MARGIN, STARTS
from .metrics import TrackedBox, evaluate, first_reports
from .runner import pool_map
from .suite import _LOADED, discover, load

Points = npt.NDArray[np.float32]


class Harris:
    """The strongest Harris corners (Harris & Stephens 1988), ``max_corners`` of them at
    most: OpenCV's ``goodFeaturesToTrack`` with the Harris response, k = ``k``."""

    def __init__(self, k: float = 0.04) -> None:  # OpenCV's default k
        self.k = k

    def capacity(self, cfg: TrackerConfig, width: int, height: int) -> int:
        return cfg.max_corners

    def generate(
        self,
        gray: npt.NDArray[np.uint8],
        mask: npt.NDArray[np.uint8] | None,
        count: int,
        min_distance_px: float,
        block_size: int,
        cfg: TrackerConfig,
        rng: np.random.Generator,
    ) -> Points:
        return good_features(
            gray, mask, count, min_distance_px, block_size, cfg.corner_quality, self.k
        )


def _spacing(min_distance_px: float) -> float:
    return max(1.0, float(min_distance_px))


def _axis(length: int, step: float) -> npt.NDArray[np.float64]:
    """Grid coordinates along one axis: every ``step`` pixels, the first half a step in."""
    return np.arange(step / 2 - 0.5, length - 0.5, step)


def _free_cells(
    shape: tuple[int, ...], mask: npt.NDArray[np.uint8] | None, min_distance_px: float
) -> npt.NDArray[np.float64]:
    """The centres of the grid's cells (one every ``min_distance_px``) where ``mask`` is
    non-zero, (K, 2) pixels."""
    step = _spacing(min_distance_px)
    gx, gy = np.meshgrid(_axis(shape[1], step), _axis(shape[0], step))
    cells = np.stack([gx.ravel(), gy.ravel()], axis=1)
    if mask is not None:
        cells = cells[mask[cells[:, 1].astype(np.intp), cells[:, 0].astype(np.intp)] > 0]
    return cells


class Grid:
    """A regular grid, one point every ``min_distance_px`` (the paper's Fig. 11): the
    spacing fixes the number of points, so ``max_corners`` does not limit it."""

    def capacity(self, cfg: TrackerConfig, width: int, height: int) -> int:
        step = _spacing(cfg.min_distance_px)
        return max(1, len(_axis(width, step)) * len(_axis(height, step)))

    def generate(
        self,
        gray: npt.NDArray[np.uint8],
        mask: npt.NDArray[np.uint8] | None,
        count: int,
        min_distance_px: float,
        block_size: int,
        cfg: TrackerConfig,
        rng: np.random.Generator,
    ) -> Points:
        if count <= 0:
            return np.zeros((0, 2), np.float32)
        cells = _free_cells(gray.shape, mask, min_distance_px)
        if len(cells) > count:  # evenly spread over the free cells
            cells = cells[np.linspace(0, len(cells) - 1, count).round().astype(np.intp)]
        return cells.astype(np.float32)


class RandomPoints:
    """The paper's randomly located points: one at a random place in each of
    ``max_corners`` cells of the grid drawn at random, so that they keep the minimum
    distance too (the tracker's seeded draw: the same points on the same frames)."""

    def capacity(self, cfg: TrackerConfig, width: int, height: int) -> int:
        return cfg.max_corners

    def generate(
        self,
        gray: npt.NDArray[np.uint8],
        mask: npt.NDArray[np.uint8] | None,
        count: int,
        min_distance_px: float,
        block_size: int,
        cfg: TrackerConfig,
        rng: np.random.Generator,
    ) -> Points:
        if count <= 0:
            return np.zeros((0, 2), np.float32)
        h, w = gray.shape[:2]
        step = _spacing(min_distance_px)
        cells = _free_cells(gray.shape, mask, min_distance_px)
        picked = cells[rng.permutation(len(cells))[:count]]
        offset = rng.uniform(-step / 2, step / 2, picked.shape)
        xy = np.clip(picked + offset, 0, [w - 1, h - 1])
        return xy.astype(np.float32)


# The study's generators by name, in the paper's order of comparison (the tracker's own
# first); :data:`FIELDS`' first value names one.
GENERATORS: dict[str, PointGenerator] = {
    "shi-tomasi": SHI_TOMASI,
    "harris": Harris(),
    "grid": Grid(),
    "random": RandomPoints(),
}
CORNER_GENERATORS = tuple(GENERATORS)

MAX_CORNERS = (50, 100, 150, 200, 300)
DISTANCES = (5.0, 10.0, 15.0, 20.0)
RESETS = (15, 30, 60, 120, 240)
DETECTORS = tuple(g for g in CORNER_GENERATORS if g != "grid")  # max_corners applies
SERIES_FRAMES = 10  # Fig. 8: missing boxes summed over every 10 frames

Setting = tuple[str, int, float, int, int]
"""Values of :data:`FIELDS`."""
FIELDS = (
    "corner_generator",
    "max_corners",
    "min_distance_px",
    "corner_reset_frames",
    "motion_seed_frames",
)
Job = tuple[str, Setting, int]
"""``(clip, setting, first frame)``."""


def default_setting() -> Setting:
    """The tracker's own: Shi-Tomasi corners and the defaults of the other fields."""
    d = TrackerConfig().to_dict()
    mc, dist, r, seed = (d[f] for f in FIELDS[1:])
    return ("shi-tomasi", mc, dist, r, seed)


def _with(base: list[Any] | Setting, **changes: Any) -> list[Any]:
    """``base`` with some of :data:`FIELDS` changed (by name, without ``corner_``)."""
    out = list(base)
    for k, v in changes.items():
        out[FIELDS.index(k if k in FIELDS else f"corner_{k}")] = v
    return out


def sweep() -> list[Setting]:
    """The settings of step 1 (see the module docstring), each once."""
    _, mc0, d0, r0, seed = default_setting()
    out: list[Setting] = [
        (g, mc, d, r0, seed) for g in DETECTORS for mc in MAX_CORNERS for d in DISTANCES
    ]
    out += [("grid", mc0, d, r0, seed) for d in DISTANCES]
    out += [(g, mc0, d0, r, seed) for g in CORNER_GENERATORS for r in RESETS]
    # The paper's pipeline has no seeding inside moving regions: each generator without it.
    out += [(g, mc0, d0, r0, 0) for g in CORNER_GENERATORS]
    return list(dict.fromkeys(out))


def config(s: Setting) -> TrackerConfig:
    """The tracker's settings of ``s`` (all but its generator)."""
    return TrackerConfig().replace(**dict(zip(FIELDS[1:], s[1:], strict=True)))


def tracker(s: Setting) -> Tracker:
    """A tracker with the settings and the generator of ``s``."""
    return Tracker(config(s), points=GENERATORS[s[0]])


def points_in(xy: npt.NDArray[np.float32], box: Box) -> bool:
    """Whether any of the points ``xy`` (N, 2) lies inside ``box``."""
    x, y = xy[:, 0], xy[:, 1]
    return bool(np.any((x >= box[0]) & (x < box[2]) & (y >= box[1]) & (y < box[3])))


def run(job: Job) -> dict[str, Any]:
    """One setting on one clip from one start frame: the study's measures."""
    cv2.setNumThreads(1)
    name, setting, start = job
    clip: Clip = _LOADED.clips[name][0]
    method = tracker(setting)
    frames = list(range(start, len(clip.frames)))
    pred: dict[int, list[TrackedBox]] = {}
    missing: list[int] = []
    live, new = [], []
    first_seen: dict[int, int] = {}
    first_point: dict[int, int] = {}
    last_id = -1
    t0 = time.perf_counter()
    for i in frames:
        r = method.step(clip.frames[i])
        pred[i] = [TrackedBox(t.box, t.id) for t in r.tracks]
        xy, ids = r.points.xy, r.points.ids
        live.append(len(ids))
        new.append(int(np.count_nonzero(ids > last_id)))
        last_id = max(last_id, int(ids.max())) if len(ids) else last_id
        miss = 0
        for gid, box in clip.gt.get(i, ()):
            first_seen.setdefault(gid, i)
            if points_in(xy, box):
                first_point.setdefault(gid, i)
            else:
                miss += 1
        missing.append(miss)
    ms = (time.perf_counter() - t0) * 1000.0 / len(frames)
    return {
        "clip": name,
        "setting": list(setting),
        "start": start,
        "ms": round(ms, 3),
        **_scores(clip, pred, frames, missing),
        "live_points": round(float(np.mean(live)), 1),
        "new_points_per_frame": round(float(np.mean(new[1:] or [0])), 2),
        "first_point": _first(first_seen, first_point, start),
        "first_report": _first_reports(clip, pred, frames),
    }


def _scores(
    clip: Clip, pred: dict[int, list[TrackedBox]], frames: list[int], missing: list[int]
) -> dict[str, Any]:
    ev = evaluate(clip.gt, pred, frames, with_ids=False)
    n_gt = sum(len(clip.gt.get(i, ())) for i in frames)
    series = [sum(missing[k : k + SERIES_FRAMES]) for k in range(0, len(missing), SERIES_FRAMES)]
    return {
        "hit": ev.hit.as_dict(),
        "iou50": ev.iou50.as_dict(),
        "missing_per_frame": round(float(np.mean(missing)), 3),
        "missing_share": round(sum(missing) / max(n_gt, 1), 4),
        "missing_every10": series,
    }


def _first(first_seen: dict[int, int], first_point: dict[int, int], start: int) -> dict[str, Any]:
    """Frames from the first gt box to the first point inside, for people appearing after
    the start frame; ``missed``: those who never got one."""
    late = [g for g, f in first_seen.items() if f > start]
    delays = sorted(first_point[g] - first_seen[g] for g in late if g in first_point)
    return {"people": len(late), "delays": delays, "missed": len(late) - len(delays)}


def _first_reports(
    clip: Clip, pred: dict[int, list[TrackedBox]], frames: list[int]
) -> dict[str, Any]:
    """Frames to the first correct box (IoU >= 0.5), for the same people as :func:`_first`."""
    fr = first_reports(clip.gt, {f: [p.box for p in v] for f, v in pred.items()}, frames)
    delays = list(fr.delays)
    for d in fr.delays_at_start:
        delays.remove(d)
    missed = fr.missed - fr.missed_at_start
    return {"people": len(delays) + missed, "delays": delays, "missed": missed}


# -- the study -------------------------------------------------------------------------


def run_study(data: Path, workers: int) -> dict[str, Any]:
    """Steps 1-3 of the module docstring on every real clip under ``data``."""
    cv2.setNumThreads(1)  # before decoding: the pool's forked workers must not inherit threads
    clips = [c for c in discover(data, "basic") if c.video is not None and c.cdnet is None]
    if not clips:
        raise ValueError(f"no clip with a video and ground truth under {data}")
    names = load(clips, variants=())
    t0 = time.perf_counter()
    settings = sweep()
    runs = pool_map(run, [(c, s, 0) for s in settings for c in names], workers, "generators")
    f1 = {(r["clip"], tuple(r["setting"])): r["iou50"]["f1"] for r in runs}
    best = {g: _best([s for s in settings if s[0] == g], names, f1) for g in CORNER_GENERATORS}
    confirm = list(dict.fromkeys([default_setting(), *best.values()]))
    later = [
        (c, s, int(frac * len(_LOADED.clips[c][0].frames)))
        for s in confirm
        for c in names
        for frac in STARTS
        if frac > 0
    ]
    again = pool_map(run, later, workers, "generators, other starts")
    return {
        "clips": names,
        "settings": {"max_corners": MAX_CORNERS, "distances": DISTANCES, "resets": RESETS},
        "default": list(default_setting()),
        "runs": runs,
        "best": {g: list(s) for g, s in best.items()},
        "confirmed": _confirmed(confirm, names, runs + again),
        "loco": _loco(settings, names, f1),
        "elapsed_s": round(time.perf_counter() - t0, 1),
    }


def _best(
    settings: list[Setting], clips: list[str], f1: dict[tuple[str, Setting], float]
) -> Setting:
    """The setting with the best worst-clip IoU-0.5 F (ties: the earlier one)."""
    return max(settings, key=lambda s: min(f1[(c, s)] for c in clips))


def _confirmed(
    settings: list[Setting], clips: list[str], runs: list[dict[str, Any]]
) -> list[dict[str, Any]]:
    """Per setting, per clip, the IoU-0.5 and hit F averaged over the start frames."""
    out = []
    for s in settings:
        per: dict[str, dict[str, Any]] = {}
        for c in clips:
            rs = [r for r in runs if r["clip"] == c and tuple(r["setting"]) == s]
            rs.sort(key=lambda r: int(r["start"]))
            per[c] = {
                "iou50_f1": round(float(np.mean([r["iou50"]["f1"] for r in rs])), 4),
                "hit_f1": round(float(np.mean([r["hit"]["f1"] for r in rs])), 4),
                "iou50_by_start": [r["iou50"]["f1"] for r in rs],
            }
        out.append({"setting": list(s), "clips": per})
    return out


def _loco(
    settings: list[Setting], clips: list[str], f1: dict[tuple[str, Setting], float]
) -> list[dict[str, Any]]:
    """For each clip, the setting selected on the others (sweep runs) and both scores there."""
    if len(clips) < 2:
        return []
    d = default_setting()
    out = []
    for c in clips:
        chosen = _best(settings, [o for o in clips if o != c], f1)
        out.append(
            {
                "clip": c,
                "chosen": list(chosen),
                "chosen_f1": f1[(c, chosen)],
                "default_f1": f1[(c, d)],
            }
        )
    return out


def decision(study: dict[str, Any]) -> tuple[list[Any], bool]:
    """The confirmed setting with the best worst-clip F, and whether it beats the defaults by
    more than ``MARGIN`` on every clip (then the defaults should change)."""
    rows = study["confirmed"]

    def worst(r: dict[str, Any]) -> float:
        return min(float(v["iou50_f1"]) for v in r["clips"].values())

    top = max(rows, key=worst)
    base = next(r for r in rows if r["setting"] == study["default"])
    better = top is not base and all(
        top["clips"][c]["iou50_f1"] - base["clips"][c]["iou50_f1"] > MARGIN for c in study["clips"]
    )
    return top["setting"], better


# -- the report ------------------------------------------------------------------------


def _name(s: list[Any] | Setting) -> str:
    g, mc, d, r, seed = s
    corners = "" if g == "grid" else f"{mc} corners, "
    motion = "" if seed else ", no seeding in moving regions"
    return f"{g} ({corners}{d:g} px, reset {r}{motion})"


def _at(study: dict[str, Any], setting: list[Any] | Setting) -> dict[str, dict[str, Any]]:
    """The sweep's runs of ``setting``, by clip."""
    want = list(setting)
    return {r["clip"]: r for r in study["runs"] if r["setting"] == want}


def _delays(d: dict[str, Any]) -> str:
    if not d["people"]:
        return "-"
    if not d["delays"]:
        return f"- ({d['missed']})"
    med, p90 = np.percentile(d["delays"], [50, 90])
    return f"{med:.0f} / {p90:.0f} ({d['missed']})"


def _common_rows(study: dict[str, Any]) -> list[str]:
    lines = [
        "| generator | clip | missing boxes / frame | live points | new points / frame "
        "| recall IoU 0.5 / hit | precision IoU 0.5 / hit | F IoU 0.5 | first point: "
        "median / p90 (never) | first box: median / p90 (never) | ms / frame |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    seeds = (study["default"][4], 0)
    for seed in seeds:
        for g in CORNER_GENERATORS:
            for c, x in _at(
                study, _with(study["default"], generator=g, motion_seed_frames=seed)
            ).items():
                lines.append(_common_row(g if seed else f"{g}, no motion seeding", c, x))
    return lines


def _common_row(label: str, c: str, x: dict[str, Any]) -> str:
    i, h = x["iou50"], x["hit"]
    return (
        f"| {label} | {c} | {x['missing_per_frame']:.2f} | {x['live_points']:.0f} "
        f"| {x['new_points_per_frame']:.1f} | {i['recall']:.3f} / {h['recall']:.3f} "
        f"| {i['precision']:.3f} / {h['precision']:.3f} | {i['f1']:.3f} "
        f"| {_delays(x['first_point'])} | {_delays(x['first_report'])} | {x['ms']:.1f} |"
    )


def _best_rows(study: dict[str, Any]) -> list[str]:
    clips = study["clips"]
    lines = [
        "| setting | "
        + " | ".join(f"F IoU 0.5, {c}: mean (range over starts)" for c in clips)
        + " | worst | worst hit F |",
        "|---|" + "---|" * (len(clips) + 2),
    ]
    for row in study["confirmed"]:
        per = row["clips"]
        mark = " (the defaults)" if row["setting"] == study["default"] else ""
        lines.append(
            f"| {_name(row['setting'])}{mark} | "
            + " | ".join(_spread(per[c]) for c in clips)
            + f" | {min(per[c]['iou50_f1'] for c in clips):.3f}"
            f" | {min(per[c]['hit_f1'] for c in clips):.3f} |"
        )
    return lines


def _spread(per: dict[str, Any]) -> str:
    by = per["iou50_by_start"]
    return f"{per['iou50_f1']:.3f} ({min(by):.3f}-{max(by):.3f})"


def _worst(study: dict[str, Any], setting: list[Any], key: str = "f1") -> float:
    return min(float(x["iou50"][key]) for x in _at(study, setting).values())


def _series(study: dict[str, Any], vary: int, values: tuple[Any, ...], g: str) -> str:
    """``value: worst-clip F`` for each of ``values`` of setting field ``vary``, the others
    at the defaults, generator ``g``."""
    base = _with(study["default"], generator=g)
    parts = []
    for v in values:
        parts.append(f"{v:g}: {_worst(study, _with(base, **{FIELDS[vary]: v})):.3f}")
    return ", ".join(parts)


def _conclusions(study: dict[str, Any]) -> list[str]:
    base = study["default"]
    _, mc, d, r, _ = base
    best: dict[str, float] = {}  # per generator, its best confirmed worst-clip F
    for row in study["confirmed"]:
        g, f = row["setting"][0], min(v["iou50_f1"] for v in row["clips"].values())
        best[g] = max(best.get(g, f), f)
    ranked = sorted(best, key=lambda g: -best[g])
    recall = ", ".join(
        f"{g} {_worst(study, _with(base, generator=g), 'recall'):.3f}" for g in DETECTORS
    )
    grids = [_with(base, generator="grid", min_distance_px=dd) for dd in DISTANCES]
    grid = ", ".join(
        f"{s[2]:g} px: {_at_worst(study, s, 'missing_per_frame'):.2f} missing, "
        f"F {_worst(study, s):.3f}, {_at_worst(study, s, 'ms'):.1f} ms"
        for s in grids
    )
    ranks = ", ".join(f"{g} {best[g]:.3f}" for g in ranked)
    st = _at(study, study["default"])
    st_text = ", ".join(
        f"{x['missing_per_frame']:.2f} missing, {x['ms']:.1f} ms ({c})" for c, x in st.items()
    )
    return [
        "| question | the paper (CAVIAR video 1, Figs. 6-11) | here (the worst clip's IoU-0.5 F; "
        "the sweep, from frame 0, unless said) |",
        "|---|---|---|",
        "| generator | Shi-Tomasi: the best recall; precision about Harris's, slightly better "
        f"| each generator's best confirmed setting (mean of {len(STARTS)} starts): {ranks}; "
        f"recall at {mc} corners, {d:g} px: {recall} |",
        "| max corners | 150-200: recall rises with the number, then converges "
        f"| Shi-Tomasi at {d:g} px: {_series(study, 1, MAX_CORNERS, 'shi-tomasi')} |",
        "| minimum distance | 10 px (the four distances give similar results) "
        f"| Shi-Tomasi at {mc} corners: {_series(study, 2, DISTANCES, 'shi-tomasi')} |",
        "| reset interval | similar results for intervals over 60 frames "
        f"| Shi-Tomasi: {_series(study, 3, RESETS, 'shi-tomasi')} |",
        "| grid | many missing boxes, low recall and precision; many points slow it down "
        f"| {grid}; Shi-Tomasi defaults: {st_text} |",
    ]


def _at_worst(study: dict[str, Any], setting: list[Any], key: str) -> float:
    """The highest (worst) value of ``key`` over the clips (missing boxes, ms)."""
    return max(float(x[key]) for x in _at(study, setting).values())


def _loco_rows(study: dict[str, Any]) -> list[str]:
    lines = [
        "| clip left out | selected on the other clips | its F there | the defaults' F there |",
        "|---|---|---|---|",
    ]
    for row in study["loco"]:
        lines.append(
            f"| {row['clip']} | {_name(row['chosen'])} | {row['chosen_f1']:.3f} "
            f"| {row['default_f1']:.3f} |"
        )
    return lines


def section(study: dict[str, Any]) -> list[str]:
    """The study's section of ``results.md``."""
    _, mc, d, r, _ = study["default"]
    top, better = decision(study)
    verdict = (
        f"{_name(top)} beats the defaults by more than {MARGIN} on every clip: the defaults "
        "should change."
        if better
        else f"No setting beats the defaults ({_name(study['default'])}) by more than "
        f"{MARGIN} IoU-0.5 F on every clip, so they stay; the best by the worst clip is "
        f"{_name(top)}."
    )
    fmt = ", ".join
    return [
        "## Feature generators (the paper's section 4.1, Figs. 6-11)",
        "",
        f"Produced by `python -m flowsentry_eval generators --out docs` ({len(study['runs'])} "
        f"sweep runs on {fmt(study['clips'])}, {study['elapsed_s']:.0f} s; method in "
        "`evaluation/flowsentry_eval/generators.py`). Sweep from frame 0: Shi-Tomasi, Harris "
        "and random "
        f"points x max corners {fmt(str(v) for v in MAX_CORNERS)} x minimum distance "
        f"{fmt(f'{v:g}' for v in DISTANCES)} px at a reset every {r} frames; the grid at "
        f"each distance; resets every {fmt(str(v) for v in RESETS)} frames at {mc} corners, "
        f"{d:g} px. *Missing boxes*: ground-truth boxes with no feature point inside. *First "
        "point*: frames from a person's first ground-truth box to the first feature point "
        "inside it, for the people who appear after the first frame (never: those who got "
        "none); *first box*: the same, to the first correct box (IoU >= 0.5).",
        "",
        f"### Each generator at {mc} corners, {d:g} px, reset {r} (the defaults' values)",
        "",
        *_common_rows(study),
        "",
        "### The best setting of each generator, run again from "
        f"{len(STARTS)} start frames ({fmt(f'{s:.0%}' for s in STARTS)} of the clip)",
        "",
        *_best_rows(study),
        "",
        verdict,
        "",
        "### The paper's conclusions beside ours",
        "",
        *_conclusions(study),
        "",
        "### Leave-one-clip-out (sweep runs)",
        "",
        *_loco_rows(study),
        "",
        "Plots below: Figs. 6, 7, 9 and 10 in the paper's layout (one row per generator, one "
        "column per distance, the maximum number of corners across; solid: IoU 0.5, dashed: "
        f"hit rule), Fig. 8 (missing boxes per {SERIES_FRAMES} frames, each generator at the "
        "defaults' values), Fig. 11 (the grid across distances) and the reset interval.",
    ]


# -- the plots -------------------------------------------------------------------------

FIGURES = (
    "fig06_missing_boxes.png",
    "fig07_features.png",
    "fig08_missing_over_time.png",
    "fig09_recall.png",
    "fig10_precision.png",
    "fig11_grid.png",
    "fig_reset_interval.png",
)
IMAGES = [f"![{f[:-4]}]({f})" for f in FIGURES]

_STYLE = {"iou50": "-", "hit": "--"}


def plots(study: dict[str, Any], out: Path) -> None:
    """The figures named in :func:`section`, as PNG in ``out``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    panels = (
        ("fig06_missing_boxes.png", "missing boxes / frame", [("", "missing_per_frame")]),
        ("fig07_features.png", "live points / frame", [("", "live_points")]),
        ("fig09_recall.png", "recall", [("iou50", "recall"), ("hit", "recall")]),
        ("fig10_precision.png", "precision", [("iou50", "precision"), ("hit", "precision")]),
    )
    for fname, ylabel, keys in panels:
        fig = _paper_grid(plt, study, ylabel, keys)
        fig.savefig(out / fname, dpi=80)
        plt.close(fig)
    for fname, draw in (
        ("fig08_missing_over_time.png", _over_time),
        ("fig11_grid.png", _grid_panels),
        ("fig_reset_interval.png", _reset_panels),
    ):
        fig = draw(plt, study)
        fig.tight_layout()
        fig.savefig(out / fname, dpi=80)
        plt.close(fig)


def _curve(
    study: dict[str, Any],
    clip: str,
    key: tuple[str, str],
    field: str,
    values: tuple[Any, ...],
    **at: Any,
) -> list[float]:
    """``key`` of ``clip``'s run for each of ``values`` of ``field``, the other fields at the
    defaults changed by ``at``; ``key`` = (rule or "", measure)."""
    base = _with(study["default"], **at)
    runs = [_at(study, _with(base, **{field: v}))[clip] for v in values]
    return [float(r[key[0]][key[1]] if key[0] else r[key[1]]) for r in runs]


def _paper_grid(plt: Any, study: dict[str, Any], ylabel: str, keys: list[tuple[str, str]]) -> Any:
    """One row per generator with a corner budget, one column per distance, max corners
    across; one line per clip (and per matching rule)."""
    fig, axes = plt.subplots(
        len(DETECTORS), len(DISTANCES), figsize=(12, 7.5), sharex=True, sharey=True
    )
    for i, g in enumerate(DETECTORS):
        for j, d in enumerate(DISTANCES):
            ax = axes[i][j]
            for c in study["clips"]:
                for key in keys:
                    ys = _curve(
                        study, c, key, "max_corners", MAX_CORNERS, generator=g, min_distance_px=d
                    )
                    rule = f" ({key[0]})" if key[0] else ""
                    ax.plot(MAX_CORNERS, ys, _STYLE.get(key[0], "-") + "o", ms=3, label=c + rule)
            ax.set_title(f"{g}, {d:g} px", fontsize=9)
            ax.grid(alpha=0.3)
            if i == len(DETECTORS) - 1:
                ax.set_xlabel("max corners")
            if j == 0:
                ax.set_ylabel(ylabel)
    axes[0][0].legend(fontsize=7)
    fig.tight_layout()
    return fig


def _over_time(plt: Any, study: dict[str, Any]) -> Any:
    fig, axes = plt.subplots(len(study["clips"]), 1, figsize=(9, 2.6 * len(study["clips"])))
    axes = np.atleast_1d(axes)
    for ax, c in zip(axes, study["clips"], strict=True):
        for g in CORNER_GENERATORS:
            series = _at(study, _with(study["default"], generator=g))[c]["missing_every10"]
            ax.plot(np.arange(len(series)) * SERIES_FRAMES, series, label=g, lw=1)
        ax.set_title(f"{c}: missing boxes per {SERIES_FRAMES} frames", fontsize=9)
        ax.set_xlabel("frame")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7)
    return fig


def _grid_panels(plt: Any, study: dict[str, Any]) -> Any:
    keys = [
        ("missing boxes / frame", [("", "missing_per_frame")]),
        ("live points / frame", [("", "live_points")]),
        ("recall", [("iou50", "recall"), ("hit", "recall")]),
        ("precision", [("iou50", "precision"), ("hit", "precision")]),
        ("ms / frame", [("", "ms")]),
    ]
    fig, axes = plt.subplots(1, len(keys), figsize=(15, 3.2))
    for ax, (label, ks) in zip(axes, keys, strict=True):
        for c in study["clips"]:
            for key in ks:
                ys = _curve(study, c, key, "min_distance_px", DISTANCES, generator="grid")
                rule = f" ({key[0]})" if key[0] else ""
                ax.plot(DISTANCES, ys, _STYLE.get(key[0], "-") + "o", ms=3, label=c + rule)
        ax.set_title(f"grid: {label}", fontsize=9)
        ax.set_xlabel("distance (px)")
        ax.grid(alpha=0.3)
    axes[2].legend(fontsize=7)
    return fig


def _reset_panels(plt: Any, study: dict[str, Any]) -> Any:
    keys = (
        ("missing boxes / frame", ("", "missing_per_frame")),
        ("F (IoU 0.5)", ("iou50", "f1")),
        ("ms / frame", ("", "ms")),
    )
    fig, axes = plt.subplots(1, len(keys), figsize=(12, 3.2))
    for ax, (label, key) in zip(axes, keys, strict=True):
        for k, g in enumerate(CORNER_GENERATORS):
            for c, style in zip(study["clips"], ("-o", "--s", ":^"), strict=False):
                ys = _curve(study, c, key, "reset_frames", RESETS, generator=g)
                ax.plot(RESETS, ys, style, color=f"C{k}", ms=3, label=f"{g}, {c}")
        ax.set_xscale("log")
        ax.minorticks_off()
        ax.set_xticks(RESETS, [str(v) for v in RESETS])
        ax.set_title(label, fontsize=9)
        ax.set_xlabel("corner reset interval (frames)")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=6)
    return fig
