"""The heart experiment's scene: a white screen above the robot and the laser dot on it."""

import numpy as np
from pydrake.geometry import (
    Box,
    GeometryInstance,
    IllustrationProperties,
    PerceptionProperties,
    RenderLabel,
    Rgba,
    Role,
)
from pydrake.math import RigidTransform
from pydrake.systems.framework import DiagramBuilder

from ckm_drake.plant import CkmPlant
from systems.laser_spot_projector import LaserSpotProjector
from systems.sim_camera import SimCameraConfig

SCREEN_SIZE = 0.6
"""Side of the square screen [m], centred over the robot's base."""


def screen_hides_below(camera: SimCameraConfig, height: float) -> bool:
    """Whether every ray of ``camera`` (fixed in the world) meets the screen's top z = ``height`` inside
    the screen, coming from above: then the opaque screen hides from it everything below its plane."""
    X_WC = camera.X_PC()
    if camera.parent_frame != "world" or X_WC.translation()[2] <= height:
        return False
    for u, v in ((0, 0), (camera.width, 0), (0, camera.height), (camera.width, camera.height)):
        ray_W = X_WC.rotation() @ np.array([(u - camera.cx) / camera.fx, (v - camera.cy) / camera.fy, 1.0])
        if ray_W[2] >= 0:
            return False  # that corner looks up or along the screen, never onto it
        p = X_WC.translation() + ray_W * (height - X_WC.translation()[2]) / ray_W[2]
        if max(abs(p[0]), abs(p[1])) >= SCREEN_SIZE / 2:
            return False
    return True


def screen_scene(height: float, hide_robot: bool = False):
    """A station scene (``diagrams.stations.sim.Scene``): the screen whose top is the plane z = height, and
    the laser dot drawn where the beam meets it, exported as ``truth.p_WS``; returns the dot's position,
    the one thing that moves in the camera's view. ``hide_robot``: the robot, under the screen, is not
    rendered at all (only where :func:`screen_hides_below` says the camera could not see it: the images
    are the same, and each render costs a third of the time)."""

    def add(builder: DiagramBuilder, ckm: CkmPlant):
        _add_screen(ckm.scene_graph, height)
        if hide_robot:
            source = ckm.plant.get_source_id()
            inspector = ckm.scene_graph.model_inspector()
            for geometry in inspector.GetAllGeometryIds(Role.kPerception):
                if inspector.BelongsToSource(geometry, source):
                    ckm.scene_graph.RemoveRole(source, geometry, Role.kPerception)
        projector = builder.AddNamedSystem(
            "laser.projector", LaserSpotProjector(ckm.plant, ckm.scene_graph, height)
        )
        builder.Connect(ckm.plant.get_body_poses_output_port(), projector.GetInputPort("body_poses"))
        builder.Connect(
            projector.GetOutputPort("geometry_pose"),
            ckm.scene_graph.get_source_pose_port(projector.source_id),
        )
        builder.ExportOutput(projector.GetOutputPort("p_WS"), "truth.p_WS")
        return projector.GetOutputPort("p_WS")

    return add


def _add_screen(scene_graph, height: float) -> None:
    source = scene_graph.RegisterSource("screen")
    screen = GeometryInstance(
        RigidTransform([0.0, 0.0, height - 0.001]), Box(SCREEN_SIZE, SCREEN_SIZE, 0.002), "screen"
    )
    perception = PerceptionProperties()
    perception.AddProperty("phong", "diffuse", Rgba(0.92, 0.92, 0.92, 1.0))
    perception.AddProperty("label", "id", RenderLabel(1))
    screen.set_perception_properties(perception)
    illustration = IllustrationProperties()
    illustration.AddProperty("phong", "diffuse", Rgba(0.92, 0.92, 0.92, 0.4))
    screen.set_illustration_properties(illustration)
    scene_graph.RegisterAnchoredGeometry(source, screen)
