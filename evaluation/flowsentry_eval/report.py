"""Markdown tables and PNG plots from the ``paper`` command's results document."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from flowsentry_eval.baselines import HaarBaseline
from tracker import TrackerConfig, processing_factor

from . import generators, loco, suite
from .published import PAPER, PAPER_CAVIAR, PAPER_NOISE
from .runner import SPEED_FRAMES, SPEED_REPEATS

NAMES = {
    "proposed": "proposed (ours)",
    "lk": "LK (frame-to-frame threshold)",
    "farneback": "Farneback (magnitude threshold)",
    "hog": "HOG people detector",
    "haar": "Haar full-body cascade",
    "mog2": "MOG2 + connected components",
}


def _factor_768(doc: dict[str, Any]) -> int:
    """The processing factor of a 768x576 frame under the run's defaults (a results file of
    another tree may hold settings this one no longer has: only the width is read)."""
    width = doc["tracker_defaults"]["processing_width_px"]
    return processing_factor(768, 576, TrackerConfig(processing_width_px=width))


def _runs(doc: dict[str, Any], group: str) -> list[dict[str, Any]]:
    return [r for r in doc["runs"] if r["job"]["group"] == group]


def _row(r: dict[str, Any], paper: dict[str, Any] | None) -> str:
    h = r["hit"]
    pf = f"{paper['f']:.2f}" if paper else "—"
    return (
        f"| {NAMES[r['method']]} | {h['tp']} | {h['fp']} | {h['fn']} | {h['precision']:.2f} | "
        f"{h['recall']:.2f} | **{h['f1']:.2f}** | {pf} | {r['precision']:.2f} | "
        f"{r['recall']:.2f} | **{r['f1']:.2f}** | {r['iou30']['f1']:.2f} | "
        f"{r['ms_per_frame']:.1f} |"
    )


HEAD = (
    "| method | TP (hit) | FP (hit) | FN (hit) | P (hit) | R (hit) | F (hit) | F paper | "
    "P IoU.5 | R IoU.5 | F IoU.5 | F IoU.3 | ms/frame |\n|---|---|---|---|---|---|---|---|"
    "---|---|---|---|---|"
)


def _caviar_section(doc: dict[str, Any]) -> list[str]:
    from .paths import CAVIAR_VIDEO_NUMBER, VIDEO_SUFFIXES

    lines = ["## CAVIAR (384x288), Table 1's videos 1-3", ""]
    runs = _runs(doc, "caviar")
    if not runs:
        lines.append(
            f"Not run: no CAVIAR video was found under `{doc.get('caviar_dir', 'CAVIAR')}` "
            "(the ground-truth XML files are there, the videos are not). A clip is included "
            f"as soon as its video ({', '.join(f'`{x}`' for x in VIDEO_SUFFIXES)}) sits next "
            "to its XML file."
        )
        return lines
    lines += [
        "| clip (paper's video) | method | F hit (all boxes) | F IoU.5 (all) | "
        "F hit (moving only) | F paper |",
        "|---|---|---|---|---|---|",
    ]
    clips = sorted({r["job"]["clip"] for r in runs})
    for clip in clips:
        number = CAVIAR_VIDEO_NUMBER.get(clip)
        for m in dict.fromkeys(r["method"] for r in runs):
            sel = {
                r["job"]["moving_only"]: r
                for r in runs
                if r["job"]["clip"] == clip and r["method"] == m
            }
            if False not in sel or True not in sel:
                continue
            paper = PAPER_CAVIAR.get(m, {}).get(number or 0)
            lines.append(
                f"| {clip} ({number or '—'}) | {NAMES[m]} | {sel[False]['hit']['f1']:.2f} | "
                f"{sel[False]['f1']:.2f} | {sel[True]['hit']['f1']:.2f} | "
                f"{f'{paper:.2f}' if paper else '—'} |"
            )
    return lines


def _suite_section(doc: dict[str, Any]) -> list[str]:
    """Every clip beside MOG2, and the leave-one-clip-out check (when the doc has them)."""
    if "suite" not in doc:
        return []
    lines = [
        "## Every clip (`python -m flowsentry_eval suite`)",
        "",
        "The tracker's defaults and the plain MOG2 baseline (`MOG2Baseline()`, one setting "
        "for every camera) on every clip with ground truth in the data folder and on the "
        "synthetic scenes (the demo, the street, "
        f"{len(suite.NUISANCE_SCENES)} nuisance scenes of 60 s, "
        f"{len(suite.RANDOM_SCENES)} seeded random scenes); variants (another frame rate, "
        "size, a swaying camera) below them, outside the averages. First report: frames "
        "from a person's first ground-truth box to their first box at IoU >= 0.5, the "
        "median over people, in seconds at the clip's rate. Then the line counts "
        "(`evaluation/flowsentry_eval/counting.py`) and the nuisance motion, on the clips "
        "with per-pixel "
        "truth (CDnet: each clip from its JPEG originals and again from its H.264 copy, "
        "as a camera sends it) and the nuisance scenes (`evaluation/flowsentry_eval/nuisance.py`).",
        "",
        *suite.markdown(doc["suite"]),
    ]
    if "loco" in doc:
        lines += [
            "",
            "## Leave-one-clip-out check of the defaults (`python -m flowsentry_eval loco`)",
            "",
            "Each clip's IoU-0.5 F is the mean of runs started cold at "
            f"{', '.join(f'{s:.0%}' for s in doc['loco']['starts'])} of the clip.",
            "",
            *loco.markdown(doc["loco"]),
        ]
    return lines


def speed_lines(doc: dict[str, Any], repeats: int, frames: int) -> list[str]:
    """The speed table of ``doc["speed"]`` (see :func:`flowsentry_eval.paper.speed_table`)."""
    lines = [
        f"## Speed (single-threaded, frames decoded beforehand, {frames} frames x {repeats} "
        "runs; a ratio is the median of the per-run ratios, the reference timed in each run)",
        "",
        "| size | method | ms/frame (mean ± sd) | x bare LK | x LK baseline |",
        "|---|---|---|---|---|",
    ]
    for size, row in doc["speed"].items():
        ref = row["bare_lk"]
        lines.append(
            f"| {size} | bare calcOpticalFlowPyrLK, 200 pts | "
            f"{ref['mean_ms']:.2f} ± {ref['sd_ms']:.2f} | 1.00 | — |"
        )
        for m, c in row.items():
            if m == "bare_lk":
                continue
            lines.append(
                f"| {size} | {m} | {c['mean_ms']:.2f} ± {c['sd_ms']:.2f} | "
                f"{c['x_bare_lk']:.2f} | {c['x_lk_baseline']:.2f} |"
            )
    return lines


def _study_section(doc: dict[str, Any]) -> list[str]:
    """The parameter studies' tables; the 768x576 one is replaced by a sentence when it
    repeats the 384x288 one value for value."""
    lines: list[str] = []
    study_rows: dict[str, list[str]] = {}
    for g in ("study_window", "study_alpha", "study_tau", "size_L_study_alpha"):
        study_rows[g] = []
        for r in sorted(_runs(doc, g), key=lambda r: next(iter(r["job"]["params"].values()))):
            v = next(iter(r["job"]["params"].values()))
            h = r["hit"]
            study_rows[g].append(
                f"| {v} | {h['precision']:.3f} | {h['recall']:.3f} | {h['f1']:.3f} | "
                f"{r['f1']:.3f} |"
            )
    for g, title in (
        ("study_window", "window_frames"),
        ("study_alpha", "distance_threshold_px"),
        ("study_tau", "estimation_frames"),
        ("size_L_study_alpha", "distance_threshold_px at 768x576"),
    ):
        lines += [f"**{title}**", ""]
        if g == "size_L_study_alpha" and study_rows[g] == study_rows["study_alpha"]:
            f = _factor_768(doc)
            lines += [
                f"The same figures as at 384x288, value for value: 768x576 frames are reduced "
                f"by {f} before processing, and alpha is in pixels of the processed frame.",
                "",
            ]
            continue
        lines += ["| value | P (hit) | R (hit) | F (hit) | F IoU.5 |", "|---|---|---|---|---|"]
        lines += [*study_rows[g], ""]
    return lines


def merge_part(out: Path, key: str, part: dict[str, Any]) -> bool:
    """Replace ``key`` of ``out/results.json`` with ``part`` and render ``results.md`` again
    (what ``generators`` and ``suite --out`` do); False, nothing written, without one."""
    results = out / "results.json"
    if not results.is_file():
        return False
    doc = json.loads(results.read_text())
    doc[key] = part
    results.write_text(json.dumps(doc, indent=1, default=str))
    (out / "results.md").write_text(render_markdown(doc))
    return True


def render_markdown(doc: dict[str, Any]) -> str:

    lines = [
        "# Results: every clip, and the paper's tables on PETS09-S2L1, regenerated",
        "",
        "Produced by `python -m flowsentry_eval paper --out docs` "
        f"(OpenCV {doc['opencv']}, {doc['cpu_count']} cores, {doc['elapsed_s']} s in all).",
        "Protocol (`evaluation/flowsentry_eval/metrics.py`): Hungarian one-to-one matching "
        "per frame; "
        "hit rule = prediction centre inside the gt box; every gt box counted.",
        "",
        *_suite_section(doc),
        "",
        "## Table 1 — optical-flow methods, 384x288 (4_S)",
        "",
        HEAD,
    ]
    for r in _runs(doc, "table1"):
        lines.append(_row(r, PAPER.get(("table1", r["method"]))))
    f = _factor_768(doc)
    lines += [
        "",
        "## Table 2 — against pedestrian classifiers, 768x576 (4_L)",
        "",
        f"Every method is given the 768x576 frames; the proposed tracker reduces them by {f} "
        f"before processing ({768 // f}x{576 // f}: the integer factor that brings the width "
        "closest to `processing_width_px`), the classifiers and MOG2 work at full size.",
        "",
        HEAD,
    ]
    for r in _runs(doc, "table2"):
        lines.append(_row(r, PAPER.get(("table2", r["method"]))))
    lines += [
        "",
        "## Table 3 — noise on every frame (384x288), F under the hit rule (IoU 0.5 in brackets)",
        "",
        "| method | blur | Poisson | Gaussian | salt & pepper | jitter 2 px | none |",
        "|---|---|---|---|---|---|---|",
    ]
    base = {r["method"]: r for r in _runs(doc, "table1")}
    for m in ("proposed", "lk", "farneback"):
        cells = []
        for n in ("blur", "poisson", "gaussian", "saltpepper"):
            rr = [r for r in _runs(doc, "table3") if r["method"] == m and r["job"]["noise"] == n]
            pn = PAPER_NOISE[m][n]
            cells.append(
                f"{rr[0]['hit']['f1']:.2f} ({rr[0]['f1']:.2f}; paper {pn:.2f})" if rr else "—"
            )
        jr = [r for r in _runs(doc, "jitter") if r["method"] == m]
        cells.append(f"{jr[0]['hit']['f1']:.2f} ({jr[0]['f1']:.2f})" if jr else "—")
        b = base.get(m)
        cells.append(f"{b['hit']['f1']:.2f} ({b['f1']:.2f})" if b else "—")
        lines.append(f"| {NAMES[m]} | " + " | ".join(cells) + " |")
    lines += ["", *_caviar_section(doc)]
    lines += [
        "",
        "## Identity metrics (IoU 0.5)",
        "",
        "| run | MOTA | IDF1 | HOTA | ID switches |",
        "|---|---|---|---|---|",
    ]
    for g in ("table1", "table2"):
        for r in _runs(doc, g):
            if "mota" in r:
                lines.append(
                    f"| {g} {r['method']} | {r['mota']:.3f} | {r['idf1']:.3f} | "
                    f"{r.get('hota', 0.0):.3f} | {r['id_switches']} |"
                )
    lines += ["", *speed_lines(doc, SPEED_REPEATS, SPEED_FRAMES)]
    lines += ["", "## Parameter studies (384x288; plots below)", ""]
    lines += _study_section(doc)
    lines += [
        "![window](fig12_window.png) ![alpha](fig13_alpha.png) ![tau](fig14_tau.png) "
        "![ablation](fig15_ablation.png)",
        "",
    ]
    if "generators" in doc:
        lines += [*generators.section(doc["generators"]), "", *generators.IMAGES, ""]
    lines += [
        "## Baseline tuning (384x288, hit-rule F)",
        "",
        "| method | parameter | value | F (hit) | F IoU.5 |",
        "|---|---|---|---|---|",
    ]
    for t in doc["tuning"]:
        ((k, v),) = t["job"]["params"].items()
        lines.append(f"| {t['method']} | {k} | {v} | {t['hit']['f1']:.3f} | {t['f1']:.3f} |")
    gaps: list[str] = []  # baselines minus the paper
    ours: list[str] = []  # ours minus the paper, per table
    for (table, m), paper in PAPER.items():
        for r in _runs(doc, table):
            if r["method"] == m:
                gap = f"{r['hit']['f1'] - paper['f']:+.2f}"
                (ours if m == "proposed" else gaps).append(
                    f"{table if m == 'proposed' else m} {gap}"
                )
    vs_mog2 = []
    for table in ("table1", "table2"):
        rows = {r["method"]: r for r in _runs(doc, table)}
        if "proposed" in rows and "mog2" in rows:
            vs_mog2.append(
                f"{table} {rows['proposed']['hit']['f1'] - rows['mog2']['hit']['f1']:+.2f} / "
                f"{rows['proposed']['f1'] - rows['mog2']['f1']:+.2f}"
            )
    lines += ["", f"Chosen: `{doc['tuned_baselines']}`.", ""]
    lines.append(
        DISCUSSION.format(
            baseline_gaps=", ".join(gaps),
            ours_gaps=", ".join(ours),
            mog2_gaps=", ".join(vs_mog2),
            flagged=doc["pets_gt"]["flagged_zero"],
            below=100 * doc["pets_gt"]["below_128_px"],
            median=doc["pets_gt"]["median_height_px"],
            haar_min=100 * HaarBaseline.min_height_fraction,
        )
    )
    return "\n".join(lines) + "\n"


DISCUSSION = """## Why our figures and the paper's differ

* **Matching rule.** The paper does not say how a detection is matched to a ground-truth box;
  the hit rule here is our lenient stand-in, so the "F paper" column is a reference, not a
  like-for-like comparison. The strict IoU >= 0.5 rule is the one to judge box quality by.
* **Ours against the paper and against MOG2.** Hit-rule F minus the paper's F: {ours_gaps}.
  The tracker's boxes come from its own background model (a sigma-delta estimator at ~384
  px wide, with a vertical closing), regrouped into people by the person scale it learns
  from the scene, and the points decide which blobs are objects and carry them through
  merges, occlusions and stops; our F minus the MOG2 baseline's (hit / IoU 0.5):
  {mog2_gaps}. What is still missed: far and faint people near the top of the frame
  (including the {flagged} boxes the MOT15 file flags 0) and people standing still longer than
  tau (the estimator lets them go, as the paper's does).
* **Baselines.** Hit-rule F minus the paper's F:
  {baseline_gaps}.
  HOG's default detector looks for people at least 128 px tall (its 64x128 window) while
  {below:.0f} % of the PETS ground-truth boxes are shorter than that at 768x576 (median
  {median:.0f} px), so it misses most people and fits the rest loosely (its recall and
  IoU-0.5 F in Table 2); `HOGBaseline(upscale=...)` would search smaller people, at a cost
  not measured here. Haar runs with a minimum person height of {haar_min:.0f} % of the
  frame, which makes it affordable; its recall may suffer for it. Farneback with a
  threshold on the flow magnitude (tuned above) misses slow and far walkers, and its
  connected components merge neighbours into
  one region, so its boxes almost never reach IoU 0.5; the paper's averaging window (3-30)
  was not studied here, only the threshold. The LK baseline is our pipeline with a
  one-frame window and no estimator (same foreground, confirmation and boxes), so LK vs ours
  isolates the moving window and the estimator, as the paper's comparison intends; the
  ablation plot shows it.
* **Speed.** The ms/frame column of Tables 1-2 was measured while two runs shared the two
  cores; the speed table was measured alone, single-threaded.
"""


def plots(doc: dict[str, Any], out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    for g, fname, xlabel in (
        ("study_window", "fig12_window.png", "window size n (frames)"),
        ("study_alpha", "fig13_alpha.png", "distance threshold alpha (px)"),
        ("study_tau", "fig14_tau.png", "estimation time tau (frames)"),
    ):
        rows = sorted(_runs(doc, g), key=lambda r: next(iter(r["job"]["params"].values())))
        xs = [next(iter(r["job"]["params"].values())) for r in rows]
        fig, ax = plt.subplots(figsize=(5, 3.5))
        ax.plot(xs, [r["hit"]["recall"] for r in rows], "o-", label="recall (hit)")
        ax.plot(xs, [r["hit"]["precision"] for r in rows], "s-", label="precision (hit)")
        ax.plot(xs, [r["hit"]["f1"] for r in rows], "^-", label="F (hit)")
        ax.plot(xs, [r["f1"] for r in rows], "v--", label="F (IoU 0.5)")
        ax.set_xlabel(xlabel)
        ax.set_ylim(0, 1)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
        ax.set_title(f"PETS09-S2L1 384x288: {xlabel}", fontsize=9)
        fig.tight_layout()
        fig.savefig(out / fname, dpi=90)
        plt.close(fig)

    def _label(r: dict[str, Any]) -> str:
        if r["method"] == "lk":
            return "LK"
        return "MW" if r["job"]["params"].get("estimation_frames") == 0 else "MW+Est"

    order = {"LK": 0, "MW": 1, "MW+Est": 2}
    rows = sorted(_runs(doc, "ablation"), key=lambda r: order[_label(r)])
    labels = [_label(r) for r in rows]
    fig, ax = plt.subplots(figsize=(5, 3.5))
    x = range(len(rows))
    ax.bar([i - 0.2 for i in x], [r["hit"]["f1"] for r in rows], 0.4, label="F (hit)")
    ax.bar([i + 0.2 for i in x], [r["f1"] for r in rows], 0.4, label="F (IoU 0.5)")
    ax.set_xticks(list(x), labels)
    ax.set_ylim(0, 1)
    ax.legend(fontsize=8)
    ax.set_title("Ablation, PETS09-S2L1 384x288", fontsize=9)
    fig.tight_layout()
    fig.savefig(out / "fig15_ablation.png", dpi=90)
    plt.close(fig)
