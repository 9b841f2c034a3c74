"""The heart-shaped reference of the eye-to-hand experiment (paper eq. 35) and the Table 4 metrics.

Eq. 35 as the reading notes restore it, in image pixels with y pointing down, x in [-80, 80]:
    y_top(x) = 60 - sqrt(1600 - (|x| - 40)^2),   y_bottom(x) = 60 - 20 (acos(1 - |x| / 40) - pi).
Sampling x with steps of 8, 4, 2 and 1 px on both curves gives 2 (160 / step + 1) points: 42, 82, 162 and
322, Table 4's point counts. The points are ordered around the contour: the top curve left to right,
then the bottom curve right to left.
"""

import numpy as np

POINT_COUNTS = {42: 8, 82: 4, 162: 2, 322: 1}
"""Table 4's point counts and the x step [px] that gives each."""

PAPER_TABLE4 = {
    # averages over 5 runs: max |e| x, y; min |e| x, y; mean |e| x, y; RMSE [px]
    42: {
        "max_x": 15.72,
        "max_y": 31.21,
        "min_x": 0.08,
        "min_y": 0.22,
        "mean_x": 3.80,
        "mean_y": 5.26,
        "rmse": 7.74,
    },
    82: {
        "max_x": 39.50,
        "max_y": 19.68,
        "min_x": 0.03,
        "min_y": 0.17,
        "mean_x": 2.71,
        "mean_y": 4.04,
        "rmse": 6.08,
    },
    162: {
        "max_x": 35.10,
        "max_y": 14.23,
        "min_x": 0.01,
        "min_y": 0.03,
        "mean_x": 1.82,
        "mean_y": 3.07,
        "rmse": 4.30,
    },
    322: {
        "max_x": 6.03,
        "max_y": 11.07,
        "min_x": 0.01,
        "min_y": 0.02,
        "mean_x": 1.77,
        "mean_y": 3.05,
        "rmse": 4.03,
    },
}


def heart_points(num_points: int) -> np.ndarray:
    """The (N, 2) heart points [px] of eq. 35, relative to the heart's own origin (y down)."""
    if num_points not in POINT_COUNTS:
        raise ValueError(f"num_points = {num_points}; allowed: {sorted(POINT_COUNTS)} (Table 4)")
    step = POINT_COUNTS[num_points]
    x = np.arange(-80, 80 + step, step, dtype=float)
    ax = np.abs(x)
    top = 60.0 - np.sqrt(np.maximum(1600.0 - (ax - 40.0) ** 2, 0.0))
    bottom = 60.0 - 20.0 * (np.arccos(np.clip(1.0 - ax / 40.0, -1.0, 1.0)) - np.pi)
    pts = np.concatenate([np.stack([x, top], 1), np.stack([x[::-1], bottom[::-1]], 1)])
    assert len(pts) == num_points
    return pts


def centred_heart(num_points: int, centre) -> np.ndarray:
    """Heart points [px] moved so that the centre of their bounding box is at ``centre``."""
    pts = heart_points(num_points)
    mid = 0.5 * (pts.min(0) + pts.max(0))
    return pts - mid + np.asarray(centre, float)


def tracking_metrics(errors) -> dict:
    """Table 4's figures of per-frame errors (K, 2) = dot - target [px]: max, min and mean |e| in x and y,
    and RMSE = sqrt(mean(e_x^2 + e_y^2))."""
    e = np.asarray(errors, float).reshape(-1, 2)
    if len(e) == 0:
        raise ValueError("no frames with a detected dot: nothing to measure")
    a = np.abs(e)
    return {
        "max_x": float(a[:, 0].max()),
        "max_y": float(a[:, 1].max()),
        "min_x": float(a[:, 0].min()),
        "min_y": float(a[:, 1].min()),
        "mean_x": float(a[:, 0].mean()),
        "mean_y": float(a[:, 1].mean()),
        "rmse": float(np.sqrt(np.mean(np.sum(e**2, 1)))),
        "frames": int(len(e)),
    }
