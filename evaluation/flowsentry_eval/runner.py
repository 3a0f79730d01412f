"""Running a method over a prepared clip: predictions, scores and timing."""

from __future__ import annotations

import argparse
import ast
import multiprocessing as mp
import statistics
import sys
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from typing import Any, Protocol, TypeVar

import cv2
import numpy as np
import numpy.typing as npt

from flowsentry_eval.baselines import (
    FarnebackBaseline,
    HaarBaseline,
    HOGBaseline,
    LKBaseline,
    MOG2Baseline,
)
from tracker import FrameResult, Tracker, TrackerConfig

from .clip import Clip
from .metrics import Evaluation, TrackedBox, evaluate


class Method(Protocol):
    def step(self, frame: Any) -> FrameResult: ...

    def reset(self) -> None: ...


# The methods every command can run, by name: the tracker ("proposed") and the baselines.
_BASELINES: dict[str, Callable[..., Method]] = {
    "lk": LKBaseline,
    "farneback": FarnebackBaseline,
    "hog": HOGBaseline,
    "haar": HaarBaseline,
    "mog2": MOG2Baseline,
}
METHODS = ("proposed", *_BASELINES)
WITH_IDS = {"proposed", "lk"}  # the methods whose tracks carry ids (MOTA, IDF1, HOTA)


def setting(text: str) -> tuple[str, Any]:
    """``--set name=value`` of a command line: a TrackerConfig field and a Python literal,
    validated by the config (an ``argparse`` type: its error is the command's)."""
    name, _, value = text.partition("=")
    if name not in TrackerConfig().to_dict() or not value:
        raise argparse.ArgumentTypeError(
            f"expected name=value with a TrackerConfig field, got {text!r}"
        )
    try:
        parsed = ast.literal_eval(value)
    except (ValueError, SyntaxError) as e:
        raise argparse.ArgumentTypeError(
            f"{text!r}: the value must be a Python literal (4, 0.5, True, 'shi-tomasi')"
        ) from e
    try:
        TrackerConfig().replace(**{name: parsed})
    except (ValueError, TypeError) as e:
        raise argparse.ArgumentTypeError(str(e)) from e
    return name, parsed


def make_method(name: str, params: dict[str, Any] | None = None) -> Method:
    """A fresh instance of method ``name`` (one of :data:`METHODS`) with ``params``: tracker
    configuration fields for "proposed", constructor arguments for a baseline."""
    if name == "proposed":
        return Tracker(TrackerConfig().replace(**(params or {})))
    return _BASELINES[name](**(params or {}))


@dataclass
class RunResult:
    method: str
    evaluation: Evaluation
    ms_per_frame: float

    def as_dict(self) -> dict[str, object]:
        e = self.evaluation
        d: dict[str, object] = {
            "method": self.method,
            "frames": e.frames,
            "iou_threshold": e.iou_threshold,
        }
        d.update(e.iou50.as_dict())
        d["ms_per_frame"] = round(self.ms_per_frame, 3)
        d["iou30"] = e.iou30.as_dict()
        d["hit"] = e.hit.as_dict()
        d.update(e.identity())
        return d


def run(
    method: Method, clip: Clip, name: str, with_ids: bool, iou_threshold: float = 0.5
) -> RunResult:
    """Run ``method`` on every frame of ``clip`` (single-threaded OpenCV) and score it."""
    cv2.setNumThreads(1)
    method.reset()
    pred: dict[int, list[TrackedBox]] = {}
    t0 = time.perf_counter()
    for i, frame in enumerate(clip.frames):
        r = method.step(frame)
        pred[i] = [TrackedBox(t.box, t.id) for t in r.tracks]
    ms = (time.perf_counter() - t0) * 1000.0 / len(clip.frames)
    ev = evaluate(clip.gt, pred, list(range(len(clip.frames))), with_ids, iou_threshold)
    return RunResult(name, ev, ms)


def time_method(make: Callable[[], Method], clip: Clip, repeats: int, frames: int) -> list[float]:
    """ms/frame of ``repeats`` runs over the first ``frames`` frames, single-threaded."""
    cv2.setNumThreads(1)
    out = []
    subset = clip.frames[:frames]
    for _ in range(repeats):
        m = make()
        t0 = time.perf_counter()
        for f in subset:
            m.step(f)
        out.append((time.perf_counter() - t0) * 1000.0 / len(subset))
    return out


# The speed table's protocol: runs per method and size, frames per run.
SPEED_REPEATS = 7
SPEED_FRAMES = 200


def bare_lk_ms(frames: list[npt.NDArray[np.uint8]]) -> float:
    """ms/frame of one bare calcOpticalFlowPyrLK per frame on 200 Shi-Tomasi points
    (winSize 15x15, maxLevel 2, corners detected once on the first frame): the issue's speed
    reference, single-threaded."""
    cv2.setNumThreads(1)
    pts = cv2.goodFeaturesToTrack(frames[0], 200, 0.01, 10)
    t0 = time.perf_counter()
    for a, b in zip(frames[:-1], frames[1:], strict=True):
        cv2.calcOpticalFlowPyrLK(a, b, pts, None, winSize=(15, 15), maxLevel=2)
    return (time.perf_counter() - t0) * 1000.0 / (len(frames) - 1)


def summary(values: list[float]) -> tuple[float, float]:
    return statistics.fmean(values), (statistics.stdev(values) if len(values) > 1 else 0.0)


T = TypeVar("T")
R = TypeVar("R")


def pool_map(fn: Callable[[T], R], items: Iterable[T], workers: int, label: str) -> list[R]:
    """``fn`` over ``items`` in a pool of ``workers`` forked processes (whatever the parent
    loaded before is shared with them), results in completion order, progress on stderr.
    The parent must not have used OpenCV's thread pool (``cv2.setNumThreads(1)`` first): a
    forked child inherits its state without its threads and would wait on it forever."""
    items = list(items)
    out: list[R] = []
    t0 = time.perf_counter()
    with mp.get_context("fork").Pool(workers) as pool:
        for k, r in enumerate(pool.imap_unordered(fn, items), 1):
            out.append(r)
            print(
                f"\r{label}: {k}/{len(items)} runs, {time.perf_counter() - t0:.0f} s",
                end="",
                file=sys.stderr,
                flush=True,
            )
    print(file=sys.stderr)
    return out
