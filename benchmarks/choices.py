"""The figures behind eleven choices of docs/tracker.md, on the clips of the suite
(``python -m flowsentry_eval suite``): the counting lines' dead band and second estimate of
the feet (tracker/counting.py),
the rules against nuisance motion (a minimum travel, the appearance check:
tracker/appearance.py, the nuisance map: tracker/nuisance.py),
the shadow rule's ratio (tracker/foreground.py), the reported boxes' vertical envelope,
the relinking memory, a track's remembered size, the stay rule and a merged track's kept
velocity, the reported box's columns (tracker/objects.py), the global gain divided out
(tracker/foreground.py).

    .venv/bin/python benchmarks/choices.py [band] [height] [rules] [shadow] [envelope] [relink]
        [sizes] [stay] [merge] [gain] [columns]

1. The band: the tracker's defaults run once on every clip with ground-truth tracks (real
   clips, synthetic and random scenes); each band scored on the lines the ground truth
   crosses most (evaluation/flowsentry_eval/counting.py). Random scenes: mean, worst tenth
   (4 of 40) and pooled accuracy (errors and crossings summed over the 40), with the other line
   settings at their defaults.
2. The second estimate of the feet (``height_frames``): each length scored the same way on
   the same tracks, with the random scenes' horizontal lines pooled beside.
3. The rules: each setting on the real clips, CDnet, the synthetic street, the random
   scenes (mean, worst tenth, counts) and the nuisance scenes of what sways (branches,
   water, a flag; the other nuisance scenes have no false track without any rule).
4. The shadow ratio: each value on the real clips, CDnet, the random scenes (IoU-0.5 F;
   the random scenes' mean and worst tenth, and their counts' mean accuracy) and the
   swaying nuisance scenes without walkers (their false tracks, summed).
5. The envelope: each length on the real clips, the synthetic street, CDnet (regions
   found), the random scenes and the nuisance scenes with walkers.
6. The relinking memory (``track_relink_frames``): each value on the real clips, the
   synthetic scenes and the random scenes: IDF1, IoU-0.5 F, the counts' accuracy and the
   crossings matched one by one (their recall).
7. The remembered size (``track_partial_area``, ``track_size_smoothing``): each setting on
   the real clips, the synthetic street, the random scenes (mean, worst tenth, IDF1,
   counts), CDnet (regions found) and the nuisance scenes with walkers.
8. The stay rule (``track_stay_ratio``): each ratio on the same clips as 7, with the
   false tracks of the nuisance scenes with walkers.
9. A merged track's kept velocity (``track_merge_velocity_frames``): each memory on the
   same clips as 7.
10. The global gain (``foreground_gain_compensation``): off and on, on the same clips as 7.
11. The reported box's columns (``track_centre_on_foreground``, ``track_width_smoothing``):
    each setting on the same clips as 7.

The data folder is $FLOWSENTRY_DATA (default ../shared/data). Prints markdown tables.
"""

from __future__ import annotations

import dataclasses
import functools
import sys
from typing import Any

import cv2
import numpy as np
from flowsentry_eval import counting, suite
from flowsentry_eval.paths import data_dir
from flowsentry_eval.runner import make_method, pool_map

BANDS = (0.0, 0.02, 0.04, 0.06, 0.08, 0.12)
HEIGHT_FRAMES = (0, 9, 15, 25, 35, 50)
_NO_RULES: dict[str, Any] = {"track_min_travel_fraction": 0.0, "appearance_check": False}
RULES: tuple[tuple[str, dict[str, Any]], ...] = (
    ("no rule", _NO_RULES),
    ("travel 0.25, no appearance", {**_NO_RULES, "track_min_travel_fraction": 0.25}),
    ("travel 0.15 + appearance", {"track_min_travel_fraction": 0.15}),
    ("travel 0.25 + appearance (defaults)", {}),
    ("defaults, travel after 10 frames", {"track_travel_frames": 10}),
    ("defaults, travel after 20 frames", {"track_travel_frames": 20}),
    ("travel 0.5 + appearance", {"track_min_travel_fraction": 0.5}),
    ("defaults + nuisance map", {"nuisance_travel_fraction": 1.0}),
)


# The nuisance scenes the rules are compared on (the others have no false track with the
# defaults: docs/results.md): what sways.
RULE_SCENES = ("branches", "water", "flag")


def _lines(name: str, field: str, values: tuple[Any, ...]) -> tuple[str, dict[str, Any]]:
    """The defaults' tracks on clip ``name``, their crossings scored with each value of the
    counting line's ``field``, on the lines the truth crosses most (and PAPER.md's)."""
    clips, _ = suite.row_clips(name)
    m = make_method("proposed")
    m.reset()
    per_frame, origins = counting.reported(m.step, enumerate(clips[0].frames))
    pred = {i: [(t.id, t.box) for t in now] for i, now in per_frame.items()}
    truth = counting.tracks_of(clips[-1].gt)
    w, h = clips[0].size
    sets = {name: counting.auto_lines(truth, w, h)}
    if name in counting.PROTOCOL_LINES:
        sets[f"{name}, PAPER.md's lines"] = list(counting.PROTOCOL_LINES[name])
    tracks = counting.tracks_of(pred)
    out: dict[str, Any] = {}
    for label, lines in sets.items():
        out[label] = {}
        for v in values:
            ls = [dataclasses.replace(line, **{field: v}) for line in lines]
            out[label][v] = counting.score(truth, tracks, ls, w, h, origins)
    return name, out


def line_table(names: list[str], field: str, values: tuple[Any, ...], head: str) -> list[str]:
    """Per value of the counting line's ``field``: the accuracy on each real clip, the
    synthetic demo and street, the random scenes' mean, worst tenth and pooled accuracy,
    and their horizontal lines' pooled accuracy (people walking in depth)."""
    fn = functools.partial(_lines, field=field, values=values)
    res = {label: r for _, sets in pool_map(fn, names, 2, field) for label, r in sets.items()}
    real = sorted(n for n in res if suite.ALL_SCENES.get(n) is None)
    rows = [
        f"| {head} | "
        + " | ".join(real)
        + " | synthetic demo / street | random: mean | worst tenth | pooled"
        + " | random, horizontal lines: pooled |",
        "|---" * (len(real) + 6) + "|",
    ]

    def pooled(v: Any, kinds: str = "vh") -> float:
        """The random scenes' accuracy over their lines whose name starts with one of
        ``kinds`` (``v``ertical, ``h``orizontal), errors and crossings summed."""
        err = total = 0
        for n, r in res.items():
            for ln in r[v]["lines"] if n in suite.RANDOM_SCENES else []:
                if ln["line"][0] in kinds:
                    t, p = ln["truth"], ln["tracker"]
                    err += abs(t["in"] - p["in"]) + abs(t["out"] - p["out"])
                    total += t["in"] + t["out"]
        return 1 - err / max(total, 1)

    for v in values:
        acc = {n: r[v]["accuracy"] for n, r in res.items() if r[v]["crossings"]}
        rnd = sorted(a for n, a in acc.items() if n in suite.RANDOM_SCENES)
        syn = " / ".join(f"{acc.get(n, float('nan')):.2f}" for n in suite.SCENES)
        rows.append(
            f"| {v:g} | "
            + " | ".join(f"{acc.get(n, float('nan')):.2f}" for n in real)
            + f" | {syn} | {np.mean(rnd):.2f} | {np.mean(rnd[: max(1, len(rnd) // 10)]):.2f} | "
            f"{pooled(v):.2f} | {pooled(v, 'h'):.2f} |"
        )
    return rows


def rules_table(names: list[str]) -> list[str]:
    """Per clip and setting: IoU-0.5 F where it has boxes (and its counts' accuracy on a
    real clip), false tracks where it has per-pixel truth (and the regions found on
    CDnet); the random scenes as their mean, worst tenth and mean counts."""
    jobs = [(n, "proposed", tuple(p.items()), 0) for n in names for _, p in RULES]
    runs = {(r["clip"], tuple(r["params"].items())): r for r in suite.run_jobs(jobs, 2, "rules")}
    rows = [
        "| clip | " + " | ".join(label for label, _ in RULES) + " |",
        "|---" * (len(RULES) + 1) + "|",
    ]
    for n in [n for n in names if n not in suite.RANDOM_SCENES]:
        cells = [_rule_cell(runs[(n, tuple(p.items()))]) for _, p in RULES]
        rows.append(f"| {n} | " + " | ".join(cells) + " |")
    rnd = [n for n in names if n in suite.RANDOM_SCENES]
    if rnd:
        cells = []
        for _, p in RULES:
            got = [runs[(n, tuple(p.items()))] for n in rnd]
            f1 = sorted(r["scores"][0]["iou50"]["f1"] for r in got)
            cnt = [r["counting"]["accuracy"] for r in got if r.get("counting", {}).get("crossings")]
            worst = np.mean(f1[: max(1, len(f1) // 10)])
            cells.append(f"F {np.mean(f1):.3f}, worst tenth {worst:.3f}; counts {np.mean(cnt):.2f}")
        rows.append(f"| {len(rnd)} random scenes | " + " | ".join(cells) + " |")
    return rows


def _rule_cell(r: dict[str, Any]) -> str:
    s = r["scores"][0] if r["scores"] else None
    nu = r.get("nuisance")
    parts = [f"F {s['iou50']['f1']:.3f}"] if s else []
    if s and r.get("counting", {}).get("crossings") and r["clip"] not in suite.ALL_SCENES:
        parts[0] += f", counts {r['counting']['accuracy']:.2f}"
    if nu:
        found = f", found {nu['found']:.2f}" if nu.get("found") is not None else ""
        parts.append(f"{nu['false_tracks']}/{nu['tracks']} false{found}")
    return "; ".join(parts)


SHADOW_RATIOS = (0.5, 0.6, 0.65, 0.7, 0.8, 1.0)


def shadow_table(names: list[str]) -> list[str]:
    jobs: list[suite.Job] = [
        (n, "proposed", (("foreground_shadow_ratio", r),), 0) for n in names for r in SHADOW_RATIOS
    ]
    runs = {
        (r["clip"], r["params"]["foreground_shadow_ratio"]): r
        for r in suite.run_jobs(jobs, 2, "shadows")
    }
    real = [n for n in names if n not in suite.ALL_SCENES and not n.startswith("CDnet")]
    cdnet = [n for n in names if n.startswith("CDnet")]
    swaying = [n for n in names if n in suite.NUISANCE_SCENES and "walkers" not in n]
    rows = [
        "| ratio | "
        + " | ".join(real)
        + " | random: mean | worst tenth | counts, random mean | "
        + " | ".join(f"{n} false tracks" for n in cdnet)
        + " | false tracks, the swaying scenes |",
        "|---" * (len(real) + len(cdnet) + 5) + "|",
    ]
    for ratio in SHADOW_RATIOS:
        f1 = {
            n: runs[(n, ratio)]["scores"][0]["iou50"]["f1"]
            for n in names
            if runs[(n, ratio)]["scores"]
        }
        rnd = sorted(v for n, v in f1.items() if n in suite.RANDOM_SCENES)
        cnt = [
            runs[(n, ratio)]["counting"]["accuracy"]
            for n in names
            if n in suite.RANDOM_SCENES and runs[(n, ratio)].get("counting", {}).get("crossings")
        ]
        fts = [runs[(n, ratio)]["nuisance"] for n in cdnet]
        sway = sum(runs[(n, ratio)]["nuisance"]["false_tracks"] for n in swaying)
        rows.append(
            f"| {ratio:g} | "
            + " | ".join(f"{f1[n]:.3f}" for n in real)
            + f" | {np.mean(rnd):.3f} | {np.mean(rnd[: max(1, len(rnd) // 10)]):.3f} | "
            + f"{np.mean(cnt):.2f} | "
            + " | ".join(f"{t['false_tracks']} / {t['tracks']}" for t in fts)
            + f" | {sway} |"
        )
    return rows


ENVELOPES = (1, 4, 8)


def envelope_table(names: list[str]) -> list[str]:
    """IoU-0.5 F (regions found on CDnet) and counts per envelope length."""
    jobs: list[suite.Job] = [
        (n, "proposed", (("track_envelope_frames", e),), 0) for n in names for e in ENVELOPES
    ]
    runs = {
        (r["clip"], r["params"]["track_envelope_frames"]): r
        for r in suite.run_jobs(jobs, 2, "envelope")
    }
    groups = {
        "random: mean": [n for n in names if n in suite.RANDOM_SCENES],
        "nuisance + walkers: mean": [n for n in names if n in suite.NUISANCE_SCENES],
    }
    single = [n for n in names if n not in suite.RANDOM_SCENES and n not in suite.NUISANCE_SCENES]
    rows = [
        "| frames | " + " | ".join(single) + " | " + " | ".join(groups) + " | random: worst tenth "
        "| counts, random mean |",
        "|---" * (len(single) + len(groups) + 3) + "|",
    ]
    for e in ENVELOPES:

        def f1(n: str, e: int = e) -> float:
            r = runs[(n, e)]
            if r["scores"]:
                return float(r["scores"][0]["iou50"]["f1"])
            return float(r["nuisance"]["found"] or 0.0)  # CDnet: regions found

        rnd = sorted(f1(n) for n in groups["random: mean"])
        cnt = [
            runs[(n, e)]["counting"]["accuracy"]
            for n in groups["random: mean"]
            if runs[(n, e)].get("counting", {}).get("crossings")
        ]
        rows.append(
            f"| {e} | "
            + " | ".join(f"{f1(n):.3f}" for n in single)
            + " | "
            + " | ".join(f"{np.mean([f1(n) for n in g]):.3f}" for g in groups.values())
            + f" | {np.mean(rnd[: max(1, len(rnd) // 10)]):.3f} | {np.mean(cnt):.2f} |"
        )
    return rows


RELINKS = (0, 10, 25, 50, 100)


def relink_table(names: list[str]) -> list[str]:
    """Per relinking memory: IDF1, IoU-0.5 F and the crossings matched (recall) per clip;
    the random scenes' means."""
    jobs: list[suite.Job] = [
        (n, "proposed", (("track_relink_frames", k),), 0) for n in names for k in RELINKS
    ]
    runs = {
        (r["clip"], r["params"]["track_relink_frames"]): r
        for r in suite.run_jobs(jobs, 2, "relink")
    }
    rnd = [n for n in names if n in suite.RANDOM_SCENES]
    single = [n for n in names if n not in suite.RANDOM_SCENES]
    rows = [
        "| frames | " + " | ".join(single) + f" | {len(rnd)} random scenes: mean |",
        "|---" * (len(single) + 2) + "|",
    ]

    def cell(got: list[dict[str, Any]]) -> str:
        s = [r["scores"][0] for r in got]
        c = [r["counting"] for r in got if r.get("counting", {}).get("crossings")]
        recall = np.mean([x["matched"] / x["crossings"] for x in c]) if c else float("nan")
        f1 = np.mean([x["iou50"]["f1"] for x in s])
        return (
            f"IDF1 {np.mean([x['idf1'] for x in s]):.3f}, F {f1:.3f}"
            f"; counts {np.mean([x['accuracy'] for x in c]):.2f}, matched {recall:.2f}"
        )

    for k in RELINKS:
        cells = [cell([runs[(n, k)]]) for n in single] + [cell([runs[(n, k)] for n in rnd])]
        rows.append(f"| {k} | " + " | ".join(cells) + " |")
    return rows


# Settings compared on the box clips: a label and the TrackerConfig changes.
Settings = tuple[tuple[str, dict[str, Any]], ...]
SIZES: Settings = (
    ("0.4, 0.5", {"track_partial_area": 0.4, "track_size_smoothing": 0.5}),
    ("0.6, 0.5", {"track_partial_area": 0.6, "track_size_smoothing": 0.5}),
    ("0.4, 0.8", {"track_partial_area": 0.4, "track_size_smoothing": 0.8}),
)
STAYS: Settings = (("0 (off)", {"track_stay_ratio": 0.0}),) + tuple(
    (f"{v:g}", {"track_stay_ratio": v}) for v in (0.3, 0.5, 0.7)
)
MERGES: Settings = tuple(
    (f"{k}" + (" (off)" if k == 0 else ""), {"track_merge_velocity_frames": k})
    for k in (0, 5, 10, 20)
)
GAINS: Settings = (
    ("off", {"foreground_gain_compensation": False}),
    ("on (default)", {"foreground_gain_compensation": True}),
)

COLUMNS: Settings = (
    (
        "the mask's extent, this frame's width",
        {"track_centre_on_foreground": False, "track_width_smoothing": 0.0},
    ),
    ("centred, this frame's width", {"track_width_smoothing": 0.0}),
    ("centred, width smoothing 0.3", {"track_width_smoothing": 0.3}),
    ("centred, width smoothing 0.5", {"track_width_smoothing": 0.5}),
    ("centred, width smoothing 0.7 (defaults)", {}),
    (
        "the mask's extent, width smoothing 0.5",
        {"track_centre_on_foreground": False, "track_width_smoothing": 0.5},
    ),
)


def settings_table(names: list[str], settings: Settings, head: str, tag: str) -> list[str]:
    """Per setting: IoU-0.5 F, IDF1 and counts per real clip, the street's F, the random
    scenes' mean / worst tenth / IDF1 / counts, CDnet's regions found and the walkers'
    mean F and false tracks (those of the nuisance scenes with walkers, summed)."""
    jobs: list[suite.Job] = [
        (n, "proposed", tuple(sorted(changes.items())), 0) for n in names for _, changes in settings
    ]
    label = {tuple(sorted(changes.items())): key for key, changes in settings}
    runs = {
        (r["clip"], label[tuple(sorted(r["params"].items()))]): r
        for r in suite.run_jobs(jobs, 2, tag)
    }
    real = [n for n in names if n in ("MOT17-09", "PETS09-S2L1")]
    rnd = [n for n in names if n in suite.RANDOM_SCENES]
    cdnet = [n for n in names if n.startswith("CDnet")]
    walkers = [n for n in names if n.endswith("+ walkers")]
    rows = [
        f"| {head} | "
        + " | ".join(f"{n}: F, IDF1, counts" for n in real)
        + " | street F | random: F mean, worst tenth, IDF1, counts | "
        + " | ".join(f"{n} found" for n in cdnet)
        + " | walkers: F mean, false tracks |",
        "|---" * (len(real) + len(cdnet) + 4) + "|",
    ]

    def score(n: str, key: str, what: str) -> float:
        r = runs[(n, key)]
        if what == "counts":
            return float(r["counting"]["accuracy"])
        if what in ("found", "false_tracks"):
            return float(r["nuisance"][what])
        s = r["scores"][0]
        return float(s["iou50"]["f1"] if what == "f1" else s["idf1"])

    for key, _ in settings:
        f1 = sorted(score(n, key, "f1") for n in rnd)
        cells = [
            f"{score(n, key, 'f1'):.3f}, {score(n, key, 'idf1'):.3f}, {score(n, key, 'counts'):.2f}"
            for n in real
        ]
        cells.append(f"{score('synthetic street', key, 'f1'):.3f}")
        cells.append(
            f"{np.mean(f1):.3f}, {np.mean(f1[: max(len(f1) // 10, 1)]):.3f}, "
            f"{np.mean([score(n, key, 'idf1') for n in rnd]):.3f}, "
            f"{np.mean([score(n, key, 'counts') for n in rnd]):.2f}"
        )
        cells += [f"{score(n, key, 'found'):.2f}" for n in cdnet]
        cells.append(
            f"{np.mean([score(n, key, 'f1') for n in walkers]):.3f}, "
            f"{sum(score(n, key, 'false_tracks') for n in walkers):.0f}"
        )
        rows.append(f"| {key} | " + " | ".join(cells) + " |")
    return rows


TABLES = (
    "band",
    "height",
    "rules",
    "shadow",
    "envelope",
    "relink",
    "sizes",
    "stay",
    "merge",
    "gain",
    "columns",
)


def main() -> int:
    wanted = sys.argv[1:] or list(TABLES)
    unknown = sorted(set(wanted) - set(TABLES))
    if unknown:
        print(f"error: unknown table(s) {unknown}; known: {', '.join(TABLES)}", file=sys.stderr)
        return 2
    cv2.setNumThreads(1)
    clips = suite.discover(data_dir())
    if "relink" in wanted:
        names = suite.load(_track_clips(clips), variants=())
        print("\n".join(relink_table(names)) + "\n")
    for table, settings, head in (
        ("sizes", SIZES, "partial area, smoothing"),
        ("stay", STAYS, "stay ratio"),
        ("merge", MERGES, "merge velocity frames"),
        ("gain", GAINS, "global gain divided out"),
        ("columns", COLUMNS, "the box's columns"),
    ):
        if table in wanted:
            names = suite.load(_box_clips(clips), variants=())
            print("\n".join(settings_table(names, settings, head, table)) + "\n")
    for table, field, values, head in (
        ("band", "band", BANDS, "band (of the box height)"),
        ("height", "height_frames", HEIGHT_FRAMES, "height frames"),
    ):
        if table in wanted:
            names = suite.load(_track_clips(clips), variants=())
            print("\n".join(line_table(names, field, values, head)) + "\n")
    if "rules" in wanted:
        rules_main(clips)
    if "shadow" in wanted:
        shadow_main(clips)
    if "envelope" in wanted:
        names = suite.load(_box_clips(clips), variants=())
        print("\n".join(envelope_table(names)) + "\n")
    return 0


def _track_clips(clips: list[suite.SuiteClip]) -> list[suite.SuiteClip]:
    """The clips with ground-truth tracks (the relinking and band tables')."""
    return [c for c in clips if c.kind in ("real", "synthetic", "random")]


def _box_clips(clips: list[suite.SuiteClip]) -> list[suite.SuiteClip]:
    """The clips whose boxes the envelope and sizes tables score: real, random, CDnet,
    the street and the nuisance scenes with walkers."""
    return [
        c
        for c in clips
        if c.kind in ("real", "random")
        or c.cdnet
        or c.name == "synthetic street"
        or (c.kind == "nuisance" and "walkers" in c.name)
    ]


def rules_main(clips: list[suite.SuiteClip]) -> None:
    nuisance_clips = [
        c
        for c in clips
        if c.kind in ("real", "random")
        or c.cdnet
        or c.name == "synthetic street"
        or any(k in (c.scene or "") for k in RULE_SCENES)
    ]
    names = suite.load(nuisance_clips, variants=())
    print("\n".join(rules_table(names)) + "\n")


def shadow_main(clips: list[suite.SuiteClip]) -> None:
    shadow_clips = [
        c
        for c in clips
        if c.kind in ("real", "random")
        or c.cdnet
        or (
            c.kind == "nuisance"
            and "walkers" not in c.name
            and any(k in c.name for k in RULE_SCENES)
        )
    ]
    names = suite.load(shadow_clips, variants=())
    print("\n".join(shadow_table(names)) + "\n")


if __name__ == "__main__":
    sys.exit(main())
