"""One pyramidal Lucas-Kanade step with a selective forward-backward check.

Bouguet, J.-Y. "Pyramidal implementation of the affine Lucas Kanade feature tracker", 2000;
OpenCV ``calcOpticalFlowPyrLK``. The forward-backward check (Kalal, Mikolajczyk & Matas,
"Forward-backward error", ICPR 2010) tracks the result back to the previous frame and drops
points that do not return to where they started. Checking every point doubles the cost of
the step, so only points that moved at least ``fb_min_motion_px`` are checked: a point that
did not move (relative to the median flow) cannot raise a false alarm, and on real footage
most points are background.
"""

from __future__ import annotations

import cv2
import numpy as np
import numpy.typing as npt

from .config import TrackerConfig


def column_median(a: npt.NDArray[np.float32]) -> npt.NDArray[np.float32]:
    """``np.median(a, axis=0)`` for a small (K >= 1, D) array, without its overhead (it is
    called every frame; :func:`tracker.matching.group_medians` computes the same per
    track)."""
    s = np.sort(a, axis=0)
    k = s.shape[0]
    out: npt.NDArray[np.float32] = (s[(k - 1) // 2] + s[k // 2]) / 2
    return out


def _lk(
    a: npt.NDArray[np.uint8],
    b: npt.NDArray[np.uint8],
    pts: npt.NDArray[np.float32],
    cfg: TrackerConfig,
) -> tuple[npt.NDArray[np.float32], npt.NDArray[np.bool_]]:
    win = (cfg.lk_win_size_px, cfg.lk_win_size_px)
    criteria = (
        cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_COUNT,
        cfg.lk_max_iterations,
        cfg.lk_epsilon,
    )
    nxt, status, _err = cv2.calcOpticalFlowPyrLK(
        a,
        b,
        pts.reshape(-1, 1, 2),
        None,
        winSize=win,
        maxLevel=cfg.lk_max_level,
        criteria=criteria,
    )
    return nxt.reshape(-1, 2).astype(np.float32, copy=False), status.reshape(-1).astype(bool)


def _backward(
    cur: npt.NDArray[np.uint8],
    prev: npt.NDArray[np.uint8],
    xy: npt.NDArray[np.float32],
    start: npt.NDArray[np.float32],
    cfg: TrackerConfig,
) -> tuple[npt.NDArray[np.float32], npt.NDArray[np.bool_]]:
    """The backward pass on the part of the frames that holds the points to check.

    Building the two pyramids costs most of an LK call on a few dozen points, in
    proportion to the area, and the moved points usually lie in a fraction of the frame.
    The crop keeps ``margin`` pixels around them (LK's window at the coarsest level plus
    the pyramid's border effects) and starts at a multiple of 2**maxLevel, so that its
    pyramid levels sample the frame as the whole frame's do. The results differ from the
    whole frame's only by LK's rounding (a few 1e-4 px; on PETS09 at 384x288, 10 of
    18,167 checks changed their verdict and the scores did not move). It pays on PETS09,
    where the crop is 40 % of the frame on average (``docs/tracker.md``).
    """
    h, w = cur.shape[:2]
    step = 1 << cfg.lk_max_level
    margin = (cfg.lk_win_size_px // 2 + 4) * step
    both = np.concatenate([xy, start])
    lo = np.floor(both.min(axis=0)) - margin
    hi = np.ceil(both.max(axis=0)) + margin
    x1, y1 = (max(int(v), 0) // step * step for v in lo)
    x2, y2 = min(int(hi[0]) + 1, w), min(int(hi[1]) + 1, h)
    if (x2 - x1) * (y2 - y1) > 0.8 * w * h:
        return _lk(cur, prev, xy, cfg)
    off = np.array([x1, y1], np.float32)
    back, ok = _lk(cur[y1:y2, x1:x2], prev[y1:y2, x1:x2], xy - off, cfg)
    return back + off, ok


def track_points(
    prev: npt.NDArray[np.uint8],
    cur: npt.NDArray[np.uint8],
    pts: npt.NDArray[np.float32],
    cfg: TrackerConfig,
) -> tuple[npt.NDArray[np.float32], npt.NDArray[np.bool_]]:
    """Move ``pts`` from ``prev`` to ``cur``.

    Parameters
    ----------
    prev, cur : (H, W) uint8 images.
    pts : (N, 2) float32, pixels in ``prev``.

    Returns
    -------
    new_xy : (N, 2) float32, pixels in ``cur``.
    ok : (N,) bool, False where the flow failed, the point left the frame, or (when
        ``cfg.forward_backward``) it failed the forward-backward check.
    """
    n = int(pts.shape[0])
    if n == 0:
        return np.zeros((0, 2), np.float32), np.zeros(0, bool)
    new_xy, ok = _lk(prev, cur, pts, cfg)
    h, w = cur.shape[:2]
    ok &= np.isfinite(new_xy).all(axis=1)
    ok &= (new_xy[:, 0] >= 0) & (new_xy[:, 0] <= w - 1) & (new_xy[:, 1] >= 0)
    ok &= new_xy[:, 1] <= h - 1
    if cfg.forward_backward:
        # Motion relative to the median flow, so camera shake alone does not make every
        # point "moved" (and the check as costly as checking all of them).
        d = new_xy - pts
        if ok.any():
            d = d - column_median(d[ok])
        moved = ok & (np.linalg.norm(d, axis=1) >= cfg.fb_min_motion_px)
        idx = np.flatnonzero(moved)
        if idx.size:
            back, back_ok = _backward(cur, prev, new_xy[idx], pts[idx], cfg)
            err = np.linalg.norm(back - pts[idx], axis=1)
            ok[idx] &= back_ok & (err <= cfg.fb_max_error_px)
    return new_xy, ok
