"""Arc parameters to nine cable lengths to nine slider set-points (paper eq. 6-10)."""

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from ckm_drake.cables import robot_cable_lengths, slider_setpoints
from ckm_drake.kinematics import Coordinates, to_local
from ckm_drake.params import RobotParams, SliderParams, require_positive


class CableMapper(LeafSystem):
    """Maps arc parameters to slider set-points with home offsets, travel limits and rate limits.

    .. pydrake_system::

        name: CableMapper
        input_ports:
        - arc_parameters
        output_ports:
        - slider_setpoints
        - cable_lengths
        - clamped

    ``arc_parameters``: the paper's 9 (phi [rad], kappa [1/m], l [m] per module). ``slider_setpoints``
    [m]: home + (l0 - l_C), positive pulls the cable in; clamped to the robot's slider range (home +/-
    travel, ``RobotParams.sliders``) and to ``max_rate`` [m/s] per update. ``cable_lengths`` [m]: the
    ideal cable lengths of the input.
    ``clamped`` (9): 1 where the travel or rate limit changed the set-point in the last update.
    """

    def __init__(
        self,
        robot: RobotParams,
        *,
        period: float = 0.01,
        max_rate: float = 0.05,
    ):
        super().__init__()
        for name, value in (("period", period), ("max_rate", max_rate)):
            require_positive(name, value)
        self._robot = robot
        self._sliders: SliderParams = robot.sliders
        self._max_step = max_rate * period
        self._home = robot.sliders.home
        self._arc = self.DeclareVectorInputPort("arc_parameters", 3 * robot.num_modules)
        self._setpoints = self.DeclareDiscreteState(self._home.copy())
        self._clamped = self.DeclareDiscreteState(3 * robot.num_modules)
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._update)
        self.DeclareStateOutputPort("slider_setpoints", self._setpoints)
        self.DeclareVectorOutputPort("cable_lengths", BasicVector(3 * robot.num_modules), self._calc_lengths)
        self.DeclareStateOutputPort("clamped", self._clamped)

    def ideal_setpoints(self, arc_parameters) -> np.ndarray:
        return slider_setpoints(self._robot, to_local(self._robot, arc_parameters, Coordinates.ARC))

    def _update(self, context, state) -> None:
        target = self.ideal_setpoints(self._arc.Eval(context))
        previous = context.get_discrete_state(self._setpoints).get_value()
        limited = self._sliders.step_towards(previous, target, self._max_step)
        state.get_mutable_vector(self._setpoints).SetFromVector(limited)
        state.get_mutable_vector(self._clamped).SetFromVector(
            (np.abs(limited - target) > 1e-12).astype(float)
        )

    def _calc_lengths(self, context, output) -> None:
        arc = self._arc.Eval(context)
        output.SetFromVector(robot_cable_lengths(self._robot, to_local(self._robot, arc, Coordinates.ARC)))
