"""``python -m flowsentry_eval clip ...`` (one result), ``python -m flowsentry_eval paper`` (the
paper's tables and studies), ``python -m flowsentry_eval suite`` (every clip, beside the MOG2
baseline), ``python -m flowsentry_eval loco`` (the leave-one-clip-out check of the defaults),
``python -m flowsentry_eval generators`` (the feature-generator study) and
``python -m flowsentry_eval speed`` (the cost table alone)."""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

from .clip import prepare
from .paths import data_dir
from .runner import METHODS, SPEED_FRAMES, SPEED_REPEATS, WITH_IDS, make_method, run, setting
from .variants import NOISES


def parse_size(text: str) -> tuple[int, int]:
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected WxH, e.g. 384x288, got {text!r}") from None
    if w < 16 or h < 16:
        raise argparse.ArgumentTypeError(f"expected at least 16x16, got {text!r}")
    return w, h


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m flowsentry_eval", description=__doc__)
    sub = ap.add_subparsers(dest="cmd", required=True)
    c = sub.add_parser("clip", help="score one method on one clip")
    c.add_argument("--video", required=True, type=Path)
    c.add_argument("--gt", required=True, type=Path)
    c.add_argument("--gt-format", choices=("mot", "caviar"), default=None)
    c.add_argument("--size", type=parse_size, default=None, help="resize to WxH (INTER_AREA)")
    c.add_argument("--noise", choices=NOISES, default=None)
    c.add_argument("--jitter", type=float, default=0.0, help="camera jitter, px")
    c.add_argument("--method", choices=sorted(METHODS), default="proposed")
    c.add_argument("--iou", type=float, default=0.5, help="IoU threshold of the headline rule")
    c.add_argument(
        "--moving-only",
        action="store_true",
        help="CAVIAR: drop gt boxes whose movement is 'inactive'",
    )
    c.add_argument("--seed", type=int, default=0)
    c.add_argument("--json", action="store_true", help="print one JSON object")
    p = sub.add_parser("paper", help="regenerate the paper's tables and studies")
    p.add_argument(
        "--data",
        type=Path,
        default=None,
        help="dataset folder (default: $FLOWSENTRY_DATA or ../shared/data)",
    )
    p.add_argument("--out", type=Path, default=Path("out/paper"))
    p.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    u = sub.add_parser(
        "suite",
        help="every clip with ground truth and the synthetic scenes, beside the MOG2 baseline",
    )
    u.add_argument("--data", type=Path, default=None, help="as for paper")
    u.add_argument("--out", type=Path, default=None, help="also write suite.md and suite.json")
    u.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    u.add_argument(
        "--scenes",
        choices=("all", "basic"),
        default="all",
        help="synthetic scenes: every one (nuisance and random scenes too) or demo and street",
    )
    u.add_argument(
        "--set",
        type=setting,
        action="append",
        default=[],
        dest="changes",
        metavar="NAME=VALUE",
        help="a tracker setting changed from the defaults (repeatable); the run is then "
        "written to --out as suite.md / suite.json, never into the docs' results",
    )
    o = sub.add_parser(
        "loco",
        help="leave-one-clip-out check of the defaults (sweep, selection on the other clips)",
    )
    o.add_argument("--data", type=Path, default=None, help="as for paper")
    o.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    g = sub.add_parser(
        "generators",
        help="the feature-generator study (the paper's Figs. 6-11) on every clip",
    )
    g.add_argument("--data", type=Path, default=None, help="as for paper")
    g.add_argument(
        "--out",
        type=Path,
        default=Path("out/paper"),
        help="folder of results.json (the study replaces its part) and the plots",
    )
    g.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    s = sub.add_parser(
        "speed", help="the speed table of `paper` alone: ms/frame and ratios to bare LK"
    )
    s.add_argument("--data", type=Path, default=None, help="as for paper")
    s.add_argument(
        "--repeats", type=int, default=SPEED_REPEATS, help="timed runs per method (>= 1)"
    )
    s.add_argument(
        "--frames", type=int, default=SPEED_FRAMES, help="frames per run (2 to the clip's length)"
    )
    args = ap.parse_args(argv)

    if args.cmd == "paper":
        from .paper import main as paper_main

        return paper_main(args.data or data_dir(), args.out, max(1, args.workers))
    if args.cmd == "suite":
        from .suite import main as suite_main

        return suite_main(
            args.data or data_dir(),
            args.out,
            max(1, args.workers),
            args.scenes,
            dict(args.changes),
        )
    if args.cmd == "loco":
        from .loco import main as loco_main

        return loco_main(args.data or data_dir(), max(1, args.workers))
    if args.cmd == "generators":
        from .paper import generators_main

        return generators_main(args.data or data_dir(), args.out, max(1, args.workers))
    if args.cmd == "speed":
        from .paper import speed_main

        if args.repeats < 1:
            print("error: --repeats must be >= 1", file=sys.stderr)
            return 2
        return speed_main(args.data or data_dir(), args.repeats, args.frames)

    for path in (args.video, args.gt):
        if not path.exists():
            print(f"error: {path}: no such file", file=sys.stderr)
            return 2
    if not 0.0 < args.iou <= 1.0:
        print(f"error: --iou must be in (0, 1], got {args.iou}", file=sys.stderr)
        return 2
    if args.jitter < 0:
        print(f"error: --jitter must be >= 0, got {args.jitter}", file=sys.stderr)
        return 2
    try:
        clip = prepare(
            args.video,
            args.gt,
            gt_format=args.gt_format,
            size=args.size,
            noise=args.noise,
            jitter_px=args.jitter,
            seed=args.seed,
            moving_only=args.moving_only,
        )
    except ValueError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    res = run(make_method(args.method), clip, args.method, args.method in WITH_IDS, args.iou)
    d = res.as_dict()
    if args.json:
        print(json.dumps(d))
    else:
        h = res.evaluation.hit
        ids = (
            f"; MOTA {d['mota']:.3f} IDF1 {d['idf1']:.3f} HOTA {d['hota']:.3f}"
            if "mota" in d
            else ""
        )
        print(
            f"{args.method} on {args.video.name} ({clip.size[0]}x{clip.size[1]}, "
            f"{d['frames']} frames): IoU>={args.iou} P {d['precision']:.3f} R {d['recall']:.3f} "
            f"F {d['f1']:.3f} (TP {d['tp']} FP {d['fp']} FN {d['fn']}); hit F "
            f"{h.f1:.3f}{ids}; {d['ms_per_frame']:.2f} ms/frame"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
