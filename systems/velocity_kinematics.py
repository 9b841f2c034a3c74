"""Resolved-rate velocity kinematics: a tool velocity to integrated arc parameters (paper eq. 14-24)."""

import dataclasses

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from ckm_drake.kinematics import Coordinates, bending_to_arc_config, num_coordinates
from ckm_drake.params import RobotParams, require_positive
from ckm_drake.resolved_rates import ResolvedRateConfig, ResolvedRates, Task


class VelocityKinematics(LeafSystem):
    """Integrates q += dt q_dot with q_dot from the weighted, damped pseudoinverse inside the limits.

    .. pydrake_system::

        name: VelocityKinematics
        input_ports:
        - task_velocity
        output_ports:
        - configuration
        - arc_parameters
        - configuration_rates
        - saturated

    ``task_velocity``: the task's desired rates: the tool's velocity in W, [vx, vy, vz] (task "position"),
    [v; theta_t rates] (task "paper", eq. 22) or [v; omega] (task "geometric") [m/s, rad/s], or the laser
    dot's [x, y] velocity on its plane (task "laser_dot") [m/s]; or the rows of it that ``config.rows``
    selects. ``configuration``: the
    integrated coordinates (6 bending coordinates [1/m] with fixed lengths, or the paper's 9 arc
    parameters). ``arc_parameters``: the paper's 9 in either case. ``configuration_rates``: the last
    q_dot. ``saturated``: 1 when the last step was held on or scaled to the limits.

    The secondary task eps = -posture_gain (q - q_rest) keeps the redundant dof near ``q_rest``.
    """

    def __init__(
        self,
        robot: RobotParams,
        q0,
        *,
        coords: Coordinates = Coordinates.BENDING,
        task: Task = Task.POSITION,
        period: float = 0.01,
        X_TE=None,
        config: ResolvedRateConfig | None = None,
        posture_gain: float = 0.0,
        q_rest=None,
    ):
        super().__init__()
        require_positive("period", period, "s")
        config = ResolvedRateConfig(task=task) if config is None else dataclasses.replace(config, task=task)
        self._rr = ResolvedRates(robot, coords, config, X_TE)
        n = num_coordinates(robot, coords)
        q0 = np.asarray(q0, float)
        self._rr.limits.validate(q0)
        self._robot, self._coords, self._dt = robot, coords, period
        self._posture_gain = posture_gain
        self._q_rest = q0.copy() if q_rest is None else np.asarray(q_rest, float)
        self._V = self.DeclareVectorInputPort("task_velocity", self._rr.num_rows)
        self._q = self.DeclareDiscreteState(q0)
        self._q_dot = self.DeclareDiscreteState(n)
        self._saturated = self.DeclareDiscreteState(1)
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._update)
        self.DeclareStateOutputPort("configuration", self._q)
        self.DeclareVectorOutputPort(
            "arc_parameters",
            BasicVector(3 * robot.num_modules),
            self._calc_arc,
            prerequisites_of_calc={self.discrete_state_ticket(self._q)},
        )
        self.DeclareStateOutputPort("configuration_rates", self._q_dot)
        self.DeclareStateOutputPort("saturated", self._saturated)

    @property
    def limits(self):
        """The robot's limits (``ckm_drake.limits.Limits``) the steps keep to."""
        return self._rr.limits

    def _update(self, context, state) -> None:
        q = context.get_discrete_state(self._q).get_value()
        secondary = None
        if self._posture_gain:
            secondary = -self._posture_gain * (q - self._q_rest)
        step = self._rr.step(q, self._V.Eval(context), self._dt, secondary)
        state.get_mutable_vector(self._q).SetFromVector(step.q_next)
        state.get_mutable_vector(self._q_dot).SetFromVector((step.q_next - q) / self._dt)
        state.get_mutable_vector(self._saturated).SetFromVector([1.0 if step.saturated else 0.0])

    def _calc_arc(self, context, output) -> None:
        q = context.get_discrete_state(self._q).get_value()
        output.SetFromVector(q if self._coords is Coordinates.ARC else bending_to_arc_config(self._robot, q))
