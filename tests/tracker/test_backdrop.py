"""The random scenes' street backdrop: seeded, with flat surfaces and edges, unlike noise."""

import dataclasses

import cv2
import numpy as np
import numpy.typing as npt

from tracker.backdrop import street_backdrop
from tracker.synth import random_scene


def _flat_share_and_corners(img: npt.NDArray[np.uint8]) -> tuple[float, float]:
    """Share of pixels with a gradient under 5 gray levels a pixel, and OpenCV corners at
    quality 0.01 (10 px apart) per 10,000 pixels, at a 384 px width as the tracker sees."""
    f = max(1, round(img.shape[1] / 384))
    g = cv2.resize(img, (img.shape[1] // f, img.shape[0] // f), interpolation=cv2.INTER_AREA)
    g32 = g.astype(np.float32)
    mag = np.hypot(cv2.Sobel(g32, cv2.CV_32F, 1, 0) / 8, cv2.Sobel(g32, cv2.CV_32F, 0, 1) / 8)
    corners = cv2.goodFeaturesToTrack(g, 100_000, 0.01, 10, blockSize=7)
    n = 0 if corners is None else len(corners)
    return float((mag < 5).mean()), n / (g.size / 1e4)


def test_the_backdrop_is_seeded() -> None:
    a = street_backdrop(240, 320, (0.5, 0.0), 4)
    assert a.shape == (240, 320) and a.dtype == np.uint8
    assert np.array_equal(a, street_backdrop(240, 320, (0.5, 0.0), 4))
    assert not np.array_equal(a, street_backdrop(240, 320, (0.5, 0.0), 5))


def test_random_scenes_stand_on_flat_surfaces_not_noise() -> None:
    """Real backgrounds (the four clips of the data folder, measured in docs/tracker.md)
    have 19-63 % flat pixels and 13-47 corners per 10,000 pixels; blurred white noise 5-7 %
    and 56-60. The street backdrop lies between them and the noise, seed by seed."""
    street, noise = [], []
    for seed in range(8):
        scene = random_scene(seed)
        street.append(_flat_share_and_corners(scene.background()))
        plain = dataclasses.replace(scene, backdrop=None)
        noise.append(_flat_share_and_corners(plain.background()))
    assert all(f < 0.1 and c > 50 for f, c in noise), noise
    assert all(f > 0.3 for f, _ in street), street
    assert float(np.median([c for _, c in street])) < 45, street
