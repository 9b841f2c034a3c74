"""The gripper's rubber pads: a torsional spring and damper between the jaws and the plug they hold."""

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.multibody.math import SpatialForce, SpatialVelocity
from pydrake.multibody.plant import ExternallyAppliedSpatialForce
from pydrake.systems.framework import LeafSystem

from ckm_drake.params import require_nonnegative


class GripPads(LeafSystem):
    """While ``grasp`` is on, the torque -k theta - c omega on the plug about its grasp point H (and its
    reaction on the tip), theta the rotation vector from the jaws' pad frame J to H and omega their
    relative angular velocity; nothing while it is off.

    .. pydrake_system::

        name: GripPads
        input_ports:
        - grasp
        - body_poses
        - body_spatial_velocities
        output_ports:
        - spatial_forces

    The position is held by a ball constraint at H (``diagrams/experiments/plug/scene.py``); the pads only
    turn the plug square, and give way under a moment, as rubber does (a weld would not). A rotation vector
    rather than a roll-pitch-yaw bushing: a free plug can turn any way, and RPY angles lock at 90 degrees.
    ``spatial_forces`` goes to the plant's applied spatial force input (explicit, so ``k`` and ``c`` must
    stay well inside the plant step's stability for the plug's inertia).
    """

    def __init__(self, tip_index, X_BJ: RigidTransform, plug_index, X_PH: RigidTransform,
                 stiffness: float, damping: float):  # fmt: skip
        super().__init__()
        require_nonnegative("pad stiffness", stiffness, "N m/rad")
        require_nonnegative("pad damping", damping, "N m s/rad")
        self._tip, self._X_BJ, self._plug, self._X_PH = tip_index, X_BJ, plug_index, X_PH
        self._k, self._c = stiffness, damping
        self._grasp = self.DeclareVectorInputPort("grasp", 1)
        self._poses = self.DeclareAbstractInputPort("body_poses", AbstractValue.Make([RigidTransform()]))
        self._velocities = self.DeclareAbstractInputPort(
            "body_spatial_velocities", AbstractValue.Make([SpatialVelocity()])
        )
        self.DeclareAbstractOutputPort(
            "spatial_forces", lambda: AbstractValue.Make([ExternallyAppliedSpatialForce()]), self._calc
        )

    def torque(self, context) -> np.ndarray:
        """The pads' torque on the plug, in W [N m]."""
        if self._grasp.Eval(context)[0] < 0.5:
            return np.zeros(3)
        poses, velocities = self._poses.Eval(context), self._velocities.Eval(context)
        R_WJ = (poses[int(self._tip)] @ self._X_BJ).rotation()
        R_WH = (poses[int(self._plug)] @ self._X_PH).rotation()
        angle_axis = (R_WH @ R_WJ.inverse()).ToAngleAxis()
        theta_W = angle_axis.angle() * angle_axis.axis()
        omega_W = velocities[int(self._plug)].rotational() - velocities[int(self._tip)].rotational()
        return -self._k * theta_W - self._c * omega_W

    def _calc(self, context, output) -> None:
        tau = self.torque(context)
        forces = []
        for body, X_BQ, sign in ((self._plug, self._X_PH, 1.0), (self._tip, self._X_BJ, -1.0)):
            force = ExternallyAppliedSpatialForce()
            force.body_index = body
            force.p_BoBq_B = X_BQ.translation()
            force.F_Bq_W = SpatialForce(sign * tau, np.zeros(3))
            forces.append(force)
        output.set_value(forces)
