"""The receptacle's grip on a plug's blades: how much axial friction the contacts give at this instant."""

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.multibody.math import SpatialVelocity
from pydrake.systems.framework import LeafSystem

from ckm_drake.params import require_nonnegative


class PlugRetention(LeafSystem):
    """The damping c [N s/m] that makes the axial force c * v equal the receptacle's hold F_ret at the
    plug's axial speed v (regularised below ``v_smooth``): zero until the blade tips reach the contacts,
    ``contact_depth`` behind the face (the face's own thickness: a blade on the face or in its opening is
    not held), then scaled up over the next ``ramp``.

    .. pydrake_system::

        name: PlugRetention
        input_ports:
        - body_poses
        - body_spatial_velocities
        output_ports:
        - damping
        - insertion_depth

    A friction force applied as an explicit force chatters at the plant's step (3 N on a 35 g plug changes
    its speed by 0.17 m/s in 2 ms); as the damping of a compliant distance constraint along the socket's
    axis (``diagrams/experiments/plug/scene.py``) the solver treats it implicitly, and updated every
    control period from the speed it is Coulomb friction: F_ret against withdrawal and insertion alike.
    ``insertion_depth``: how far the blades are in [m] (0 out or more than 5 mm off the socket's axis, the
    blade length fully in).
    """

    def __init__(self, plug_body_index, X_WR: RigidTransform, blade_length: float, force: float,
                 contact_depth: float = 0.0, ramp: float = 2e-3, v_smooth: float = 2e-4):  # fmt: skip
        super().__init__()
        require_nonnegative("retention force", force, "N")
        if not 0 <= contact_depth < blade_length:
            raise ValueError(f"contact depth = {contact_depth}; allowed: 0 to {blade_length} m (the blade)")
        self._contact = contact_depth
        self._plug, self._X_RW, self._axis_W = plug_body_index, X_WR.inverse(), X_WR.rotation().col(2)
        self._length, self._force, self._ramp, self._v = blade_length, force, ramp, v_smooth
        self._reach = 5e-3  # the blades are in their slots only this near the socket's axis [m]
        self._poses = self.DeclareAbstractInputPort("body_poses", AbstractValue.Make([RigidTransform()]))
        self._velocities = self.DeclareAbstractInputPort(
            "body_spatial_velocities", AbstractValue.Make([SpatialVelocity()])
        )
        self.DeclareVectorOutputPort("damping", 1, self._calc_damping)
        self.DeclareVectorOutputPort("insertion_depth", 1, self._calc_depth)

    def depth(self, context) -> float:
        X_WP = self._poses.Eval(context)[int(self._plug)]
        x, y, z = (self._X_RW @ X_WP).translation()
        if np.hypot(x, y) > self._reach:
            return 0.0  # beside the slots (a dropped plug on the floor is not in them, however low)
        return float(np.clip(self._length - z, 0.0, self._length))

    def hold(self, depth: float) -> float:
        """The axial friction force at this engagement [N]."""
        engaged = depth - self._contact
        return self._force * min(1.0, engaged / self._ramp) if depth > 0 and engaged > 0 else 0.0

    def _calc_depth(self, context, output) -> None:
        output.SetFromVector([self.depth(context)])

    def _calc_damping(self, context, output) -> None:
        v = self._velocities.Eval(context)[int(self._plug)].translational() @ self._axis_W
        output.SetFromVector([self.hold(self.depth(context)) / max(abs(v), self._v)])
