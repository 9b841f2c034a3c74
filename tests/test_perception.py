"""Perception: laser-dot detector, YOLO runtime (ONNX and Darknet), simulated and real cameras."""

import time

import cv2
import numpy as np
import pytest
from pydrake.geometry import Box, Cylinder
from pydrake.math import RigidTransform
from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlantConfig
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from yolo_stand_in import write_known_boxes_onnx, write_stand_in_darknet, write_stand_in_onnx

from ckm_drake.images import image_to_rgb, rgb_to_image
from ckm_drake.laser_dot import detect_laser_dot
from ckm_drake.yolo import ModelError, YoloModel, decode, letterbox, non_max_suppression
from hardware_interface.cameras import CameraError, OpenCvCamera
from systems.camera_source import CameraSource
from systems.laser_dot_detector import LaserDotDetector
from systems.sim_camera import SimCameraConfig, add_sim_camera
from systems.yolo_detector import YoloDetector


def spot_image(centers, sigma=1.6, peak=(255, 40, 30), size=(120, 160), background=(90, 90, 100)):
    h, w = size
    img = np.empty((h, w, 3), float)
    img[:] = background
    ys, xs = np.mgrid[0:h, 0:w]
    for cx, cy in centers:
        g = np.exp(-((xs - cx) ** 2 + (ys - cy) ** 2) / (2 * sigma**2))[..., None]
        img = img * (1 - g) + np.array(peak, float) * g
    return np.clip(np.rint(img), 0, 255).astype(np.uint8)


# --- laser dot ---------------------------------------------------------------------------------------


@pytest.mark.parametrize("center", [(40.0, 30.0), (71.37, 52.81), (100.5, 80.25), (12.9, 99.62)])
def test_laser_dot_sub_pixel_centre(center):
    dot = detect_laser_dot(spot_image([center]))
    assert dot.valid and dot.confidence > 0.5
    assert np.linalg.norm(dot.center - center) < 0.1


def test_laser_dot_absent_ambiguous_and_glare():
    assert not detect_laser_dot(spot_image([])).valid
    two = detect_laser_dot(spot_image([(30, 30), (110, 80)]))
    assert not two.valid and two.num_spots == 2
    glare = spot_image([(50.3, 60.7)])
    glare[10:60, 90:150] = 255  # a saturated white reflection
    dot = detect_laser_dot(glare)
    assert dot.valid and np.linalg.norm(dot.center - (50.3, 60.7)) < 0.1
    with pytest.raises(ValueError, match="RGB or RGBA"):
        detect_laser_dot(np.zeros((10, 10)))


@pytest.mark.parametrize("glare_rgb", [(255, 40, 255), (255, 255, 40)])
def test_laser_dot_is_not_fooled_by_a_reflection_bright_in_red_and_one_other_channel(glare_rgb):
    """Magenta and yellow glare are as red as the spot in R - G or in R - B alone; R - max(G, B) is ~0."""
    image = spot_image([(50.3, 60.7)])
    image[10:60, 90:150] = glare_rgb
    dot = detect_laser_dot(image)
    assert dot.valid and dot.num_spots == 1 and np.linalg.norm(dot.center - (50.3, 60.7)) < 0.1


def test_laser_dot_system_reports_image_time():
    det = LaserDotDetector(period=0.05)
    ctx = det.CreateDefaultContext()
    det.GetInputPort("rgb_image").FixValue(ctx, rgb_to_image(spot_image([(70.25, 40.5)])))
    det.GetInputPort("image_time").FixValue(ctx, [1.25])
    ctx.SetTime(1.3)
    Simulator(det, ctx).AdvanceTo(1.31)  # one periodic update at 1.30
    m = det.GetOutputPort("features").Eval(ctx)
    assert m.valid and m.time == 1.25
    np.testing.assert_allclose(m.pixels[0], [70.25, 40.5], atol=0.1)


# --- YOLO: decode and NMS on hand-made outputs ---------------------------------------------------------


def test_decode_and_nms_v8():
    # (1, 4 + 2, N): two boxes of class 0 that overlap (the weaker is suppressed), one of class 1 on top
    # of them (kept: NMS is per class), one below the score threshold.
    cols = [
        [100, 100, 40, 40, 0.9, 0.1],
        [102, 101, 40, 40, 0.8, 0.1],
        [101, 100, 40, 40, 0.05, 0.7],
        [200, 50, 20, 20, 0.1, 0.1],
    ]
    out = np.array(cols, np.float32).T[None]
    boxes, scores, ids = decode([out], "v8", 2, 320, 0.25)
    assert len(boxes) == 3
    keep = non_max_suppression(boxes, scores, ids, 0.45, 0.25)
    kept = sorted((int(ids[k]), round(float(scores[k]), 2)) for k in keep)
    assert kept == [(0, 0.9), (1, 0.7)]
    np.testing.assert_allclose(boxes[0], [80, 80, 120, 120])


def test_decode_v5_and_darknet_scales():
    row = np.array([[0.5, 0.25, 0.1, 0.2, 0.9, 0.2, 0.8]], np.float32)
    boxes, scores, ids = decode([row], "darknet", 2, 320, 0.25)
    np.testing.assert_allclose(boxes[0], [160 - 16, 80 - 32, 160 + 16, 80 + 32])
    assert ids[0] == 1 and scores[0] == pytest.approx(0.72)
    with pytest.raises(ModelError, match="7 columns; 6 expected"):
        decode([row], "v5", 1, 320, 0.25)


def test_letterbox_maps_back():
    img = np.zeros((480, 640, 3), np.uint8)
    boxed, lb = letterbox(img, 320)
    assert boxed.shape == (320, 320, 3) and lb.scale == 0.5 and lb.pad == (0, 40)
    np.testing.assert_allclose(lb.to_image(np.array([[144.0, 144.0, 176.0, 176.0]])), [[288, 208, 352, 272]])


# --- YOLO: tiny models built here ----------------------------------------------------------------------


@pytest.fixture
def tiny_onnx(tmp_path):
    return write_stand_in_onnx(tmp_path / "tiny.onnx", 64)


@pytest.fixture
def tiny_darknet(tmp_path):
    return write_stand_in_darknet(tmp_path / "tiny.cfg", 64)


def test_class_names_file(tmp_path):
    from ckm_drake.yolo import load_class_names

    (tmp_path / "names.txt").write_text("socket\nplug\n\n")
    assert load_class_names(tmp_path / "names.txt") == ["socket", "plug"]
    (tmp_path / "empty.txt").write_text("\n")
    with pytest.raises(ModelError, match="lists no class"):
        load_class_names(tmp_path / "empty.txt")


def test_onnx_model_loads_and_runs(tiny_onnx):
    model = YoloModel(tiny_onnx, ["socket", "plug"], input_size=64, score_threshold=0.0)
    image = np.random.default_rng(3).integers(0, 256, (480, 640, 3), np.uint8)
    outputs, lb = model.raw_outputs(image)
    assert outputs[0].shape == (1, 6, 4096)
    boxes, scores, ids = decode(outputs, "v8", 2, 64, 0.0)
    keep = non_max_suppression(boxes, scores, ids, model.iou_threshold, 0.0)
    dets = model.detect(image)
    assert len(dets) == len(keep) > 0  # the stand-in's random output: every box scores, NMS thins them
    np.testing.assert_allclose(sorted(d.score for d in dets), sorted(scores[keep]), rtol=1e-6)
    assert {d.class_name for d in dets} <= {"socket", "plug"}


def test_darknet_model_loads_and_runs(tiny_darknet):
    model = YoloModel(tiny_darknet, ["socket", "plug"], input_size=64, score_threshold=0.0)
    image = np.random.default_rng(4).integers(0, 256, (64, 64, 3), np.uint8)
    outputs, _ = model.raw_outputs(image)
    assert outputs[0].shape[1] == 7
    boxes, scores, ids = decode(outputs, "darknet", 2, 64, 0.0)
    keep = non_max_suppression(boxes, scores, ids, model.iou_threshold, 0.0)
    dets = model.detect(image)
    assert len(dets) == len(keep) > 0
    np.testing.assert_allclose(sorted(d.score for d in dets), sorted(scores[keep]), rtol=1e-5)


def test_the_model_keeps_weak_boxes_above_its_score_threshold_and_suppresses_by_iou(tmp_path):
    """Scores between the score threshold (0.25) and the IoU threshold (0.45), and overlaps between them:
    the two thresholds swapped would drop the 0.3 box and suppress the 0.36-IoU pair."""
    rows = [
        [60, 60, 40, 40, 0.30, 0.0],  # alone, weak but above 0.25: kept
        [200, 100, 40, 40, 0.90, 0.0],  # a pair with IoU 840 / 2360 = 0.36 < 0.45: both kept
        [219, 100, 40, 40, 0.80, 0.0],
        [100, 250, 40, 40, 0.70, 0.0],  # a pair with IoU 1280 / 1920 = 0.67: the weaker suppressed
        [108, 250, 40, 40, 0.60, 0.0],
        [250, 250, 40, 40, 0.20, 0.0],  # below the score threshold: dropped
    ]
    path = write_known_boxes_onnx(tmp_path / "k.onnx", 320, rows)
    model = YoloModel(path, ["socket", "plug"], input_size=320, score_threshold=0.25, iou_threshold=0.45)
    dets = model.detect(np.zeros((320, 320, 3), np.uint8))
    assert sorted(round(d.score, 2) for d in dets) == [0.3, 0.7, 0.8, 0.9]


def test_a_model_is_checked_against_its_classes_and_input_when_loaded(tmp_path):
    rows = [[60, 60, 40, 40, 0.9, 0.1, 0.0]]  # three class scores
    three = write_known_boxes_onnx(tmp_path / "three.onnx", 320, rows)
    with pytest.raises(ModelError, match=r"outputs 3 classes; it is used with 2 \(socket, plug\)"):
        YoloModel(three, ["socket", "plug"], input_size=320)
    assert YoloModel(three, ["a", "b", "c"], input_size=320).detect(np.zeros((320, 320, 3), np.uint8))
    grey = write_known_boxes_onnx(tmp_path / "grey.onnx", 320, [r[:6] for r in rows], channels=1)
    with pytest.raises(ModelError, match="takes 1 input channels; allowed: 3"):
        YoloModel(grey, ["socket", "plug"], input_size=320)


def test_model_errors_at_construction(tmp_path, tiny_onnx, tiny_darknet):
    with pytest.raises(ModelError, match="does not exist"):
        YoloModel(tmp_path / "missing.onnx", ["a"])
    bad = tmp_path / "bad.onnx"
    bad.write_bytes(b"not a model")
    with pytest.raises(ModelError, match="not a loadable ONNX model"):
        YoloModel(bad, ["a"], input_size=64)
    with pytest.raises(ModelError, match="takes 64 x 64 inputs; input_size = 320"):
        YoloModel(tiny_onnx, ["a", "b"], input_size=320)
    with pytest.raises(ModelError, match="is for 64 x 64 inputs"):
        YoloModel(tiny_darknet, ["a", "b"], input_size=320)
    model = YoloModel(tiny_onnx, ["socket", "plug"], input_size=64)
    with pytest.raises(ModelError, match="class 'cat' is not one of"):
        YoloDetector(model, "cat")


# Four predictions in the 320 x 320 input: the best socket, a weaker copy of it (NMS drops it), a plug that
# overlaps the socket (kept: NMS is per class) and a box under the score threshold.
KNOWN = [
    [160.0, 120.0, 40.0, 20.0, 0.90, 0.05],
    [163.0, 121.0, 40.0, 20.0, 0.60, 0.05],
    [170.0, 125.0, 30.0, 30.0, 0.10, 0.80],
    [60.0, 60.0, 10.0, 10.0, 0.20, 0.10],
]


@pytest.fixture
def known_onnx(tmp_path):
    return write_known_boxes_onnx(tmp_path / "known.onnx", 320, KNOWN)


def test_detector_pipeline_finds_the_known_boxes(known_onnx):
    """letterbox (640 x 480 -> 320 x 320: scale 1/2, 40 px of padding above) -> inference -> decode ->
    class-aware NMS -> boxes back in the image, best first."""
    model = YoloModel(
        known_onnx, ["socket", "plug"], input_size=320, score_threshold=0.25, iou_threshold=0.45
    )
    dets = model.detect(np.zeros((480, 640, 3), np.uint8))
    assert [(d.class_name, round(d.score, 2)) for d in dets] == [("socket", 0.9), ("plug", 0.8)]
    np.testing.assert_allclose(
        dets[0].box, [280, 140, 360, 180], atol=1e-3
    )  # (160 +/- 20, (120 +/- 10) - 40) * 2
    np.testing.assert_allclose(dets[0].center, [320, 160], atol=1e-3)
    np.testing.assert_allclose(dets[1].box, [310, 140, 370, 200], atol=1e-3)
    lone = write_known_boxes_onnx(known_onnx.with_name("one.onnx"), 320, KNOWN[1:2])
    only = YoloModel(lone, ["socket", "plug"], input_size=320).detect(np.zeros((480, 640, 3), np.uint8))
    assert len(only) == 1 and only[0].score == pytest.approx(0.6)  # alone, the weaker box survives NMS


@pytest.mark.parametrize("mode", ["sync", "thread"])
def test_yolo_detector_system_reports_the_tracking_point(known_onnx, mode):
    model = YoloModel(known_onnx, ["socket", "plug"], input_size=320, score_threshold=0.5)
    det = YoloDetector(model, "plug", period=0.05, mode=mode)
    ctx = det.CreateDefaultContext()
    det.GetInputPort("rgb_image").FixValue(ctx, rgb_to_image(np.full((480, 640, 3), 128, np.uint8)))
    det.GetInputPort("image_time").FixValue(ctx, [0.5])
    sim = Simulator(det, ctx)
    for _ in range(200):  # simulated steps; the worker thread answers within a few
        if det.GetOutputPort("detections").Eval(ctx).image_time == 0.5:
            break
        sim.AdvanceTo(ctx.get_time() + 0.05)
        if mode == "thread":
            time.sleep(0.01)
    result = det.GetOutputPort("detections").Eval(ctx)
    assert result.image_time == 0.5
    assert [d.class_name for d in result.detections] == ["socket", "plug"]
    features = det.GetOutputPort("features").Eval(ctx)
    assert features.valid and features.time == 0.5
    np.testing.assert_allclose(features.pixels, [[340, 170]], atol=1e-3)  # the plug's box centre
    assert features.confidence == pytest.approx(0.8)


# --- cameras --------------------------------------------------------------------------------------------


def test_sim_camera_renders_where_the_pinhole_says():
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlant(MultibodyPlantConfig(time_step=0.0), builder)
    points = [(0.05, -0.03, 0.6), (0.0, 0.0, 0.5), (-0.1, 0.07, 0.8)]
    for p in points:
        plant.RegisterVisualGeometry(
            plant.world_body(), RigidTransform(p), Cylinder(0.01, 0.001), str(p), np.array([1, 0, 0, 1.0])
        )
    plant.Finalize()
    config = SimCameraConfig(fps=20)
    rgb, stamp = add_sim_camera(builder, plant, scene_graph, config)
    builder.ExportOutput(rgb, "rgb")
    builder.ExportOutput(stamp, "time")
    diagram = builder.Build()
    sim = Simulator(diagram)
    sim.AdvanceTo(0.06)
    ctx = sim.get_context()
    assert diagram.GetOutputPort("time").Eval(ctx)[0] == pytest.approx(0.05)  # the last frame at 20 fps
    a = image_to_rgb(diagram.GetOutputPort("rgb").Eval(ctx)).astype(int)
    mask = ((a[:, :, 0] > 128) & (a[:, :, 1] < 100)).astype(np.uint8)
    _, _, _, centroids = cv2.connectedComponentsWithStats(mask)
    expected = config.intrinsics().project(np.array(points))
    found = centroids[1:]
    for e in expected:
        assert np.min(np.linalg.norm(found - e, axis=1)) < 1.0


def test_sim_camera_noise_is_seeded():
    from systems.image_noise import ImageNoise

    noise = ImageNoise(5.0, seed=3)
    ctx = noise.CreateDefaultContext()
    noise.GetInputPort("rgb_image").FixValue(ctx, rgb_to_image(np.full((20, 30, 3), 100, np.uint8)))
    noise.GetInputPort("image_time").FixValue(ctx, [0.1])
    a = image_to_rgb(noise.get_output_port().Eval(ctx)).astype(float)
    assert 4.0 < a.std() < 6.0 and abs(a.mean() - 100) < 1.0
    again = ImageNoise(5.0, seed=3)
    ctx2 = again.CreateDefaultContext()
    again.GetInputPort("rgb_image").FixValue(ctx2, rgb_to_image(np.full((20, 30, 3), 100, np.uint8)))
    again.GetInputPort("image_time").FixValue(ctx2, [0.1])
    np.testing.assert_array_equal(image_to_rgb(again.get_output_port().Eval(ctx2)), a)  # reproducible
    again.GetInputPort("image_time").FixValue(ctx2, [0.2])
    assert np.any(image_to_rgb(again.get_output_port().Eval(ctx2)) != a)  # a new frame, new noise


@pytest.fixture
def video_file(tmp_path):
    path = tmp_path / "dot.avi"
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), 50, (160, 120))
    for k in range(15):
        writer.write(cv2.cvtColor(spot_image([(40 + 5 * k, 60)]), cv2.COLOR_RGB2BGR))
    writer.release()
    return path


def test_opencv_camera_plays_a_video_file(video_file):
    with OpenCvCamera(str(video_file)) as cam:
        deadline = time.monotonic() + 5
        while cam.status != "ended" and time.monotonic() < deadline:
            time.sleep(0.02)
        frame = cam.latest()
    assert frame is not None and frame.rgb.shape == (120, 160, 3) and frame.sequence == 15
    dot = detect_laser_dot(frame.rgb)
    assert dot.valid and abs(dot.center[0] - (40 + 5 * 14)) < 1.5  # MJPG blurs a little


def test_missing_camera_is_a_clear_error(tmp_path):
    with pytest.raises(CameraError, match="cannot open camera source"):
        OpenCvCamera(str(tmp_path / "nothing.avi")).start()


def test_camera_source_system_flags_a_dropped_stream(video_file):
    cam = OpenCvCamera(str(video_file)).start()
    source = CameraSource(cam, period=0.02, max_age=0.1)
    ctx = source.CreateDefaultContext()
    sim = Simulator(source, ctx)
    sim.set_target_realtime_rate(1.0)
    sim.AdvanceTo(0.2)
    assert source.GetOutputPort("status").Eval(ctx)[0] == 1.0
    assert source.GetOutputPort("rgb_image").Eval(ctx).width() == 160
    stamp = source.GetOutputPort("image_time").Eval(ctx)[0]
    assert 0.0 <= stamp <= ctx.get_time() + 0.05
    sim.AdvanceTo(0.8)  # the 15-frame file ended after 0.3 s: the stream is stale, the diagram runs on
    assert source.GetOutputPort("status").Eval(ctx)[0] == 0.0
    cam.stop()


def test_eye_in_hand_camera_rides_on_the_tip():
    from ckm_drake.kinematics import Coordinates, forward_kinematics
    from ckm_drake.params import RobotParams
    from ckm_drake.plant import PlantParams
    from diagrams.stations.sim import make_sim_station

    config = SimCameraConfig(parent_frame="camera", fps=10)
    station, ckm = make_sim_station(RobotParams(), PlantParams(mode="kinematic"), camera=config)
    ctx = station.CreateDefaultContext()
    u = np.array([2.0, -1.0, 1.0, 1.5, -2.0, 0.5])
    station.GetInputPort("robot.bending_command").FixValue(ctx, u)
    sensor = station.GetSubsystemByName("camera0.sensor")
    X_WC = sensor.body_pose_in_world_output_port().Eval(sensor.GetMyContextFromRoot(ctx))
    X_WT = station.GetOutputPort("truth.X_WT").Eval(ctx)
    X_TC = ckm.plant.GetFrameByName("camera").GetFixedPoseInBodyFrame()
    np.testing.assert_allclose(X_WC.GetAsMatrix4(), (X_WT @ X_TC).GetAsMatrix4(), atol=1e-12)
    # and the tip is where the jointed model puts it, close to constant curvature
    cc = forward_kinematics(RobotParams(), u, Coordinates.BENDING)[:3, 3]
    assert np.linalg.norm(X_WT.translation() - cc) < 0.01


def test_the_d435i_depth_reads_a_wall_with_a_stereo_cameras_noise_and_range():
    from systems.d435i_depth import D435iDepth

    depth, unquantised = D435iDepth(1 / 30, 615.0, seed=3), D435iDepth(1 / 30, 615.0, seed=3, step=0)
    for z in (0.3, 0.5, 1.0):
        sigma = z * z * 0.08 / (615.0 * 0.05)  # Z^2 * subpixel / (f * baseline)
        reading = unquantised.sensor_depth(np.full((200, 300), z), time=0.1)
        assert abs(reading.mean() - z) < 5 * sigma / np.sqrt(reading.size)
        assert reading.std() == pytest.approx(sigma, rel=0.05)
        reading = depth.sensor_depth(np.full((200, 300), z), time=0.1)
        assert np.allclose(reading / 1e-3, np.round(reading / 1e-3), atol=1e-3)  # z16 millimetres
        assert abs(reading.mean() - z) < 1e-4
    near_far = depth.sensor_depth(np.array([0.1, 0.279, 0.281, 2.9, 3.1, np.inf]), time=0.0)
    assert near_far[[0, 1, 4, 5]].tolist() == [0, 0, 0, 0] and (near_far[[2, 3]] > 0).all()
    again = depth.sensor_depth(np.full((4, 4), 0.5), time=0.1)
    assert np.array_equal(again, depth.sensor_depth(np.full((4, 4), 0.5), time=0.1))
    assert not np.array_equal(again, depth.sensor_depth(np.full((4, 4), 0.5), time=0.2))


def test_the_d435i_depth_reading_is_the_formula_on_float32_arrays():
    """The compiled reading is, to the bit, Z + (k Z Z) n rounded to the step where Z is in range (0
    elsewhere: nearer, farther, NaN, infinite), written with numpy on float32 arrays, n the frame's
    draws."""
    from systems.d435i_depth import D435iDepth

    rng = np.random.default_rng(1)
    z = rng.uniform(0.0, 3.5, (48, 64)).astype(np.float32)
    z[rng.random(z.shape) < 0.05], z[rng.random(z.shape) < 0.05] = np.inf, np.nan
    z[0, :4] = [0.28, 3.0, -np.inf, 0.0]  # the range's ends are in it
    for step in (1e-3, 0.0):
        camera = D435iDepth(1 / 30, 220.0, seed=7, step=step, subpixel=0.3)
        for t in (0.0, 2.5):
            n = np.random.default_rng([7, int(round(t * 1e6))]).standard_normal(z.shape, dtype=np.float32)
            valid = np.isfinite(z) & (z >= 0.28) & (z <= 3.0)
            zv = np.where(valid, z, np.float32(0))
            k = 0.3 / (220.0 * 0.050)
            expected = zv + (k * zv * zv) * n
            if step:
                expected = np.round(expected / step) * step
            expected = np.where(valid, expected, np.float32(0))
            reading = camera.sensor_depth(z, t)
            assert reading.dtype == np.float32 and np.array_equal(reading, expected)
            buffer = np.full((48, 64, 1), -1.0, np.float32)  # an image's buffer, written in place
            assert np.array_equal(camera.sensor_depth(z, t, out=buffer[:, :, 0]), expected)
            assert np.array_equal(buffer[:, :, 0], expected)
            assert reading[0, 0] > 0 and reading[0, 1] > 0 and not reading[0, 2:4].any()
    with pytest.raises(ValueError, match="allowed: contiguous float32"):
        camera.sensor_depth(z, 0.0, out=np.zeros((64, 48), np.float32).T)  # writes would be lost


def test_the_depth_stream_is_aligned_with_the_colour_stream():
    """A box's edge lies on the same pixel column in both images, and its depth is the true distance."""
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlant(MultibodyPlantConfig(time_step=0.0), builder)
    plant.RegisterVisualGeometry(
        plant.world_body(), RigidTransform([0.05, 0, 0.5]), Box(0.1, 0.4, 0.01), "wall", [0.9, 0.9, 0.9, 1]
    )
    plant.Finalize()
    config = SimCameraConfig(depth=True, depth_min_range=0.2)
    rgb, _, depth = add_sim_camera(builder, plant, scene_graph, config)
    builder.ExportOutput(rgb, "rgb")
    builder.ExportOutput(depth, "depth")
    diagram = builder.Build()
    simulator = Simulator(diagram)
    simulator.AdvanceTo(0.01)
    context = simulator.get_context()
    colour = diagram.GetOutputPort("rgb").Eval(context).data[:, :, :3].astype(int)
    z = diagram.GetOutputPort("depth").Eval(context).data[:, :, 0]
    row = config.height // 2
    lit = np.abs(colour[row] - colour[0, 0]).sum(1) > 30  # not the background
    has_depth = z[row] > 0
    assert lit.sum() > 50 and np.array_equal(lit, has_depth)
    face = 0.5 - 0.005
    assert np.median(z[row][has_depth]) == pytest.approx(face, abs=2e-3)
    # The left edge at x = 0: the principal point's column.
    assert abs(np.argmax(has_depth) - config.intrinsics().cx) <= 1


def test_the_station_s_camera_takes_no_image_of_either_stream_while_not_enabled():
    from ckm_drake.params import RobotParams
    from ckm_drake.plant import PlantParams
    from diagrams.stations.sim import make_sim_station

    config = SimCameraConfig(parent_frame="camera", fps=10, depth=True)
    station, _ = make_sim_station(RobotParams(), PlantParams(mode="kinematic"), camera=config)
    simulator = Simulator(station)
    ctx = simulator.get_mutable_context()
    station.GetInputPort("robot.bending_command").FixValue(ctx, np.zeros(6))
    depth = station.GetSubsystemByName("camera0.depth")

    def taken():
        colour = station.GetOutputPort("camera0.image_time").Eval(ctx)[0]
        return colour, depth.GetOutputPort("image_time").Eval(depth.GetMyContextFromRoot(ctx))[0]

    station.GetInputPort("camera0.enabled").FixValue(ctx, [0.0])
    simulator.AdvanceTo(0.25)
    assert taken() == (-1.0, -1.0)  # nothing taken yet
    assert station.GetOutputPort("camera0.depth_image").Eval(ctx).width() == 0
    station.GetInputPort("camera0.enabled").FixValue(ctx, [1.0])
    simulator.AdvanceTo(0.35)
    assert taken() == pytest.approx((0.3, 0.3))
    assert station.GetOutputPort("camera0.depth_image").Eval(ctx).width() == config.width
    station.GetInputPort("camera0.enabled").FixValue(ctx, [0.0])
    simulator.AdvanceTo(0.65)
    assert taken() == pytest.approx((0.3, 0.3))  # the last images held


def test_the_yolo_detector_does_not_detect_an_image_it_has_detected(known_onnx):
    model = YoloModel(known_onnx, ["socket", "plug"], input_size=320, score_threshold=0.5)
    stamps = []
    detect = model.detect
    model.detect = lambda rgb: stamps.append(ctx.get_time()) or detect(rgb)
    det = YoloDetector(model, "plug", period=0.05)
    ctx = det.CreateDefaultContext()
    det.GetInputPort("rgb_image").FixValue(ctx, rgb_to_image(np.full((480, 640, 3), 128, np.uint8)))
    det.GetInputPort("image_time").FixValue(ctx, [0.5])
    sim = Simulator(det, ctx)
    sim.AdvanceTo(0.33)  # seven updates, one image
    assert stamps == [0.0]
    assert det.GetOutputPort("detections").Eval(ctx).image_time == 0.5
    det.GetInputPort("image_time").FixValue(ctx, [0.6])  # a new image
    sim.AdvanceTo(0.43)
    assert stamps == pytest.approx([0.0, 0.35])
    assert det.GetOutputPort("features").Eval(ctx).time == 0.6


def test_image_conversions_round_trip_and_keep_an_empty_image_empty():
    rgb = np.random.default_rng(0).integers(0, 256, (4, 5, 3), dtype=np.uint8)
    image = rgb_to_image(rgb)
    assert (image.data[:, :, 3] == 255).all()
    back = image_to_rgb(image)
    assert back.shape == (4, 5, 3) and back.dtype == np.uint8 and np.array_equal(back, rgb)
    back[0, 0] = 0
    assert np.array_equal(image.data[0, 0, :3], rgb[0, 0])  # a copy, not a view
    from pydrake.systems.sensors import ImageRgba8U

    assert image_to_rgb(ImageRgba8U()).shape == (0, 0, 3)  # a camera before its first frame
