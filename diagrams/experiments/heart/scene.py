"""The heart experiment's scene: a white screen above the robot and the laser dot on it."""

from pydrake.geometry import (
    Box,
    GeometryInstance,
    IllustrationProperties,
    PerceptionProperties,
    RenderLabel,
    Rgba,
)
from pydrake.math import RigidTransform
from pydrake.systems.framework import DiagramBuilder

from ckm_drake.plant import CkmPlant
from systems.laser_spot_projector import LaserSpotProjector


def screen_scene(height: float):
    """A station scene (``diagrams.stations.sim.Scene``): the screen whose top is the plane z = height, and
    the laser dot drawn where the beam meets it, exported as ``truth.p_WS``."""

    def add(builder: DiagramBuilder, ckm: CkmPlant) -> None:
        _add_screen(ckm.scene_graph, height)
        projector = builder.AddNamedSystem(
            "laser.projector", LaserSpotProjector(ckm.plant, ckm.scene_graph, height)
        )
        builder.Connect(ckm.plant.get_body_poses_output_port(), projector.GetInputPort("body_poses"))
        builder.Connect(
            projector.GetOutputPort("geometry_pose"),
            ckm.scene_graph.get_source_pose_port(projector.source_id),
        )
        builder.ExportOutput(projector.GetOutputPort("p_WS"), "truth.p_WS")

    return add


def _add_screen(scene_graph, height: float) -> None:
    source = scene_graph.RegisterSource("screen")
    screen = GeometryInstance(RigidTransform([0.0, 0.0, height - 0.001]), Box(0.6, 0.6, 0.002), "screen")
    perception = PerceptionProperties()
    perception.AddProperty("phong", "diffuse", Rgba(0.92, 0.92, 0.92, 1.0))
    perception.AddProperty("label", "id", RenderLabel(1))
    screen.set_perception_properties(perception)
    illustration = IllustrationProperties()
    illustration.AddProperty("phong", "diffuse", Rgba(0.92, 0.92, 0.92, 0.4))
    screen.set_illustration_properties(illustration)
    scene_graph.RegisterAnchoredGeometry(source, screen)
