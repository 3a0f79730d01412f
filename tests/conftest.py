"""Shared fixtures: the dataset folder (real footage) and its policy.

Tests that need real footage use ``pets``, ``mot17_09`` or ``data_root``. They skip, with the
reason, only where the folder is absent; with ``FLOWSENTRY_REQUIRE_DATA=1`` (set by CI) they
fail instead.
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest
from flowsentry_eval.paths import ENV_VAR, MOT17_09_DIR, data_dir, pets_paths


def _need(path: Path, what: str) -> Path:
    if path.exists():
        return path
    msg = f"{what} not found at {path} (set {ENV_VAR} to the dataset folder)"
    if os.environ.get("FLOWSENTRY_REQUIRE_DATA") == "1":
        pytest.fail(msg)
    pytest.skip(msg)


@pytest.fixture(scope="session")
def data_root() -> Path:
    return _need(data_dir(), "dataset folder")


@pytest.fixture(scope="session")
def pets(data_root: Path) -> tuple[Path, Path]:
    video, gt = pets_paths(data_root)
    _need(video, "PETS09 video")
    _need(gt, "PETS09 ground truth")
    return video, gt


@pytest.fixture(scope="session")
def mot17_09(data_root: Path) -> tuple[Path, Path, Path]:
    """``(video, gt.txt, gt_vis025.txt)`` of MOT17-09."""
    base = data_root / MOT17_09_DIR
    video = _need(base / "MOT17-09.mp4", "MOT17-09 video")
    return video, _need(base / "gt.txt", "MOT17-09 gt"), _need(base / "gt_vis025.txt", "gt")


@pytest.fixture(scope="session")
def cdnet_highway(data_root: Path) -> Path:
    """The CDnet 2014 ``highway`` excerpt's folder (input/, groundtruth/)."""
    return _need(data_root / "CDnet2014" / "highway", "CDnet highway")
