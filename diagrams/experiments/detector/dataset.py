"""`ckm dataset`: labelled socket/plug images from the simulated D435i, in YOLO's txt format.

Each scene (a fresh diagram every ``per_scene`` images) draws a look: the installation's layout (single,
duplex, power strip) and colours, the wall's colour or texture, the lights, the plug's colour, and a few
distractors. Each image then draws a tip-camera pose (distance 0.12-0.7 m from the target receptacle,
off-axis up to 40 degrees, rolled), the plug's state (in a receptacle, loose in front of the wall, or out
of the scene) and the distractors' poses, renders colour and labels with RenderEngineVtk, adds sensor
noise, blur and exposure changes, and writes the boxes of what is visible from the label image (exact
visible extent, not the projected box). The test split draws its colours from palettes that the train and
val splits never use, and its seeds from another stream. The same seed gives the same set.
"""

import dataclasses
import sys
from pathlib import Path

import cv2
import numpy as np
from pydrake.geometry import (
    Box,
    ClippingRange,
    ColorRenderCamera,
    Cylinder,
    DepthRange,
    DepthRenderCamera,
    GeometryInstance,
    IllustrationProperties,
    LightParameter,
    MakeRenderEngineVtk,
    PerceptionProperties,
    RenderCameraCore,
    RenderEngineVtkParams,
    RenderLabel,
    Rgba,
    Sphere,
)
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlantConfig
from pydrake.multibody.tree import SpatialInertia
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.sensors import CameraInfo, RgbdSensor

from ckm_drake.socket_plug import (
    LAYOUTS,
    SocketLook,
    SocketParams,
    installation_parts,
    plug_parts,
    register_parts,
)
from diagrams.experiments.detector import CLASSES

SPLITS = ("train", "val", "test")
MIN_PIXELS = 40
"""A box is written when at least this many pixels of the object are visible."""
BACKGROUND_LABEL = 900

# Colour palettes [0, 1]: the test split's are disjoint from the others'.
PLATE_PALETTES = {
    "fit": [[0.93, 0.91, 0.85], [0.97, 0.97, 0.97], [0.15, 0.15, 0.15], [0.6, 0.6, 0.62], [0.85, 0.78, 0.62]],
    "test": [[0.80, 0.85, 0.92], [0.35, 0.30, 0.28], [0.92, 0.88, 0.75]],
}
PLUG_PALETTES = {
    "fit": [[0.1, 0.1, 0.1], [0.95, 0.95, 0.93], [0.55, 0.55, 0.55]],
    "test": [[0.25, 0.25, 0.3], [0.85, 0.82, 0.7]],
}


@dataclasses.dataclass
class DatasetConfig:
    images: int = 100
    seed: int = 0
    split: str = "train"
    per_scene: int = 8
    """Images rendered per drawn scene (a scene is a diagram; building one costs about 0.3 s)."""
    width: int = 640
    height: int = 480
    f: float = 615.0
    """Focal length [px] of the D435i colour stream."""
    min_distance: float = 0.12
    max_distance: float = 0.7
    max_off_axis_deg: float = 40.0


def _palette(split: str) -> str:
    return "test" if split == "test" else "fit"


def _rgba(rgb, jitter, rng) -> list[float]:
    c = np.clip(np.asarray(rgb) + rng.uniform(-jitter, jitter, 3), 0, 1)
    return [*c.tolist(), 1.0]


def draw_look(rng, split: str) -> SocketLook:
    palette = _palette(split)
    plate = PLATE_PALETTES[palette][rng.integers(len(PLATE_PALETTES[palette]))]
    same = rng.random() < 0.7  # most receptacles match their plate
    receptacle = plate if same else PLATE_PALETTES[palette][rng.integers(len(PLATE_PALETTES[palette]))]
    plug = PLUG_PALETTES[palette][rng.integers(len(PLUG_PALETTES[palette]))]
    return SocketLook(
        layout=LAYOUTS[rng.integers(len(LAYOUTS))],
        plate_rgba=_rgba(plate, 0.04, rng),
        receptacle_rgba=_rgba(receptacle, 0.04, rng),
        slot_rgba=_rgba([0.05, 0.05, 0.05], 0.03, rng),
        plug_rgba=_rgba(plug, 0.04, rng),
    )


def _wall_texture(rng, folder: Path, name: str) -> Path:
    """A procedural wall texture (plaster noise, tiles or stripes) written as a PNG."""
    size = 256
    base = rng.uniform(0.3, 0.95, 3)
    kind = rng.integers(3)
    y, x = np.mgrid[:size, :size] / size
    if kind == 0:
        v = cv2.GaussianBlur(rng.normal(0, 1, (size, size)).astype(np.float32), (0, 0), rng.uniform(1, 6))
        v = 1 + 0.12 * v / (np.abs(v).max() + 1e-9)
    elif kind == 1:
        n = rng.integers(3, 9)
        v = 1 - 0.25 * ((np.mod(x * n, 1) < 0.04) | (np.mod(y * n, 1) < 0.04))
    else:
        v = 1 - 0.1 * (np.sin(2 * np.pi * x * rng.integers(2, 12) + rng.uniform(0, 6)) > 0.6)
    img = np.clip(base[None, None, :] * v[..., None], 0, 1)
    path = folder / f"{name}.png"
    cv2.imwrite(str(path), (img[..., ::-1] * 255).astype(np.uint8))
    return path


@dataclasses.dataclass
class Scene:
    diagram: object
    plant: object
    sensor: object
    receptacle_bodies: list
    plug_body: object
    camera_body: object
    distractors: list
    X_WR: list
    """Each receptacle's pose in the world (the installation is at the world's origin, on the wall z = 0)."""


def build_scene(rng, config: DatasetConfig, look: SocketLook, texture_dir: Path, tag: str) -> Scene:
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlant(MultibodyPlantConfig(time_step=0.0), builder)
    lights = [_light(rng, "world", "directional")]  # the room's light, towards the wall
    for _ in range(rng.integers(0, 3)):
        lights.append(
            _light(rng, "camera" if rng.random() < 0.4 else "world", rng.choice(["directional", "point"]))
        )
    scene_graph.AddRenderer("vtk", MakeRenderEngineVtk(RenderEngineVtkParams(lights=lights)))
    params = SocketParams()
    _add_wall(scene_graph, rng, texture_dir, tag)
    plate, receptacles = installation_parts(params, look)
    X_WI = RigidTransform()
    installation = plant.AddRigidBody("installation", SpatialInertia.SolidBoxWithMass(0.1, 0.1, 0.1, 0.01))
    plant.WeldFrames(plant.world_frame(), installation.body_frame(), X_WI)
    register_parts(plant, installation, plate, params)
    receptacle_bodies = []
    for k, parts in enumerate(receptacles):
        body = plant.AddRigidBody(f"receptacle{k}", SpatialInertia.SolidBoxWithMass(0.01, 0.01, 0.01, 0.01))
        plant.WeldFrames(installation.body_frame(), body.body_frame(), RigidTransform())
        register_parts(plant, body, parts, params)
        receptacle_bodies.append(body)
    plug = plant.AddRigidBody("plug", SpatialInertia.SolidBoxWithMass(params.plug_mass, 0.03, 0.02, 0.03))
    register_parts(plant, plug, plug_parts(params, look), params)
    distractors = []
    for k in range(rng.integers(1, 5)):
        body = plant.AddRigidBody(f"distractor{k}", SpatialInertia.SolidBoxWithMass(0.01, 0.01, 0.01, 0.01))
        size = rng.uniform(0.01, 0.06, 3)
        shape = [Box(*size), Cylinder(size[0] / 2, size[1]), Sphere(size[0] / 2)][rng.integers(3)]
        plant.RegisterVisualGeometry(
            body, RigidTransform(), shape, f"distractor{k}", [*rng.uniform(0, 1, 3), 1.0]
        )
        distractors.append(body)
    camera = plant.AddRigidBody("camera", SpatialInertia.SolidBoxWithMass(0.01, 0.01, 0.01, 0.01))
    plant.Finalize()
    info = CameraInfo(config.width, config.height, config.f, config.f, config.width / 2, config.height / 2)
    core = RenderCameraCore("vtk", info, ClippingRange(0.01, 5.0), RigidTransform())
    sensor = RgbdSensor(
        plant.GetBodyFrameIdOrThrow(camera.index()),
        RigidTransform(),
        ColorRenderCamera(core, False),
        DepthRenderCamera(core, DepthRange(0.01, 5.0)),
    )
    builder.AddSystem(sensor)
    builder.Connect(scene_graph.get_query_output_port(), sensor.query_object_input_port())
    diagram = builder.Build()
    X_WR = [X_WI @ X_IR for X_IR in look.receptacle_poses()]
    return Scene(diagram, plant, sensor, receptacle_bodies, plug, camera, distractors, X_WR)


def _light(rng, frame: str, kind: str) -> LightParameter:
    """A light of the room (frame 'world': the wall is the plane z = 0, facing +z) or on the camera
    (frame 'camera': +z is the view direction)."""
    toward = np.array([0.0, 0.0, -1.0]) if frame == "world" else np.array([0.0, 0.0, 1.0])
    position = rng.uniform([-0.6, -0.6, 0.3], [0.6, 0.6, 1.5]) if frame == "world" else rng.normal(0, 0.05, 3)
    return LightParameter(
        type=kind,
        color=Rgba(*rng.uniform(0.85, 1.0, 3), 1.0),
        intensity=float(rng.uniform(0.4, 1.0)),
        direction=toward + rng.normal(0, 0.35, 3),
        position=position,
        frame=frame,
        attenuation_values=[1.0, 0.0, 0.0],
    )


def _add_wall(scene_graph, rng, texture_dir: Path, tag: str) -> None:
    source = scene_graph.RegisterSource("wall")
    wall = GeometryInstance(RigidTransform([0, 0, -0.015]), Box(3.0, 3.0, 0.02), "wall")
    perception = PerceptionProperties()
    if rng.random() < 0.6:
        perception.AddProperty("phong", "diffuse_map", str(_wall_texture(rng, texture_dir, tag)))
        perception.AddProperty("phong", "diffuse", Rgba(1, 1, 1, 1))
    else:
        perception.AddProperty("phong", "diffuse", Rgba(*rng.uniform(0.2, 0.95, 3), 1.0))
    perception.AddProperty("label", "id", RenderLabel(BACKGROUND_LABEL))
    wall.set_perception_properties(perception)
    illustration = IllustrationProperties()
    illustration.AddProperty("phong", "diffuse", Rgba(0.8, 0.8, 0.8, 1.0))
    wall.set_illustration_properties(illustration)
    scene_graph.RegisterAnchoredGeometry(source, wall)


def _look_at(p_WC, p_WT, roll: float) -> RigidTransform:
    """A camera at p_WC with its +z towards p_WT, rolled by ``roll`` about that axis."""
    z = np.asarray(p_WT, float) - p_WC
    z /= np.linalg.norm(z)
    up = np.array([0.0, 1.0, 0.0]) if abs(z[1]) < 0.9 else np.array([1.0, 0.0, 0.0])
    x = np.cross(-up, z)
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    R = RotationMatrix(np.column_stack([x, y, z])) @ RotationMatrix.MakeZRotation(roll)
    return RigidTransform(R, p_WC)


def draw_views(rng, scene: Scene, config: DatasetConfig):
    """Per image: the camera pose, the plug's pose and state, the distractors' poses."""
    target = scene.X_WR[rng.integers(len(scene.X_WR))]
    d = rng.uniform(config.min_distance, config.max_distance)
    tilt = np.radians(rng.uniform(0, config.max_off_axis_deg))
    heading = rng.uniform(0, 2 * np.pi)
    direction = np.array([np.sin(tilt) * np.cos(heading), np.sin(tilt) * np.sin(heading), np.cos(tilt)])
    aim = target.translation() + rng.normal(0, 0.012 + 0.05 * d, 3) * [1, 1, 0]  # not always centred
    X_WC = _look_at(target.translation() + d * direction, aim, rng.uniform(-np.pi / 8, np.pi / 8))
    state = rng.choice(["plugged", "loose", "absent"], p=[0.45, 0.35, 0.2])
    if state == "plugged":
        host = scene.X_WR[rng.integers(len(scene.X_WR))]
        depth = rng.uniform(0, 0.006)  # fully in, or pulled out by up to 6 mm
        X_WP = host @ RigidTransform(RollPitchYaw(0, 0, rng.normal(0, 0.02)), [0, 0, depth])
    elif state == "loose":  # somewhere in view, between the camera and the wall
        u, v = rng.uniform([60, 60], [config.width - 60, config.height - 60])
        depth = rng.uniform(0.35, 0.9) * d
        ray = np.array([(u - config.width / 2) / config.f, (v - config.height / 2) / config.f, 1.0])
        p = X_WC @ (depth * ray)
        if p[2] < 0.03:  # not through the wall
            p = p + [0, 0, 0.03 - p[2]]
        X_WP = RigidTransform(RollPitchYaw(rng.uniform(-np.pi, np.pi, 3)), p)
    else:
        X_WP = RigidTransform([0, 0, -1.0])  # behind the wall
    X_WD = []
    for _ in scene.distractors:
        p = target.translation() + rng.uniform([-0.35, -0.3, 0.0], [0.35, 0.3, 0.25])
        X_WD.append(RigidTransform(RollPitchYaw(rng.uniform(-np.pi, np.pi, 3)), p))
    return X_WC, X_WP, X_WD, state


def render(scene: Scene, context, X_WC, X_WP, X_WD):
    plant_context = scene.plant.GetMyMutableContextFromRoot(context)
    scene.plant.SetFreeBodyPose(plant_context, scene.camera_body, X_WC)
    scene.plant.SetFreeBodyPose(plant_context, scene.plug_body, X_WP)
    for body, X in zip(scene.distractors, X_WD, strict=True):
        scene.plant.SetFreeBodyPose(plant_context, body, X)
    sensor_context = scene.sensor.GetMyContextFromRoot(context)
    rgb = np.array(scene.sensor.color_image_output_port().Eval(sensor_context).data[:, :, :3])
    label = np.array(scene.sensor.label_image_output_port().Eval(sensor_context).data[:, :, 0])
    return rgb, label


def boxes_from_labels(
    label: np.ndarray, classes: dict[int, int]
) -> list[tuple[int, float, float, float, float]]:
    """YOLO rows (class, cx, cy, w, h; normalized) of every object with >= MIN_PIXELS visible pixels:
    the box around its visible pixels (pixel edges, so a one-pixel object is one pixel wide)."""
    h, w = label.shape
    rows = []
    for value, cls in classes.items():
        ys, xs = np.nonzero(label == value)
        if len(xs) < MIN_PIXELS:
            continue
        x0, x1, y0, y1 = xs.min(), xs.max() + 1, ys.min(), ys.max() + 1
        rows.append((cls, (x0 + x1) / 2 / w, (y0 + y1) / 2 / h, (x1 - x0) / w, (y1 - y0) / h))
    return rows


def sensor_effects(rgb: np.ndarray, rng) -> np.ndarray:
    """Exposure and contrast changes, an occasional blur, Gaussian noise (the D435i's colour stream)."""
    img = rgb.astype(np.float32)
    img = (img - 128) * rng.uniform(0.8, 1.2) + 128 + rng.uniform(-30, 30)
    if rng.random() < 0.3:
        img = cv2.GaussianBlur(img, (0, 0), rng.uniform(0.5, 1.5))
    img += rng.normal(0, rng.uniform(0, 6), img.shape)
    return np.clip(img, 0, 255).astype(np.uint8)


def write_dataset(config: DatasetConfig, out: Path, progress=None) -> dict:
    """Renders ``config.images`` labelled images into OUT/images/SPLIT and OUT/labels/SPLIT, and writes
    OUT/data.yaml; returns a summary (counts per class and state)."""
    images = out / "images" / config.split
    labels = out / "labels" / config.split
    images.mkdir(parents=True, exist_ok=True)
    labels.mkdir(parents=True, exist_ok=True)
    textures = out / "textures"
    textures.mkdir(exist_ok=True)
    stream = {"train": 0, "val": 1, "test": 2}[config.split]
    counts = {"socket": 0, "plug": 0, "images": 0, "plugged": 0, "loose": 0, "absent": 0}
    try:
        k = 0
        while k < config.images:
            rng = np.random.default_rng([config.seed, stream, k])
            look = draw_look(rng, config.split)
            scene = build_scene(rng, config, look, textures, f"{config.split}_{config.seed}_{k}")
            context = scene.diagram.CreateDefaultContext()
            classes = {int(b.index()): 0 for b in scene.receptacle_bodies}
            classes[int(scene.plug_body.index())] = 1
            for _ in range(min(config.per_scene, config.images - k)):
                X_WC, X_WP, X_WD, state = draw_views(rng, scene, config)
                rgb, label = render(scene, context, X_WC, X_WP, X_WD)
                rows = boxes_from_labels(label, classes)
                name = f"{config.split}_{config.seed:04d}_{k:06d}"
                cv2.imwrite(
                    str(images / f"{name}.jpg"),
                    sensor_effects(rgb, rng)[:, :, ::-1],
                    [cv2.IMWRITE_JPEG_QUALITY, 92],
                )
                (labels / f"{name}.txt").write_text(
                    "".join(f"{c} {x:.6f} {y:.6f} {w:.6f} {h:.6f}\n" for c, x, y, w, h in rows)
                )
                for c, *_ in rows:
                    counts[CLASSES[c]] += 1
                counts[state] += 1
                counts["images"] += 1
                k += 1
                if progress:
                    progress(f"{config.split}: {k}/{config.images} images")
    finally:  # also when interrupted: the images written so far make a usable set
        (out / "data.yaml").write_text(
            f"path: {out.resolve()}\n"
            + "".join(f"{s}: images/{s}\n" for s in SPLITS if (out / "images" / s).is_dir())
            + "names:\n"
            + "".join(f"  {i}: {n}\n" for i, n in enumerate(CLASSES))
        )
    return counts


def frames_for_labelling(source: Path, out: Path, every: int = 10, limit: int = 2000, progress=None) -> int:
    """Frames of a video file (every ``every``-th), or the images of a folder, as JPEGs in
    OUT/images/unlabelled, for labelling in YOLO's format (e.g. with a labelling tool that writes
    OUT/labels/unlabelled/NAME.txt); returns how many were written."""
    folder = out / "images" / "unlabelled"
    folder.mkdir(parents=True, exist_ok=True)
    written = 0
    if source.is_dir():
        paths = sorted(p for p in source.iterdir() if p.suffix.lower() in (".jpg", ".jpeg", ".png", ".bmp"))
        if not paths:
            raise ValueError(
                f"--from-video {source}: a folder with no image; allowed: a video file or a folder "
                "of .jpg, .jpeg, .png or .bmp images"
            )
        for path in paths[:limit]:
            image = cv2.imread(str(path))
            if image is None:
                continue
            cv2.imwrite(str(folder / f"{path.stem}.jpg"), image, [cv2.IMWRITE_JPEG_QUALITY, 95])
            written += 1
            if progress:
                progress(f"{written} frames")
        return written
    capture = cv2.VideoCapture(str(source))
    if not capture.isOpened():
        raise ValueError(f"--from-video {source}: not a video OpenCV can read")
    k = 0
    try:
        while written < limit:
            ok, image = capture.read()
            if not ok:
                break
            if k % every == 0:
                cv2.imwrite(str(folder / f"{source.stem}_{k:06d}.jpg"), image, [cv2.IMWRITE_JPEG_QUALITY, 95])
                written += 1
                if progress:
                    progress(f"{written} frames")
            k += 1
    finally:
        capture.release()
    return written


def main_progress(text: str) -> None:
    print(f"\r{text:60s}", end="", file=sys.stderr, flush=True)
