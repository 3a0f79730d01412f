"""Memorized estimator, eq. (4) of Choi, Kang & Kim (Sensors 2022, 22, 2878).

``E = tau`` when the moving-window detector fires (``D = 1``); otherwise ``E`` counts down by
one per frame while it is positive. A point is reported while ``E > 0``, so a target that
stops or walks behind an obstacle keeps its detection for tau frames.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt


def update_estimator(
    estimator: npt.NDArray[np.int32],
    moving: npt.NDArray[np.bool_],
    tau: int | npt.NDArray[np.int32],
) -> npt.NDArray[np.int32]:
    """One step of eq. (4).

    Parameters
    ----------
    estimator : (N,) int32, ``E[t-1]`` in frames.
    moving : (N,) bool, ``D[t]``.
    tau : estimation time in frames, one for all points or (N,) one per point.

    Returns
    -------
    (N,) int32, ``E[t]``.
    """
    out: npt.NDArray[np.int32] = np.where(moving, tau, np.maximum(estimator - 1, 0)).astype(
        np.int32
    )
    return out
