"""Known answers of the sigma-delta background model (tracker/foreground.py)."""

from __future__ import annotations

import numpy as np

from tracker.foreground import Foreground, SigmaDelta

H, W = 120, 160


def _texture(seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return np.clip(rng.normal(120, 30, (H, W)), 0, 255).astype(np.uint8)


def _with_square(bg: np.ndarray, x: int, value: int = 230) -> np.ndarray:
    f = bg.copy()
    f[40:80, x : x + 20] = value
    return f


def test_noisy_static_scene_settles_to_an_empty_mask() -> None:
    bg = _texture().astype(np.int16)
    rng = np.random.default_rng(1)
    model = SigmaDelta(bg.astype(np.uint8))
    for _ in range(60):
        frame = np.clip(bg + rng.normal(0, 6, bg.shape), 0, 255).astype(np.uint8)
        mask = model.apply(frame)
    assert np.count_nonzero(mask) < 0.002 * mask.size


def test_bright_object_is_foreground_and_leaves_no_trail() -> None:
    bg = _texture()
    model = SigmaDelta(bg)
    for _ in range(20):
        model.apply(bg)
    for x in range(10, 130, 4):  # 4 px a frame, 20 px wide: each pixel covered 5 frames
        mask = model.apply(_with_square(bg, x))
        assert np.count_nonzero(mask[40:80, x : x + 20]) > 0.9 * 40 * 20
    mask = model.apply(bg)
    assert np.count_nonzero(mask) == 0  # the background did not learn the passing object
    assert np.array_equal(model.mean, bg)


def test_object_darker_than_the_background_but_above_half_of_it_is_dropped() -> None:
    bg = np.full((H, W), 200, np.uint8)
    model = SigmaDelta(bg)
    for _ in range(20):
        model.apply(bg)
    shadow = model.apply(_with_square(bg, 50, value=130))  # 130 >= 200 / 2: a shadow
    dark = model.apply(_with_square(bg, 50, value=60))  # below half: an object
    assert np.count_nonzero(shadow) == 0
    assert np.count_nonzero(dark[40:80, 50:70]) == 40 * 20


def test_isolated_pixels_are_dropped() -> None:
    bg = np.full((H, W), 100, np.uint8)
    model = SigmaDelta(bg)
    for _ in range(20):
        model.apply(bg)
    frame = bg.copy()
    frame[10, 10] = 255  # one pixel alone
    frame[30:32, 50] = 255  # two above each other
    mask = model.apply(frame)
    assert mask[10, 10] == 0
    assert mask[30, 50] == 255 and mask[31, 50] == 255


def test_stopped_object_is_absorbed_and_its_background_returns_at_once() -> None:
    bg = _texture()
    model = SigmaDelta(bg, mature=True)  # absorption after 0.2 x 500 = 100 still frames
    parked = _with_square(bg, 60)
    counts = [np.count_nonzero(model.apply(parked)[40:80, 60:80]) for _ in range(110)]
    # Still foreground after 50 frames (the spread grows where the image differs, so the
    # pixels closest to the object's value fade first).
    assert counts[50] > 0.8 * 40 * 20
    assert counts[-1] == 0  # absorbed by 110
    first_empty = counts.index(0)
    assert 95 <= first_empty <= 105
    # It leaves: the background it covered is remembered and comes back as soon as it is
    # seen still (the second frame), instead of a ghost for another 100 frames.
    model.apply(bg)
    assert all(np.count_nonzero(model.apply(bg)) == 0 for _ in range(5))


def test_slow_lighting_drift_is_followed() -> None:
    bg = _texture().astype(np.float32)
    model = SigmaDelta(bg.astype(np.uint8), mature=True)
    worst = 0
    for t in range(300):  # +0.2 gray levels a frame: +60 in all
        frame = np.clip(bg + 0.2 * t, 0, 255).astype(np.uint8)
        worst = max(worst, np.count_nonzero(model.apply(frame)))
    assert worst < 0.01 * H * W


def test_vertical_closing_on_the_foreground_part_equals_the_whole_frame_closing() -> None:
    # Sparse random blobs placed anywhere, touching the top and bottom borders included:
    # the cropped closing, put back in place, is the closing of the whole mask.
    import cv2

    from tracker.foreground import _close_vertically

    rng = np.random.default_rng(3)
    for trial in range(200):
        mask = np.zeros((H, W), np.uint8)
        for _ in range(int(rng.integers(1, 5))):
            y, x = int(rng.integers(0, H)), int(rng.integers(0, W))
            mask[y : y + int(rng.integers(1, 30)), x : x + int(rng.integers(1, 8))] = 255
            mask[rng.random((H, W)) < 0.002] = 255
        k = int(rng.choice([3, 5, 11, 21]))
        want = cv2.morphologyEx(mask, cv2.MORPH_CLOSE, np.ones((k, 1), np.uint8))
        part, (x0, y0) = _close_vertically(mask, cv2.boundingRect(mask), k)
        got = np.zeros_like(mask)
        got[y0 : y0 + part.shape[0], x0 : x0 + part.shape[1]] = part
        assert np.array_equal(got, want), f"trial {trial}, k {k}"


def _flickered(bg: np.ndarray, t: int) -> np.ndarray:
    """``bg`` lit by a light whose gain swings 6 % either way (a failing tube)."""
    gain = 1.0 + 0.06 * np.sin(2 * np.pi * t / 8)
    return np.clip(bg.astype(np.float32) * gain, 0, 255).astype(np.uint8)


def _flicker_masks(gain_compensation: bool) -> tuple[float, float]:
    """The largest share of an empty flickering frame that comes out foreground, and the
    share of a square (an object passing under the same light) that does."""
    bg = np.clip(_texture().astype(np.float32) + 60, 0, 255).astype(np.uint8)  # a bright scene
    fg = Foreground(W, gain_compensation=gain_compensation)
    for _ in range(30):  # a steady light first: the model's spread settles
        fg.update(bg, None)
    empty = 0.0
    for t in range(1, 12):  # then it flickers
        fg.update(_flickered(bg, t), None)
        empty = max(empty, sum(b.area for b in fg.blobs) / (H * W))
    fg.update(_flickered(_with_square(bg, 60, value=20), 2), None)
    square = sum(b.area for b in fg.blobs if b.box[0] >= 55 and b.box[2] <= 85) / (40 * 20)
    return empty, square


def test_a_flickering_light_is_divided_out_and_objects_under_it_stay_foreground() -> None:
    empty, square = _flicker_masks(gain_compensation=True)
    assert empty < 0.01
    assert square > 0.9
    # Without the compensation the same light turns much of the frame into foreground.
    assert _flicker_masks(gain_compensation=False)[0] > 0.1
