"""The moving target of the heart-tracking experiment: one heart point after another."""

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem


class HeartReference(LeafSystem):
    """Holds the first point until ``start_time``, then each of the N points for duration / N seconds.

    .. pydrake_system::

        name: HeartReference
        input_ports: []
        output_ports:
        - target
        - target_index
        - desired_feature
        - desired_feature_rate

    ``target``: the current target point [px], held for its time slot (what Table 4's error is measured
    against). ``target_index``: its index (-1 before the start, N after the end). ``desired_feature`` and
    ``desired_feature_rate``: what the servo is asked to follow. With ``mode="points"`` that is the held
    target itself (rate 0). With ``mode="path"`` it is the polyline through the points, passing each
    point at the middle of its slot, and its velocity, for the servo's feed-forward term.
    """

    def __init__(self, points, start_time: float, duration: float, mode: str = "path"):
        super().__init__()
        if not duration > 0:
            raise ValueError(f"duration = {duration}; allowed: > 0 s")
        if mode not in ("points", "path"):
            raise ValueError(f"mode = {mode!r}; allowed: 'points', 'path'")
        self._points = np.asarray(points, float)
        self._start, self._slot, self._mode = start_time, duration / len(self._points), mode
        self.DeclareVectorOutputPort("target", BasicVector(2), self._calc_target)
        self.DeclareVectorOutputPort("target_index", BasicVector(1), self._calc_index)
        self.DeclareVectorOutputPort("desired_feature", BasicVector(2), self._calc_desired)
        self.DeclareVectorOutputPort("desired_feature_rate", BasicVector(2), self._calc_rate)

    def index(self, t: float) -> int:
        if t < self._start:
            return -1
        return min(int(np.floor((t - self._start) / self._slot)), len(self._points))

    def _point(self, k: int) -> np.ndarray:
        return self._points[min(max(k, 0), len(self._points) - 1)]

    def _path(self, t: float):
        """Position and velocity on the polyline; point k is passed at the middle of slot k."""
        x = (t - self._start) / self._slot - 0.5  # x = k at the middle of slot k
        n = len(self._points)
        if self._mode == "points" or x <= 0 or x >= n - 1:
            return self._point(
                self.index(t) if self._mode == "points" else int(np.clip(round(x), 0, n - 1))
            ), 0.0
        k = int(np.floor(x))
        a, b = self._points[k], self._points[k + 1]
        return a + (x - k) * (b - a), (b - a) / self._slot

    def _calc_target(self, context, output) -> None:
        output.SetFromVector(self._point(self.index(context.get_time())))

    def _calc_index(self, context, output) -> None:
        output.SetFromVector([self.index(context.get_time())])

    def _calc_desired(self, context, output) -> None:
        output.SetFromVector(self._path(context.get_time())[0])

    def _calc_rate(self, context, output) -> None:
        rate = self._path(context.get_time())[1]
        output.SetFromVector(np.zeros(2) + rate)
