"""The D435i's depth stream aligned with the colour stream: rendered depth, the camera's noise and range."""

import math

import numba
import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import LeafSystem
from pydrake.systems.sensors import ImageDepth32F

from ckm_drake.params import require_positive


class D435iDepth(LeafSystem):
    """Samples the rendered ``depth_image`` every ``period`` seconds (the colour stream's instants, so the two
    are aligned pixel for pixel) and makes it read like a D435i's.

    .. pydrake_system::

        name: D435iDepth
        input_ports:
        - depth_image
        - enabled (optional)
        output_ports:
        - depth_image
        - image_time

    ``depth_image``: metres along the optical axis (ImageDepth32F). Out: 0 where the camera gives no depth
    (closer than ``min_range``, farther than ``max_range``, or nothing there), else Z with a stereo
    camera's noise, sigma(Z) = Z^2 * ``subpixel`` / (``fx`` * ``baseline``) (0.65 mm at 0.5 m for the
    defaults), quantised to ``step`` (the D435i's z16 unit, 1 mm). The noise is drawn from (``seed``,
    frame time), so a run is reproducible. ``enabled``: while connected and 0, no image is taken (none
    rendered): the last one and its time are held.
    """

    def __init__(
        self,
        period: float,
        fx: float,
        *,
        min_range: float = 0.28,
        max_range: float = 3.0,
        baseline: float = 0.050,
        subpixel: float = 0.08,
        step: float = 1e-3,
        seed: int = 0,
    ):
        super().__init__()
        for name, value in (("period", period), ("fx", fx), ("baseline", baseline), ("max_range", max_range)):
            require_positive(name, value, "")
        if not (0 <= min_range < max_range):
            raise ValueError(f"min_range = {min_range}; allowed: 0 <= min_range < max_range = {max_range}")
        if not (subpixel >= 0 and step >= 0):
            raise ValueError(f"subpixel = {subpixel}, step = {step}; allowed: >= 0")
        self._k = subpixel / (fx * baseline)
        self._range = (min_range, max_range)
        self._step, self._seed = step, seed
        self._input = self.DeclareAbstractInputPort("depth_image", AbstractValue.Make(ImageDepth32F()))
        self._enabled = self.DeclareVectorInputPort("enabled", 1)
        self._image = self.DeclareAbstractState(AbstractValue.Make(ImageDepth32F()))
        self._time = self.DeclareDiscreteState([-1.0])
        self.DeclarePeriodicUnrestrictedUpdateEvent(period, 0.0, self._update)
        self.DeclareStateOutputPort("depth_image", self._image)
        self.DeclareStateOutputPort("image_time", self._time)

    def sensor_depth(self, z: np.ndarray, time: float, out: np.ndarray | None = None) -> np.ndarray:
        """What the camera reports for true depths ``z`` [m] at ``time`` (0 = no depth), written into
        ``out`` (float32, z's shape, contiguous: an image's buffer) or a new array; returns it."""
        z = np.asarray(z, np.float32)
        rng = np.random.default_rng([self._seed, int(round(time * 1e6))])
        noise = rng.standard_normal(z.shape, dtype=np.float32)
        out = np.empty(z.shape, np.float32) if out is None else out
        flat = out.reshape(-1)
        if not (out.shape == z.shape and out.dtype == np.float32 and np.shares_memory(flat, out)):
            raise ValueError(f"out: {out.shape} {out.dtype}; allowed: contiguous float32 of shape {z.shape}")
        low, high = self._range
        _reading(z.reshape(-1), noise.reshape(-1), low, high, self._k, self._step, flat)
        return out

    def _update(self, context, state) -> None:
        if self._enabled.HasValue(context) and not self._enabled.Eval(context)[0]:
            return
        rendered = self._input.Eval(context)
        out = ImageDepth32F(rendered.width(), rendered.height())
        self.sensor_depth(rendered.data[:, :, 0], context.get_time(), out=out.mutable_data[:, :, 0])
        state.get_mutable_abstract_state(self._image).set_value(out)
        state.get_mutable_discrete_state(self._time).SetFromVector([context.get_time()])


@numba.njit(cache=True, fastmath=False, nogil=True)
def _reading(z, noise, low, high, k, step, out):
    """out = Z + k Z^2 noise, rounded to ``step`` (none for 0), where ``low`` <= Z <= ``high`` (finite),
    else 0; in single precision, each operation as numpy does it on float32 arrays with Python floats
    (the floats made single first): one pass, where numpy's array operations took six."""
    low, high = np.float32(low), np.float32(high)
    k, step = np.float32(k), np.float32(step)
    for i in range(z.size):
        zi = z[i]
        if math.isfinite(zi) and zi >= low and zi <= high:
            reading = zi + k * zi * zi * noise[i]
            out[i] = np.rint(reading / step) * step if step > 0 else reading
        else:
            out[i] = 0.0
