"""Views of a calibration board (``ckm_drake.camera_calibration.Board``) rendered by Drake's VTK renderer
through a camera of known intrinsics: the board's printed picture as the texture of a thin box on a free
body, posed in front of a fixed camera for each view, with the camera's noise."""

import tempfile
from pathlib import Path

import cv2
import numpy as np
from pydrake.geometry import Box, PerceptionProperties, RenderLabel, Role
from pydrake.math import RigidTransform
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
from pydrake.multibody.tree import SpatialInertia
from pydrake.systems.framework import DiagramBuilder

from ckm_drake.camera_calibration import Board
from ckm_drake.image_noise import ColourNoise
from ckm_drake.images import image_to_rgb
from systems.sim_camera import SimCameraConfig, add_sim_camera

PIXELS_PER_SQUARE = 120


def board_geometry(board: Board, folder: Path) -> tuple[Path, Box, RigidTransform]:
    """The board's printed picture written into ``folder`` (the texture's file: it must stay while the
    scene renders), the thin box that shows it and the box's pose X_BG in the board's frame (origin at the
    first square's corner, x along its columns, y along its rows, z out of its back; the camera sees the
    box's -z face, which shows the picture as it is)."""
    picture = board.image(PIXELS_PER_SQUARE)
    margin = (picture.shape[1] - board.columns * PIXELS_PER_SQUARE) / 2 / PIXELS_PER_SQUARE * board.square
    width, height = (np.array(picture.shape[1::-1]) / PIXELS_PER_SQUARE * board.square).tolist()
    texture = Path(folder) / "board.png"
    cv2.imwrite(str(texture), picture)
    return (
        texture,
        Box(width, height, 0.002),
        RigidTransform([width / 2 - margin, height / 2 - margin, 0.001]),
    )


def board_properties(texture: Path) -> PerceptionProperties:
    properties = PerceptionProperties()
    properties.AddProperty("phong", "diffuse_map", str(texture))
    properties.AddProperty("label", "id", RenderLabel(1))
    return properties


def render_board_views(board: Board, camera: SimCameraConfig, X_CB_list) -> list[tuple[str, np.ndarray]]:
    """(name, RGB image) for each pose ``X_CB`` (a RigidTransform: the board's frame in the camera's)."""
    with tempfile.TemporaryDirectory() as tmp:
        texture, box, X_BG = board_geometry(board, Path(tmp))
        builder = DiagramBuilder()
        plant, scene_graph = AddMultibodyPlantSceneGraph(builder, 0.0)
        body = plant.AddRigidBody(
            "board", SpatialInertia.SolidBoxWithMass(0.1, box.width(), box.depth(), 0.002)
        )
        geometry = plant.RegisterVisualGeometry(body, X_BG, box, "board", [1, 1, 1, 1])
        plant.Finalize()
        properties = board_properties(texture)
        scene_graph.RemoveRole(plant.get_source_id(), geometry, Role.kPerception)  # the plant's, untextured
        scene_graph.AssignRole(plant.get_source_id(), geometry, properties)
        add_sim_camera(builder, plant, scene_graph, camera, "camera")
        # the render itself, on request (the camera's sampler takes frames on its clock only)
        builder.ExportOutput(builder.GetSubsystemByName("camera.sensor").color_image_output_port(), "rgb")
        diagram = builder.Build()
        noise = ColourNoise(camera.noise_std, camera.seed)
        context = diagram.CreateDefaultContext()
        plant_context = plant.GetMyMutableContextFromRoot(context)
        views = []
        X_WC = camera.X_PC()
        for k, X_CB in enumerate(X_CB_list):
            plant.SetFreeBodyPose(plant_context, body, X_WC @ X_CB)
            rgb = image_to_rgb(diagram.GetOutputPort("rgb").Eval(context))
            views.append((f"view{k:02d}", noise.apply(np.ascontiguousarray(rgb), k / camera.fps)))
    return views
