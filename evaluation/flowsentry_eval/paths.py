"""The one place that resolves the dataset folder.

``FLOWSENTRY_DATA`` if set, else ``../shared/data`` relative to the current directory (a
checkout's root, where every command of the README runs): a setting, never a guess from
where this file is installed. Only command-line entry points and tests call this; the
library itself never reads the environment.
"""

from __future__ import annotations

import os
from pathlib import Path

ENV_VAR = "FLOWSENTRY_DATA"
PETS_DIR = Path("PETS2009") / "S2L1_View001"
MOT17_09_DIR = Path("MOT17") / "MOT17-09"


def data_dir() -> Path:
    """The dataset folder (it may not exist; callers decide what that means)."""
    value = os.environ.get(ENV_VAR)
    if value:
        return Path(value).expanduser().resolve()
    return (Path.cwd() / ".." / "shared" / "data").resolve()


def pets_paths(root: Path | None = None) -> tuple[Path, Path]:
    """``(video, gt.txt)`` of PETS 2009 S2.L1 view 1 under ``root`` (default: data_dir())."""
    base = (root or data_dir()) / PETS_DIR
    return base / "vtest.avi", base / "gt.txt"


VIDEO_SUFFIXES = (".mpg", ".mpeg", ".avi", ".mp4", ".mkv", ".mov")
# The paper's numbers for the CAVIAR clips (Choi, Kang & Kim 2022, Table 1: videos 1-3).
CAVIAR_VIDEO_NUMBER = {"Browse_WhileWaiting1": 1, "Browse1": 2, "Walk1": 3}


def caviar_clips(root: Path | None = None) -> list[tuple[str, Path, Path]]:
    """``(name, video, gt.xml)`` of every ``CAVIAR/<name>/`` folder under ``root`` that holds
    both a video (one of :data:`VIDEO_SUFFIXES`) and a ground-truth XML file, by name."""
    base = (root or data_dir()) / "CAVIAR"
    out = []
    for d in sorted(base.iterdir()) if base.is_dir() else []:
        if not d.is_dir():
            continue
        videos = sorted(f for f in d.iterdir() if f.suffix.lower() in VIDEO_SUFFIXES)
        xmls = sorted(d.glob("*.xml"))
        if videos and xmls:
            out.append((d.name, videos[0], xmls[0]))
    return out
