"""Perception benchmark: render time per frame (colour, depth), YOLO latency per backend and input size,
and the laser-dot detector's time per 640 x 480 frame.

Run: .venv/bin/python bench/perception.py [--onnx MODEL.onnx] [--darknet MODEL.cfg] [--classes NAMES.txt]

The shipped socket/plug detector (ckm_drake/models/socket_plug/model.onnx, when there) is timed per 640 x 480
frame through the project's runtime (letterbox, onnxruntime, decode, NMS): median and p99. Beside it, the
stand-in networks of one 1x1 convolution built on the spot time the runtime's own work alone, at 320 and
640 (or --onnx / --darknet: a model of your own at both sizes).
"""

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from _timing import median_seconds
from _timing import size as smoke_size
from pydrake.geometry import Box, Cylinder
from pydrake.math import RigidTransform
from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlantConfig
from pydrake.systems.framework import DiagramBuilder

from ckm_drake.laser_dot import detect_laser_dot
from ckm_drake.yolo import YoloModel
from systems.sim_camera import SimCameraConfig, add_sim_camera

sys.path.insert(0, str(Path(__file__).parents[1] / "tests"))  # the stand-in networks the tests use too
from yolo_stand_in import write_stand_in_darknet, write_stand_in_onnx  # noqa: E402


def median_ms(f, repeats: int = 2000) -> float:
    return median_seconds(f, repeats) * 1000


def render_times():
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlant(MultibodyPlantConfig(time_step=0.0), builder)
    plant.RegisterVisualGeometry(
        plant.world_body(),
        RigidTransform([0, 0, 0.23]),
        Box(0.5, 0.4, 0.002),
        "screen",
        np.array([0.9, 0.9, 0.9, 1.0]),
    )
    plant.RegisterVisualGeometry(
        plant.world_body(),
        RigidTransform([0.02, 0.01, 0.2]),
        Cylinder(0.003, 0.001),
        "dot",
        np.array([1.0, 0.1, 0.1, 1.0]),
    )
    plant.Finalize()
    add_sim_camera(builder, plant, scene_graph, SimCameraConfig())
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    sensor = diagram.GetSubsystemByName("camera0.sensor")
    sensor_context = sensor.GetMyContextFromRoot(context)

    def render(port):
        def f():
            context.SetTime(context.get_time() + 1e-3)  # a new time: no cached image
            port.Eval(sensor_context)

        return f

    colour = median_ms(render(sensor.color_image_output_port()), 30)
    depth = median_ms(render(sensor.depth_image_32F_output_port()), 30)
    return colour, depth


def stand_in_models(folder: Path, size: int):
    return (
        write_stand_in_onnx(folder / f"standin{size}.onnx", size),
        write_stand_in_darknet(folder / f"standin{size}.cfg", size),
    )


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--onnx")
    parser.add_argument("--darknet")
    parser.add_argument("--classes")
    args = parser.parse_args()
    colour, depth = render_times()
    print(f"render, 640 x 480 colour (RenderEngineVtk):   {colour:7.1f} ms median")
    print(f"render, 640 x 480 depth:                      {depth:7.1f} ms median")
    frame = np.full((480, 640, 3), 90, np.uint8)
    ys, xs = np.mgrid[0:480, 0:640]
    g = np.exp(-((xs - 300.3) ** 2 + (ys - 200.7) ** 2) / 8.0)[..., None]
    frame = np.clip(frame * (1 - g) + np.array([255, 40, 30]) * g, 0, 255).astype(np.uint8)
    laser = median_ms(lambda: detect_laser_dot(frame), 50)
    print(f"laser-dot detector, 640 x 480:                {laser:7.1f} ms median")
    shipped = Path(__file__).parent.parent / "ckm_drake" / "models" / "socket_plug" / "model.onnx"
    if shipped.exists():
        import json

        meta = json.loads(shipped.with_suffix(".json").read_text())
        model = YoloModel(shipped, meta["classes"], input_size=meta["input_size"], score_threshold=0.4)
        for _ in range(smoke_size(10, 1)):
            model.detect(frame)
        times = []
        for _ in range(smoke_size(300)):
            start = time.perf_counter()
            model.detect(frame)
            times.append(time.perf_counter() - start)
        print(
            f"YOLO shipped detector at {meta['input_size']} (onnxruntime): {1e3 * np.median(times):5.1f} ms "
            f"median, {1e3 * np.percentile(times, 99):5.1f} ms p99 per 640 x 480 frame (target <= 15 ms)"
        )
    names = Path(args.classes).read_text().split() if args.classes else ["socket", "plug"]
    with tempfile.TemporaryDirectory() as tmp:
        for size in (320, 640):
            if args.onnx or args.darknet:
                models = [("onnxruntime", args.onnx, None), ("cv2.dnn", args.darknet, None)]
                label = "given model"
            else:
                onnx_path, cfg = stand_in_models(Path(tmp), size)
                models = [("onnxruntime", onnx_path, None), ("cv2.dnn", cfg, None)]
                label = "stand-in network"
            for backend, path, _ in models:
                if path is None:
                    continue
                try:
                    model = YoloModel(path, names, input_size=size, score_threshold=0.5)
                except ValueError as e:
                    print(f"YOLO {backend} at {size}: skipped ({e})")
                    continue
                ms = median_ms(lambda m=model: m.detect(frame), 20)
                print(f"YOLO {backend:11s} at {size} ({label}):  {ms:7.1f} ms median")


if __name__ == "__main__":
    main()
