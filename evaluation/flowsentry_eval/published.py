"""The figures the paper publishes (Choi, Kang & Kim, "Moving Object Tracking Based on
Sparse Optical Flow with Moving Window and Target Estimator", Sensors 2022, 22, 2878),
which the report sets beside ours: defined once, read by :mod:`.paper` and :mod:`.report`.
"""

from __future__ import annotations

# The paper's figures (Choi, Kang & Kim 2022, Tables 1-3), for the PETS clip ("video 4").
PAPER = {
    ("table1", "proposed"): {"tp": 4028, "fp": 609, "fn": 622, "p": 0.88, "r": 0.86, "f": 0.87},
    ("table1", "lk"): {"tp": 3736, "fp": 476, "fn": 914, "p": 0.89, "r": 0.80, "f": 0.84},
    ("table1", "farneback"): {"tp": 3442, "fp": 417, "fn": 1208, "p": 0.89, "r": 0.74, "f": 0.81},
    ("table2", "proposed"): {"tp": 4117, "fp": 440, "fn": 533, "p": 0.90, "r": 0.89, "f": 0.89},
    ("table2", "hog"): {"tp": 2886, "fp": 63, "fn": 1764, "p": 0.98, "r": 0.62, "f": 0.76},
    ("table2", "haar"): {"tp": 2912, "fp": 341, "fn": 1738, "p": 0.90, "r": 0.63, "f": 0.74},
}
PAPER_NOISE = {
    "proposed": {"blur": 0.87, "poisson": 0.87, "gaussian": 0.82, "saltpepper": 0.77},
    "lk": {"blur": 0.71, "poisson": 0.66, "gaussian": 0.62, "saltpepper": 0.50},
    "farneback": {"blur": 0.81, "poisson": 0.77, "gaussian": 0.69, "saltpepper": 0.68},
}
# CAVIAR, Table 1 at 384x288 (the paper): F by the paper's video number (1-3).
PAPER_CAVIAR = {
    "proposed": {1: 0.77, 2: 0.80, 3: 0.74},
    "lk": {1: 0.33, 2: 0.60, 3: 0.44},
    "farneback": {1: 0.75, 2: 0.79, 3: 0.74},
}
