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
    called per track and per frame)."""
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
            back, back_ok = _lk(cur, prev, new_xy[idx], cfg)
            err = np.linalg.norm(back - pts[idx], axis=1)
            ok[idx] &= back_ok & (err <= cfg.fb_max_error_px)
    return new_xy, ok
