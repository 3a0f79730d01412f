"""Ground-truth readers (MOTChallenge txt, CAVIAR XML) and video loading.

Conventions (those of the datasets' own documentation):

* MOTChallenge ``gt.txt``: ``frame,id,left,top,width,height,conf,x,y,z``; frames are
  1-based (frame f is the f-th decoded frame); boxes are top-left + size.
* CAVIAR XML: ``<frame number>`` 0-based; ``<box xc yc w h>`` is the centre and full size;
  ``<group>`` boxes span several people and are not targets; each object's
  ``<hypothesis><movement>`` is kept so a "moving only" count can be made.

Both readers return ``{frame_index (0-based): [GtBox, ...]}`` and reject malformed input
with a ``ValueError`` naming the file and the line or element at fault.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
import numpy.typing as npt

from tracker import Box


@dataclass(frozen=True)
class GtBox:
    """One ground-truth box: ``box`` is ``(x1, y1, x2, y2)`` pixels; ``movement`` is the
    CAVIAR movement label (``""`` for MOT); ``ignore`` marks MOT rows with conf 0."""

    track_id: int
    box: Box
    movement: str = ""
    ignore: bool = False


GroundTruth = dict[int, list[GtBox]]


def read_mot(path: str | Path) -> GroundTruth:
    """Read a MOTChallenge ``gt.txt`` (or a tracker output in that format)."""
    path = Path(path)
    out: GroundTruth = {}
    with path.open(encoding="utf-8") as fh:
        for lineno, raw in enumerate(fh, 1):
            line = raw.strip()
            if not line or line.startswith("#"):
                continue
            parts = [p.strip() for p in line.split(",")]
            if len(parts) < 6:
                raise ValueError(
                    f"{path}:{lineno}: expected at least 6 comma-separated fields "
                    f"(frame,id,left,top,width,height), got {len(parts)}: {line!r}"
                )
            try:
                frame_f = float(parts[0])
                tid_f = float(parts[1])
                left, top, bw, bh = (float(p) for p in parts[2:6])
                conf = float(parts[6]) if len(parts) > 6 and parts[6] else 1.0
            except ValueError:
                raise ValueError(f"{path}:{lineno}: non-numeric field in {line!r}") from None
            vals = (frame_f, tid_f, left, top, bw, bh, conf)
            if not all(math.isfinite(v) for v in vals):
                raise ValueError(f"{path}:{lineno}: non-finite value in {line!r}")
            if frame_f != int(frame_f) or frame_f < 1:
                raise ValueError(
                    f"{path}:{lineno}: frame must be an integer >= 1 (1-based), got {parts[0]!r}"
                )
            if tid_f != int(tid_f):
                raise ValueError(f"{path}:{lineno}: id must be an integer, got {parts[1]!r}")
            if bw <= 0 or bh <= 0:
                raise ValueError(f"{path}:{lineno}: width and height must be > 0 in {line!r}")
            out.setdefault(int(frame_f) - 1, []).append(
                GtBox(int(tid_f), (left, top, left + bw, top + bh), ignore=conf == 0)
            )
    return out


def read_caviar(path: str | Path) -> GroundTruth:
    """Read a CAVIAR ground-truth XML file (``<group>`` boxes are skipped)."""
    path = Path(path)
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as exc:
        raise ValueError(f"{path}: not well-formed XML: {exc}") from None
    frames = root.findall("frame") if root.tag == "dataset" else []
    if root.tag != "dataset":
        raise ValueError(f"{path}: expected a <dataset> root element, got <{root.tag}>")
    out: GroundTruth = {}
    for fr in frames:
        num = fr.get("number")
        if num is None or not num.strip().lstrip("-").isdigit() or int(num) < 0:
            raise ValueError(f"{path}: <frame number={num!r}>: expected an integer >= 0")
        idx = int(num)
        boxes = out.setdefault(idx, [])
        objlist = fr.find("objectlist")
        for obj in objlist.findall("object") if objlist is not None else []:
            where = f"{path}: frame {idx}, <object id={obj.get('id')!r}>"
            oid = obj.get("id")
            if oid is None or not oid.strip().lstrip("-").isdigit():
                raise ValueError(f"{where}: expected an integer id")
            b = obj.find("box")
            if b is None:
                raise ValueError(f"{where}: missing <box>")
            try:
                xc, yc, bw, bh = (float(b.get(k, "nan")) for k in ("xc", "yc", "w", "h"))
            except ValueError:
                raise ValueError(
                    f"{where}: <box> attributes xc, yc, w, h must be numbers"
                ) from None
            if not all(math.isfinite(v) for v in (xc, yc, bw, bh)) or bw <= 0 or bh <= 0:
                raise ValueError(f"{where}: <box> needs finite xc, yc and w, h > 0, got {b.attrib}")
            mv = obj.find("hypothesislist/hypothesis/movement")
            movement = (mv.text or "").strip() if mv is not None else ""
            boxes.append(
                GtBox(int(oid), (xc - bw / 2, yc - bh / 2, xc + bw / 2, yc + bh / 2), movement)
            )
    return out


def read_ground_truth(path: str | Path, fmt: str | None = None) -> GroundTruth:
    """Read ``path`` as ``fmt`` (``"mot"`` or ``"caviar"``; guessed from the suffix if None)."""
    path = Path(path)
    if fmt is None:
        fmt = "caviar" if path.suffix.lower() == ".xml" else "mot"
    if fmt == "mot":
        return read_mot(path)
    if fmt == "caviar":
        return read_caviar(path)
    raise ValueError(f"ground-truth format: expected 'mot' or 'caviar', got {fmt!r}")


def scale_ground_truth(gt: GroundTruth, sx: float, sy: float) -> GroundTruth:
    """Ground truth with every box scaled by ``(sx, sy)`` (for resized variants)."""
    return {
        f: [
            GtBox(
                g.track_id,
                (g.box[0] * sx, g.box[1] * sy, g.box[2] * sx, g.box[3] * sy),
                g.movement,
                g.ignore,
            )
            for g in boxes
        ]
        for f, boxes in gt.items()
    }


def iter_video(path: str | Path) -> Iterator[npt.NDArray[np.uint8]]:
    """Decoded BGR frames of a video file, in order."""
    cap = cv2.VideoCapture(str(path))
    if not cap.isOpened():
        raise ValueError(f"{path}: cannot be opened as a video")
    try:
        while True:
            ok, frame = cap.read()
            if not ok:
                break
            yield frame
    finally:
        cap.release()


def load_video(path: str | Path, max_frames: int | None = None) -> list[npt.NDArray[np.uint8]]:
    """All (or the first ``max_frames``) decoded BGR frames of a video, in memory."""
    frames: list[npt.NDArray[np.uint8]] = []
    for f in iter_video(path):
        frames.append(f)
        if max_frames is not None and len(frames) >= max_frames:
            break
    if not frames:
        raise ValueError(f"{path}: no frame could be decoded")
    return frames
