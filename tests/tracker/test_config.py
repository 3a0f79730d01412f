from __future__ import annotations

import dataclasses

import pytest

from tracker import TrackerConfig


def test_defaults_are_the_papers_where_it_gives_them() -> None:
    cfg = TrackerConfig()
    assert 150 <= cfg.max_corners <= 200
    assert cfg.min_distance_px == 10
    assert cfg.corner_reset_frames >= 60
    assert cfg.window_frames == 10


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("max_corners", 0),
        ("max_corners", 2.5),
        ("window_frames", 0),
        ("estimation_frames", -1),
        ("distance_threshold_px", -1.0),
        ("distance_threshold_px", float("nan")),
        ("lk_win_size_px", 14),
        ("corner_quality", 0.0),
        ("forward_backward", 1),
        ("max_corners", True),
        ("corner_block_size", 2),
        ("corner_reset_frames", 0),
        ("min_distance_px", -1.0),
        ("track_width_smoothing", 1.0),
        ("track_size_smoothing", 1.0),
        ("track_velocity_smoothing", 1.0),
    ],
)
def test_invalid_values_raise_with_the_field_and_the_value(field: str, value: object) -> None:
    with pytest.raises(ValueError, match=field) as exc:
        TrackerConfig(**{field: value})
    assert repr(value) in str(exc.value)


def test_frozen_and_replace_validates() -> None:
    cfg = TrackerConfig()
    with pytest.raises(AttributeError):
        cfg.max_corners = 10  # type: ignore[misc]
    assert cfg.replace(max_corners=100).max_corners == 100
    with pytest.raises(ValueError):
        cfg.replace(window_frames=0)
    with pytest.raises(TypeError, match="no_such"):
        cfg.replace(no_such=1)


def test_every_setting_is_validated() -> None:
    # Each field is checked (a range, a set of values or its type): a value of the wrong
    # type names it. So a constant moved into the config cannot slip in unchecked.
    for field in dataclasses.fields(TrackerConfig):
        with pytest.raises(ValueError, match=field.name):
            TrackerConfig(**{field.name: "not a value"})


@pytest.mark.parametrize(
    ("small", "big"),
    [
        ("foreground_spread_min", "foreground_spread_max"),
        ("foreground_gain_min_ratio", "foreground_gain_max_ratio"),
        ("track_plausible_min_height", "track_plausible_max_height"),
        ("scale_ready_spread", "scale_keep_spread"),
    ],
)
def test_bounds_in_order(small: str, big: str) -> None:
    with pytest.raises(ValueError, match=f"{small}: expected at most {big}"):
        v = getattr(TrackerConfig(), small)
        TrackerConfig(**{big: type(v)(v / 2)})
