"""Draws the laser dot where the tip's laser beam meets the screen, so that the camera sees it."""

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.geometry import (
    Cylinder,
    FramePoseVector,
    GeometryFrame,
    GeometryInstance,
    IllustrationProperties,
    PerceptionProperties,
    RenderLabel,
    Rgba,
)
from pydrake.math import RigidTransform
from pydrake.systems.framework import BasicVector, LeafSystem

from ckm_drake.kinematics import ray_plane_intersection

HIDDEN = RigidTransform([0.0, 0.0, -10.0])  # where the dot goes when the beam misses the screen


class LaserSpotProjector(LeafSystem):
    """Intersects the ray along the laser frame's +z with the horizontal screen plane z = screen_height.

    .. pydrake_system::

        name: LaserSpotProjector
        input_ports:
        - body_poses
        output_ports:
        - geometry_pose
        - p_WS

    ``body_poses``: the plant's body poses. ``geometry_pose``: the FramePoseVector of the dot's frame, for
    SceneGraph. ``p_WS``: the dot's position in W [m] (NaN where the beam misses the screen), the ground
    truth for the metrics.
    """

    def __init__(
        self, plant, scene_graph, screen_height: float, laser_frame: str = "laser", radius: float = 0.0015
    ):
        super().__init__()
        frame = plant.GetFrameByName(laser_frame)
        self._body_index = frame.body().index()
        self._X_BL = frame.GetFixedPoseInBodyFrame()
        self._height = screen_height
        self._source_id = scene_graph.RegisterSource("laser_spot")
        self._frame_id = scene_graph.RegisterFrame(self._source_id, GeometryFrame("laser_spot"))
        spot = GeometryInstance(RigidTransform(), Cylinder(radius, 0.0002), "laser_spot")
        red = Rgba(1.0, 0.05, 0.05, 1.0)
        perception = PerceptionProperties()
        perception.AddProperty("phong", "diffuse", red)
        perception.AddProperty("label", "id", RenderLabel(100))
        spot.set_perception_properties(perception)
        illustration = IllustrationProperties()
        illustration.AddProperty("phong", "diffuse", red)
        spot.set_illustration_properties(illustration)
        scene_graph.RegisterGeometry(self._source_id, self._frame_id, spot)
        self._poses = self.DeclareAbstractInputPort("body_poses", AbstractValue.Make([RigidTransform()]))
        self.DeclareAbstractOutputPort(
            "geometry_pose", lambda: AbstractValue.Make(FramePoseVector()), self._calc_pose
        )
        self.DeclareVectorOutputPort("p_WS", BasicVector(3), self._calc_point)

    @property
    def source_id(self):
        return self._source_id

    def spot_position(self, context) -> np.ndarray:
        X_WL = self._poses.Eval(context)[int(self._body_index)] @ self._X_BL
        return ray_plane_intersection(X_WL.translation(), X_WL.rotation().col(2), self._height)

    def _calc_pose(self, context, output) -> None:
        p = self.spot_position(context)
        X = HIDDEN if np.isnan(p[0]) else RigidTransform(p)
        poses = FramePoseVector()
        poses.set_value(self._frame_id, X)
        output.set_value(poses)

    def _calc_point(self, context, output) -> None:
        output.SetFromVector(self.spot_position(context))
