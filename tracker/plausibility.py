"""What a box can be: the object layer's tests of shape and size against the person scale.

Each test reads the tracker's settings and what :class:`tracker.scale.PersonScale` has
learnt so far, and nothing of the tracks' memory: whether a detection is compact and large
enough to be an object on its own, whether a box is one object, whether two stacked boxes
are one upright object, and whether a box is plausible for a person at its row. Where the
scale does not know a row yet, each test says what it can without it.
"""

from __future__ import annotations

from . import boxes
from .config import TrackerConfig
from .detections import Detection
from .matching import others_reach
from .scale import PersonScale
from .types import Box


class Plausibility:
    """The shape and size tests of :class:`tracker.objects.ObjectTracker`.

    Parameters
    ----------
    config : the tracker's settings; read here: ``object_max_elongation``,
        ``track_person_area``, the ``track_duplicate_*`` and ``track_plausible_*`` settings.
    scale : the person scale, shared with the object layer (it learns as the tracks go).
    """

    def __init__(self, config: TrackerConfig, scale: PersonScale) -> None:
        self.cfg = config
        self.scale = scale

    def compact(self, b: Box) -> bool:
        """Whether ``b`` is no more elongated than an object seen whole can be
        (``object_max_elongation``; 0: any shape)."""
        k = self.cfg.object_max_elongation
        if k <= 0:
            return True  # the default: nothing computed per detection
        w, h = max(boxes.width(b), 1.0), max(boxes.height(b), 1.0)
        return h <= k * w and w <= k * h

    def person_sized(self, d: Detection) -> bool:
        """Whether ``d`` is large enough to be a person where the scale knows its row (a
        fraction of a person's area there); True where it does not."""
        if not self.scale.knows(d.box[3]):
            return True
        w, h = self.scale.size_at(d.box[3])
        return d.area >= self.cfg.track_person_area * w * h

    def alone(self, ti: int, box: Box, pred: list[Box]) -> bool:
        """Whether ``box``, track ``ti``'s, is one object: where the person scale knows its
        row, whether it fits one person; elsewhere, whether no other track's prediction
        (``pred``) reaches into it."""
        if self.scale.knows(box[3]):
            return self.scale.holds_one(box)
        return not others_reach(ti, box, pred)

    def stacked_as_one(self, a: Box, b: Box) -> bool:
        """Whether boxes ``a`` and ``b`` are stacked into one upright object: sharing
        columns, the union taller than wide and, where the person scale knows the row, no
        larger than one person (without it: overlapping or nearly touching)."""
        if boxes.x_overlap(a, b) < self.cfg.track_duplicate_x_overlap:
            return False
        u = boxes.union(a, b)
        if boxes.height(u) < self.cfg.track_duplicate_aspect * boxes.width(u):
            return False
        if self.scale.knows(u[3]):
            return self.scale.holds_one(u)
        gap = max(a[1], b[1]) - min(a[3], b[3])
        return gap <= self.cfg.track_duplicate_gap * min(boxes.height(a), boxes.height(b))

    def plausible(self, b: Box, wh: tuple[int, int]) -> bool:
        """Whether ``b`` can be a person where the person scale knows its row: its height
        within bounds of a person's there (unless the top or bottom edge of the frame cuts
        it) and its width no more than a few people's (unless a side edge cuts it)."""
        if not self.scale.knows(b[3]):
            return True
        pw, ph = self.scale.size_at(b[3])
        if (
            not boxes.cut_rows(b, wh)
            and not self.cfg.track_plausible_min_height * ph
            <= boxes.height(b)
            <= self.cfg.track_plausible_max_height * ph
        ):
            return False
        return boxes.cut_columns(b, wh) or boxes.width(b) <= self.cfg.track_plausible_max_width * pw
