"""Eye-to-hand: the pixel error of a feature to a tip velocity through the map of eq. 31."""

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import LeafSystem

from ckm_drake.params import require_positive
from ckm_drake.servo import FeatureMeasurement, Gain, ImageToRobotMap


class EyeToHandServo(LeafSystem):
    """Drives one image point (the laser dot) to a moving target with a fixed camera.

    The desired image velocity ds/dt = -lambda (s - s*) + ds*/dt is carried to the robot by the calibrated
    planar map of eq. 31 (its linear part R): v_xy = R ds/dt. Updated at a fixed rate and held.

    .. pydrake_system::

        name: EyeToHandServo
        input_ports:
        - features
        - desired_feature
        - desired_feature_rate (optional)
        output_ports:
        - task_velocity
        - tracking
        - pixel_error

    ``task_velocity``: the rates of the velocity kinematics' task, [vx, vy] followed by zeros up to
    ``task_size`` [m/s]: the tool's velocity in W (vz = 0 and the tangent-angle rates 0: the map is planar
    and the laser keeps its direction), or with ``task_size`` 2 the laser dot's velocity on the screen.
    ``offset`` [s] delays the periodic update within the period (after the detector's).
    ``tracking``: 1 for a fresh, valid measurement, else 0 with a zero velocity. ``pixel_error``: s - s* [px]
    of the last valid measurement.
    """

    def __init__(
        self,
        image_map: ImageToRobotMap,
        gain: Gain,
        period: float = 1 / 30,
        max_age: float = 0.2,
        max_speed: float = 0.2,
        task_size: int = 3,
        offset: float = 0.0,
    ):
        super().__init__()
        require_positive("period", period, "s")
        self._map = image_map
        self._gain = gain
        self._max_age = max_age
        self._max_speed = max_speed
        self._features = self.DeclareAbstractInputPort("features", AbstractValue.Make(FeatureMeasurement()))
        self._desired = self.DeclareVectorInputPort("desired_feature", 2)
        self._desired_rate = self.DeclareVectorInputPort("desired_feature_rate", 2)
        if task_size < 2:
            raise ValueError(f"task_size = {task_size}; allowed: >= 2 (vx, vy first)")
        self._task_size = task_size
        self._velocity = self.DeclareDiscreteState(task_size)
        self._tracking = self.DeclareDiscreteState(1)
        self._error = self.DeclareDiscreteState(2)
        self.DeclarePeriodicDiscreteUpdateEvent(period, offset, self._update)
        self.DeclareStateOutputPort("task_velocity", self._velocity)
        self.DeclareStateOutputPort("tracking", self._tracking)
        self.DeclareStateOutputPort("pixel_error", self._error)

    def _update(self, context, state) -> None:
        m: FeatureMeasurement = self._features.Eval(context)
        fresh = m.valid and len(m.pixels) >= 1 and context.get_time() - m.time <= self._max_age
        v = np.zeros(self._task_size)
        if fresh:
            e = np.asarray(m.pixels, float)[0] - self._desired.Eval(context)
            rate = -self._gain(float(np.max(np.abs(e)))) * e
            if self._desired_rate.HasValue(context):
                rate = rate + self._desired_rate.Eval(context)
            v[:2] = self._map.velocity(rate)
            speed = np.linalg.norm(v)
            if speed > self._max_speed:
                v *= self._max_speed / speed
            state.get_mutable_vector(self._error).SetFromVector(e)
        state.get_mutable_vector(self._velocity).SetFromVector(v)
        state.get_mutable_vector(self._tracking).SetFromVector([1.0 if fresh else 0.0])
