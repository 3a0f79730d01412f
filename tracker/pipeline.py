"""The tracker: owns all per-stream state; ``step(gray) -> FrameResult``.

Per frame (Choi, Kang & Kim, Sensors 2022, 22, 2878, section 3, plus our additions):

0. a frame at least twice ``processing_width_px`` wide is reduced by an integer factor
   (results are given back in its own pixels), and for the background model by a smaller
   one where ``foreground_width_px`` asks for more pixels (:func:`foreground_factor`);
1. whole-frame change guard (brightness step, mass flow failure) -> frame flags;
2. pyramidal LK of every live point, failed points dropped (:mod:`tracker.flow`);
3. camera motion fitted on the points and removed from their window memory
   (:mod:`tracker.camera`);
4. moving-window detector, eqs. (1)-(3) (:mod:`tracker.window`);
5. memorized estimator, eq. (4) (:mod:`tracker.estimator`);
6. foreground blobs (background subtraction, camera-compensated: :mod:`tracker.foreground`)
   confirmed by the reported points become objects with stable ids (:mod:`tracker.objects`);
7. every ``corner_reset_frames`` frames (or when too few points are left) new points
   (Shi-Tomasi corners by default) fill the regions without live points
   (:mod:`tracker.corners`).
"""

from __future__ import annotations

import dataclasses

import cv2
import numpy as np
import numpy.typing as npt

from . import boxes
from .camera import estimate_camera_motion
from .config import TrackerConfig
from .corners import SHI_TOMASI, PointGenerator, away_from, seed_corners
from .estimator import update_estimator
from .flow import track_points
from .foreground import Blob, Foreground
from .nuisance import NuisanceMap, NuisancePicture
from .objects import ObjectTracker, Observations
from .types import FrameFlag, FrameResult, GlobalMotion, PointSet, Track, frozen_array
from .window import MovingWindow
from .window import moving as window_moving


def as_gray(frame: object) -> npt.NDArray[np.uint8]:
    """Validate a frame and return it as a contiguous (H, W) uint8 image.

    Accepts (H, W) uint8 gray, (H, W, 1), or (H, W, 3) BGR uint8.
    """
    if not isinstance(frame, np.ndarray):
        raise TypeError(f"frame: expected a numpy.ndarray, got {type(frame).__name__}")
    if frame.dtype != np.uint8:
        raise TypeError(f"frame: expected dtype uint8, got {frame.dtype}")
    if frame.ndim == 3 and frame.shape[2] == 1:
        frame = frame[:, :, 0]
    if frame.ndim == 3 and frame.shape[2] == 3:
        return np.ascontiguousarray(cv2.cvtColor(frame, cv2.COLOR_BGR2GRAY))
    if frame.ndim != 2:
        raise ValueError(f"frame: expected shape (H, W) or (H, W, 3), got {tuple(frame.shape)}")
    if frame.shape[0] < 2 or frame.shape[1] < 2:
        raise ValueError(f"frame: expected at least 2x2 pixels, got {tuple(frame.shape)}")
    return np.ascontiguousarray(frame)


def _scale_motion(motion: GlobalMotion, f: int) -> GlobalMotion:
    """``motion`` (processed pixels) in the input frame's pixels, where a processed pixel
    centre ``p`` is the input pixel centre ``f * p + c``, ``c = (f - 1) / 2``: the linear part
    is unchanged and the translation becomes ``f * t + c - A c``."""
    a = np.array(motion.matrix, np.float64)[:, :2]
    c = (f - 1) / 2.0
    t = f * np.array([motion.matrix[0][2], motion.matrix[1][2]]) + c - a @ np.array([c, c])
    matrix = (
        (float(a[0, 0]), float(a[0, 1]), float(t[0])),
        (float(a[1, 0]), float(a[1, 1]), float(t[1])),
    )
    return dataclasses.replace(motion, matrix=matrix, dx=float(t[0]), dy=float(t[1]))


def processing_factor(width: int, height: int, config: TrackerConfig) -> int:
    """The integer factor a ``width`` x ``height`` frame is reduced by before processing:
    the one that brings its width closest to ``processing_width_px`` (at least 1, and
    never below 8 rows)."""
    return max(1, min(round(width / config.processing_width_px), height // 8))


def foreground_factor(width: int, height: int, config: TrackerConfig) -> int:
    """The integer factor a ``width`` x ``height`` frame is reduced by for the background
    model: the one that brings its width closest to ``foreground_width_px``, where that is
    finer than the processing size and divides its factor (a processed pixel is then a
    whole block of the foreground's); else the processing factor (and the foreground
    reduces the processed frame further itself where ``foreground_width_px`` is smaller)."""
    f = processing_factor(width, height, config)
    g = max(1, min(round(width / config.foreground_width_px), f))
    return g if f % g == 0 else f


def reduced_size(width: int, height: int, config: TrackerConfig) -> tuple[int, int]:
    """``(width, height)`` a ``width`` x ``height`` frame is reduced to before anything
    else: the foreground's size, the processing size unless the foreground works finer
    (what a decoder that reduces frames itself hands to ``Tracker.step(frame,
    full_size)``)."""
    g = foreground_factor(width, height, config)
    return width // g, height // g


class Tracker:
    """Sparse-optical-flow moving-object tracker with moving window and memorized estimator.

    Parameters
    ----------
    config : the parameters; defaults are the tuned values (see ``docs/results.md``).
    points : where new feature points go (:class:`tracker.corners.PointGenerator`); None:
        Shi-Tomasi corners, the paper's choice.

    Examples
    --------
    >>> tracker = Tracker(TrackerConfig())
    >>> result = tracker.step(gray)          # (H, W) uint8, or (H, W, 3) BGR
    >>> [(t.id, t.box, t.state) for t in result.tracks]
    """

    def __init__(
        self, config: TrackerConfig | None = None, points: PointGenerator | None = None
    ) -> None:
        if config is None:
            config = TrackerConfig()
        if not isinstance(config, TrackerConfig):
            raise TypeError(f"config: expected TrackerConfig, got {type(config).__name__}")
        self.config = config
        if points is not None and not all(
            callable(getattr(points, m, None)) for m in ("capacity", "generate")
        ):
            raise TypeError(
                f"points: expected a PointGenerator (capacity and generate), "
                f"got {type(points).__name__}"
            )
        self.points = SHI_TOMASI if points is None else points
        self.reset()

    def reset(self) -> None:
        """Forget every point and track; the next frame may have any size."""
        cfg = self.config
        self._prev: npt.NDArray[np.uint8] | None = None
        # Two frame buffers used in turn when the frame is processed as given: the caller's
        # array may be refilled in place (a camera reader's buffer) while this one still
        # needs the previous frame.
        self._own: list[npt.NDArray[np.uint8]] = []
        self._shape: tuple[int, int] | None = None  # the input frames' (H, W)
        self._factor = 1  # input pixels per processed pixel
        self._fg_factor = 1  # input pixels per pixel of the frame the foreground gets
        self._alpha_px = cfg.distance_threshold_px  # alpha for this frame size
        self._prev_level = 0.0
        self._xy = np.zeros((0, 2), np.float32)
        self._ids = np.zeros(0, np.int32)
        self._estimator = np.zeros(0, np.int32)
        self._moving = np.zeros(0, bool)
        self._heading = np.zeros((0, 2), np.float32)  # unit direction when last moving
        self._track_of = np.zeros(0, np.int32)
        # Whether each point has moved while it belonged to a track (it came with an object).
        self._carried = np.zeros(0, bool)
        self._window = MovingWindow(cfg.window_frames)
        self._objects: ObjectTracker | None = None  # made for the first frame's size
        self._nuisance: NuisanceMap | None = None  # likewise
        self._fg = Foreground(
            cfg.foreground_width_px,
            cfg.foreground_close_fraction,
            shadow_ratio=cfg.foreground_shadow_ratio,
            gain_compensation=cfg.foreground_gain_compensation,
            config=cfg,
        )
        self._next_point_id = 0
        self._since_reset = 0
        self._capacity = cfg.max_corners  # points a processed frame holds (set at frame 1)
        self._rng = np.random.default_rng(0)  # draws of a generator that draws at random
        self._frame_index = -1

    def nuisance(self) -> NuisancePicture:
        """The nuisance map so far (:mod:`tracker.nuisance`): where points sway rather than
        travel, in cells of the input frame; empty before the first frame."""
        if self._nuisance is None or self._shape is None:
            return NuisancePicture.empty()
        return self._nuisance.picture(self._factor, self._shape[1], self._shape[0])

    @property
    def suppressed(self) -> int:
        """Candidates dropped since :meth:`reset` without being reported though seen moving
        long enough: the ones the travel and appearance rules held back (``TrackerConfig``:
        ``track_min_travel_fraction``, ``appearance_check``)."""
        return 0 if self._objects is None else self._objects.suppressed

    @property
    def frame_index(self) -> int:
        """Index of the last frame processed (-1 before the first)."""
        return self._frame_index

    def step(
        self, frame: npt.NDArray[np.uint8], full_size: tuple[int, int] | None = None
    ) -> FrameResult:
        """Process one frame and return its tracks and point states.

        Parameters
        ----------
        frame : (H, W) uint8 grayscale or (H, W, 3) uint8 BGR. Every frame must have the
            size of the first one until :meth:`reset`.
        full_size : ``(width, height)`` when ``frame`` is a frame of that size already
            reduced to ``reduced_size(width, height, config)`` (e.g. by the video
            decoder): it is then processed as given and the results are in the full
            frame's pixels, as if the full frame had been passed.
        """
        cfg = self.config
        fine, gray = self._processed(as_gray(frame), frame, full_size)
        self._frame_index += 1
        h, w = gray.shape
        level = float(cv2.mean(gray)[0])
        if self._prev is None:
            self._capacity = self.points.capacity(cfg, w, h)
            self._prev, self._prev_level = gray, level
            self._seed(gray)
            return self._result((), GlobalMotion.identity(), ())

        flags: list[FrameFlag] = []
        if abs(level - self._prev_level) > cfg.guard_brightness_step:
            flags.append("lighting_change")

        # 2. Flow.
        n_before = int(self._xy.shape[0])
        new_xy, ok = track_points(self._prev, gray, self._xy, cfg)
        lost = 1.0 - np.count_nonzero(ok) / max(n_before, 1)
        if n_before >= cfg.guard_min_points and lost > cfg.guard_lost_fraction:
            flags.append("flow_failure")

        # 3. Camera motion, removed from the window memory before the new positions go in.
        motion = GlobalMotion.identity()
        matrix: npt.NDArray[np.float64] | None = None
        if cfg.compensate_camera_motion and not flags:
            matrix, motion = estimate_camera_motion(self._xy[ok], new_xy[ok], cfg)
            if motion.valid:
                self._window.transform(matrix)
            else:
                matrix = None
        if "lighting_change" in flags:
            self._fg.relight(fine)
        elif flags:
            self._fg.reset()
        else:
            self._fg.update(fine, matrix)
            if self._fg.flooded:
                # A change too gradual for the brightness test that still turned most of
                # the frame into "foreground": the same guard.
                flags.append("lighting_change")
                self._fg.relight(fine)
        self._keep(ok)
        # Each point's motion this frame relative to the camera.
        before = self._xy[ok]
        if matrix is not None and len(before):
            before = cv2.transform(before.reshape(-1, 1, 2), matrix).reshape(-1, 2)
        self._xy = new_xy[ok]
        flow = self._xy - before
        self._window.push(self._xy)

        # 4-5. Moving window and estimator; the guard suspends detection for this frame.
        if flags:
            self._window.restart()
        window_motion = self._window.motion()
        moving = (
            np.zeros(len(self._xy), bool) if flags else window_moving(window_motion, self._alpha_px)
        )
        self._moving = moving
        self._carried |= moving & (self._track_of >= 0)
        assert self._objects is not None
        tau = self._objects.point_tau(self._track_of)
        self._estimator = update_estimator(self._estimator, moving, tau)
        reported = moving | (self._estimator > 0)
        assert self._nuisance is not None
        if not flags:
            self._nuisance.update(self._xy, moving, self._turned(window_motion, moving))

        # 6. Foreground blobs, confirmed by the points, become tracks.
        blobs: list[Blob] = []
        if self._fg.ready and not flags:
            blobs = self._fg.blobs
        point_blob = self._fg.blob_of(self._xy) if blobs else np.full(len(self._xy), -1, np.int32)
        obs = Observations(
            blobs=blobs,
            mask_of=self._fg.mask_of,
            point_blob=point_blob,
            point_track=self._track_of,
            flow=flow,
            window_motion=window_motion,
            moving=moving,
            reported=reported,
            carried=self._carried,
            camera=matrix,
            allow_new=not flags,
            frame_wh=(w, h),
            alpha_px=self._alpha_px,
            nuisance=self._nuisance,
            gray=gray if cfg.appearance_check else None,
            patches=self._fg.patches if cfg.track_stay_ratio > 0 else None,
            centre_column=self._fg.centre_column,
        )
        self._track_of, tracks = self._objects.update(obs, self._xy)

        self._prev, self._prev_level = gray, level
        result = self._result(tracks, motion, tuple(flags))

        # 7. Corner reset (after the result, so new points show up from the next frame).
        self._since_reset += 1
        low = len(self._xy) < cfg.refill_below_fraction * self._capacity
        if self._since_reset >= cfg.corner_reset_frames or low:
            self._seed(gray)
        elif (
            cfg.motion_seed_frames and self._frame_index % cfg.motion_seed_frames == 0 and not flags
        ):
            self._seed_in_blobs(gray, point_blob)
        return result

    # -- internals ---------------------------------------------------------------------

    def _processed(
        self,
        gray: npt.NDArray[np.uint8],
        frame: npt.NDArray[np.uint8],
        full_size: tuple[int, int] | None,
    ) -> tuple[npt.NDArray[np.uint8], npt.NDArray[np.uint8]]:
        """The frame at the foreground's size and at the processing size (one array when
        they are the same), in buffers this tracker owns; the first frame fixes the input
        size (``full_size`` or the frame's own)."""
        cfg = self.config
        ih, iw = gray.shape if full_size is None else (full_size[1], full_size[0])
        if self._shape is None:
            self._start(ih, iw)
        elif (ih, iw) != self._shape:
            raise ValueError(
                f"frame: expected size {self._shape[1]}x{self._shape[0]} (as the "
                f"previous frames), got {iw}x{ih}; call reset() first"
            )
        g, finer = self._fg_factor, self._fg.finer
        if full_size is not None:
            want = reduced_size(iw, ih, cfg)
            if (gray.shape[1], gray.shape[0]) != want:
                raise ValueError(
                    f"frame: a {iw}x{ih} frame is processed at {want[0]}x{want[1]}, got "
                    f"{gray.shape[1]}x{gray.shape[0]}"
                )
        elif g > 1:
            gray = np.asarray(cv2.resize(gray, (iw // g, ih // g), interpolation=cv2.INTER_AREA))
        if np.may_share_memory(gray, frame):
            if not self._own:
                self._own = [np.empty_like(gray), np.empty_like(gray)]
            self._own.reverse()
            np.copyto(self._own[0], gray)
            gray = self._own[0]
        if finer == 1:
            return gray, gray
        size = (iw // self._factor, ih // self._factor)
        return gray, np.asarray(cv2.resize(gray, size, interpolation=cv2.INTER_AREA))

    def _start(self, ih: int, iw: int) -> None:
        """What the first frame's size decides."""
        cfg = self.config
        self._shape = (ih, iw)
        self._factor = processing_factor(iw, ih, cfg)
        self._fg_factor = foreground_factor(iw, ih, cfg)
        self._fg.finer = self._factor // self._fg_factor
        # Motion in pixels shrinks with the image: on a frame narrower than
        # processing_width_px, alpha shrinks in proportion.
        narrow = (iw // self._factor) / cfg.processing_width_px
        self._alpha_px = cfg.distance_threshold_px * min(1.0, narrow)
        self._objects = ObjectTracker(cfg, ih // self._factor)
        self._nuisance = NuisanceMap(
            (iw // self._factor, ih // self._factor),
            cfg.nuisance_cell_px,
            cfg.nuisance_memory_frames,
            cfg.nuisance_prior_points,
        )

    def _seed_in_blobs(
        self, gray: npt.NDArray[np.uint8], point_blob: npt.NDArray[np.int32]
    ) -> None:
        """New corners inside foreground blobs that have few points (``point_blob``: the
        blob under each live point, -1 none), so that moving objects get points of their
        own; idle points (not reported, not in a track) make room."""
        cfg = self.config
        blobs = self._fg.blobs
        if not blobs:
            return
        f = max(1, int(np.ceil(self._fg.factor)))  # a processed pixel or more
        counts = np.bincount(point_blob + 1, minlength=len(blobs) + 1)[1:].tolist()
        h, w = gray.shape
        # Only blobs that can be objects on their own: pieces join one and need no points.
        min_area = cfg.min_object_area_fraction * w * h
        found: list[npt.NDArray[np.float32]] = []
        spacing = cfg.min_distance_px / 2
        for k, b in enumerate(blobs):
            if b.area < min_area or counts[k] >= cfg.points_per_blob:
                continue
            x1, y1 = max(int(b.box[0]) - f, 0), max(int(b.box[1]) - f, 0)
            x2, y2 = min(int(b.box[2]) + f, w), min(int(b.box[3]) + f, h)
            if x2 - x1 < 4 or y2 - y1 < 4:
                continue
            inside = (self._xy[:, 0] >= x1 - spacing) & (self._xy[:, 0] < x2 + spacing)
            inside &= (self._xy[:, 1] >= y1 - spacing) & (self._xy[:, 1] < y2 + spacing)
            roi = gray[y1:y2, x1:x2]
            mask = away_from(roi.shape, self._xy[inside] - (x1, y1), spacing)
            if mask is None:
                mask = np.full(roi.shape, 255, np.uint8)
            need = cfg.points_per_blob - counts[k]
            c = self.points.generate(roi, mask, need, spacing, 3, cfg, self._rng)
            if len(c):
                found.append(c + np.array([x1, y1], np.float32))
        if not found:
            return
        new = np.concatenate(found)
        excess = len(self._xy) + len(new) - self._capacity
        if excess > 0:
            idle = np.flatnonzero((self._estimator == 0) & (self._track_of < 0) & ~self._moving)
            drop = idle[:excess]  # the oldest idle points
            keep = np.ones(len(self._xy), bool)
            keep[drop] = False
            self._keep(keep)
            self._xy = self._xy[keep]
            new = new[: max(self._capacity - len(self._xy), 0)]
        self._add_points(new)

    def _turned(
        self, window_motion: npt.NDArray[np.float32], moving: npt.NDArray[np.bool_]
    ) -> npt.NDArray[np.bool_]:
        """(N,) bool: the moving points whose window motion points back against the one
        they had when they last moved (a sway slower than the window turns back between
        two of them; a walker's points keep their way). Updates each point's heading."""
        norm = np.sqrt((window_motion * window_motion).sum(axis=1, keepdims=True))
        unit = window_motion / np.maximum(norm, 1e-6)
        turned: npt.NDArray[np.bool_] = moving & ((unit * self._heading).sum(axis=1) < -0.5)
        self._heading[moving] = unit[moving]
        return turned

    def _keep(self, ok: npt.NDArray[np.bool_]) -> None:
        self._window.keep(ok)
        self._heading = self._heading[ok]
        self._ids = self._ids[ok]
        self._estimator = self._estimator[ok]
        self._moving = self._moving[ok]
        self._track_of = self._track_of[ok]
        self._carried = self._carried[ok]

    def _seed(self, gray: npt.NDArray[np.uint8]) -> None:
        self._since_reset = 0
        self._add_points(seed_corners(gray, self._xy, self.config, self._rng, self.points))

    def _add_points(self, new: npt.NDArray[np.float32]) -> None:
        m = int(new.shape[0])
        if m == 0:
            return
        self._xy = np.concatenate([self._xy, new])
        self._window.add(new)
        self._ids = np.concatenate(
            [self._ids, np.arange(self._next_point_id, self._next_point_id + m, dtype=np.int32)]
        )
        self._next_point_id += m
        self._estimator = np.concatenate([self._estimator, np.zeros(m, np.int32)])
        self._moving = np.concatenate([self._moving, np.zeros(m, bool)])
        self._heading = np.concatenate([self._heading, np.zeros((m, 2), np.float32)])
        self._track_of = np.concatenate([self._track_of, np.full(m, -1, np.int32)])
        self._carried = np.concatenate([self._carried, np.zeros(m, bool)])

    def _result(
        self, tracks: tuple[Track, ...], motion: GlobalMotion, flags: tuple[FrameFlag, ...]
    ) -> FrameResult:
        """The frame's result in the input frame's pixels."""
        assert self._shape is not None
        f = self._factor
        xy = self._xy
        if f > 1:
            # Processed pixel centres to input pixel centres (an INTER_AREA reduction by f
            # puts processed pixel i at input pixels f*i .. f*i + f - 1); box edges scale.
            xy = xy * f + (f - 1) / 2.0
            tracks = tuple(
                dataclasses.replace(
                    t,
                    box=boxes.scaled(t.box, f),
                    origin=None if t.origin is None else boxes.scaled(t.origin, f),
                )
                for t in tracks
            )
            motion = _scale_motion(motion, f)
        points = PointSet(
            xy=frozen_array(xy, np.float32),  # type: ignore[arg-type]
            moving=frozen_array(self._moving, np.bool_),  # type: ignore[arg-type]
            estimator=frozen_array(self._estimator, np.int32),  # type: ignore[arg-type]
            track_id=frozen_array(self._track_of, np.int32),  # type: ignore[arg-type]
            ids=frozen_array(self._ids, np.int32),  # type: ignore[arg-type]
        )
        return FrameResult(
            frame_index=self._frame_index,
            width=self._shape[1],
            height=self._shape[0],
            tracks=tracks,
            points=points,
            global_motion=motion,
            flags=flags,
        )
