"""The tracking point inside a receptacle's box: the midpoint of its slots, against the pinhole
projection of the receptacle frame's origin on rendered images."""

import numpy as np
import pytest
from pydrake.math import RigidTransform

from ckm_drake.socket_plug import SocketLook
from ckm_drake.tool_mask import distance_to
from ckm_drake.tracking_point import find_slots
from diagrams.experiments.detector.dataset import (
    DatasetConfig,
    _look_at,
    boxes_from_labels,
    build_scene,
    render,
)

WHITE = SocketLook(layout="single", plate_rgba=[0.93, 0.91, 0.85, 1], receptacle_rgba=[0.95, 0.93, 0.88, 1])


def _view(tmp_path, k, distance, tilt_deg, roll, plug=None):
    rng = np.random.default_rng(k)
    scene = build_scene(rng, DatasetConfig(), WHITE, tmp_path, f"v{k}")
    context = scene.diagram.CreateDefaultContext()
    tilt, heading = np.radians(tilt_deg), 1.3 * k
    p = distance * np.array([np.sin(tilt) * np.cos(heading), np.sin(tilt) * np.sin(heading), np.cos(tilt)])
    X_WC = _look_at(p, [0.005, -0.003, 0.0], roll)
    hidden = [RigidTransform([0, 0, -2.0])] * len(scene.distractors)
    rgb, label = render(scene, context, X_WC, plug or RigidTransform([0, 0, -1.0]), hidden)
    ((_, x, y, w, h),) = boxes_from_labels(label, {int(b.index()): 0 for b in scene.receptacle_bodies})
    box = [(x - w / 2) * 640, (y - h / 2) * 480, (x + w / 2) * 640, (y + h / 2) * 480]
    p_C = X_WC.inverse() @ np.zeros(3)  # the receptacle frame's origin, midway between the slots
    truth = np.array([615 * p_C[0] / p_C[2] + 319.5, 615 * p_C[1] / p_C[2] + 239.5])
    return rgb, box, truth


@pytest.mark.parametrize(
    "k, distance, tilt, roll",
    [(0, 0.2, 0, 0.0), (1, 0.3, 15, 0.3), (2, 0.45, 30, -0.3), (3, 0.6, 10, 0.0), (4, 0.35, 35, 0.2)],
)
def test_slot_midpoint_is_the_receptacle_origin(tmp_path, k, distance, tilt, roll):
    rgb, box, truth = _view(tmp_path, k, distance, tilt, roll)
    pair = find_slots(rgb, box)
    assert pair is not None
    assert np.linalg.norm(pair.point - truth) < 1.0  # sub-pixel to a pixel; a box centre is off by several
    if tilt == 0:
        assert pair.spacing == pytest.approx(615 * 0.0127 / distance, rel=0.05)  # 12.7 mm between the slots


def test_a_plug_in_the_socket_hides_the_slots(tmp_path):
    rgb, box, _ = _view(tmp_path, 5, 0.3, 0, 0.0, plug=RigidTransform())
    assert find_slots(rgb, box) is None


def test_no_slots_in_a_plain_patch():
    rgb = np.full((100, 100, 3), 180, np.uint8)
    assert find_slots(rgb, [10, 10, 90, 90]) is None
    rgb[40:60, 45:48] = 20  # one dark bar is not a pair
    assert find_slots(rgb, [10, 10, 90, 90]) is None


def test_the_tracker_keeps_a_socket_by_its_slots_when_yolo_misses_it():
    """Frame 1: YOLO's box and the slots. Frame 2: no box, the slots 6 px to the right: still tracked, the
    box moved with them. Frame 3: no box, no slots: lost. Then the camera rests: the same detections again
    measure nothing new; a new frame's do."""
    import cv2
    from pydrake.systems.analysis import Simulator
    from pydrake.systems.framework import DiagramBuilder

    from ckm_drake.images import rgb_to_image
    from ckm_drake.servo import CameraIntrinsics
    from ckm_drake.yolo import Detection
    from systems.target_tracker import TargetTracker
    from systems.yolo_detector import DetectionResult

    def face(shift: int, slots: bool = True) -> np.ndarray:
        rgb = np.full((480, 640, 3), 200, np.uint8)
        cv2.rectangle(rgb, (250 + shift, 180), (390 + shift, 340), (235, 232, 225), -1)
        if slots:
            for x in (285, 345):  # two slots 60 px apart, 8 x 40 px
                cv2.rectangle(rgb, (x + shift, 240), (x + 8 + shift, 280), (15, 15, 15), -1)
        return rgb

    builder = DiagramBuilder()
    tracker = builder.AddSystem(TargetTracker(CameraIntrinsics(), "socket", 0.032, period=0.1, offset=0.0))
    diagram = builder.Build()
    simulator = Simulator(diagram)
    context = tracker.GetMyMutableContextFromRoot(simulator.get_mutable_context())
    box = Detection(np.array([250.0, 180.0, 390.0, 340.0]), 0, "socket", 0.9)
    frames = [(face(0), (box,)), (face(6), ()), (face(6, slots=False), ())]
    found = []
    for k, (rgb, detections) in enumerate(frames):
        tracker.GetInputPort("rgb_image").FixValue(context, rgb_to_image(rgb))
        tracker.GetInputPort("detections").FixValue(context, DetectionResult(detections, 0.1 * k))
        simulator.AdvanceTo(0.1 * k + 0.05)
        found.append(tracker.GetOutputPort("target").Eval(context))
    assert found[0].valid and found[1].valid and not found[2].valid
    assert found[1].pixel - found[0].pixel == pytest.approx([6.0, 0.0], abs=0.05)
    assert found[1].box - found[0].box == pytest.approx([6.0, 0.0, 6.0, 0.0], abs=0.05)
    assert found[1].depth == pytest.approx(615.0 * 0.0127 / 60.0, rel=0.02)  # from the slots' spacing
    # The camera resting: the detections of the last measured image, with another image, change nothing.
    tracker.GetInputPort("rgb_image").FixValue(context, rgb_to_image(face(-6)))
    tracker.GetInputPort("detections").FixValue(context, DetectionResult((box,), 0.2))
    simulator.AdvanceTo(0.35)
    rested = tracker.GetOutputPort("target").Eval(context)
    assert not rested.valid and rested.time == 0.2  # the last measurement, not one of the new image
    tracker.GetInputPort("detections").FixValue(context, DetectionResult((box,), 0.3))
    simulator.AdvanceTo(0.45)
    moved = tracker.GetOutputPort("target").Eval(context).pixel - found[0].pixel
    assert moved == pytest.approx([-6.0, 0.0], abs=0.05)


def _two_slots(tool_right: int):
    """Two 40 x 10 px slots 60 px apart (centres (100, 70) and (100, 130)) on a light face, the tool's
    silhouette (x < tool_right) painted over as the tracker does; (image, distance to the tool)."""
    rgb = np.full((200, 200, 3), 200, np.uint8)
    for y in (70, 130):
        rgb[y - 5 : y + 5, 80:120] = 20
    tool = np.zeros((200, 200), bool)
    tool[:, :tool_right] = True
    rgb[tool] = 200
    return rgb, distance_to(tool)


def test_slots_cut_by_the_tool_are_measured_from_their_free_ends():
    """Whole slots beside the tool give the half length over the spacing (20 / 60); with it, slots whose
    left halves the tool hides give the true midpoint, though their centroids are 9 px off."""
    rgb, clear = _two_slots(tool_right=60)
    whole = find_slots(rgb, [40, 40, 160, 160], clear=clear)
    assert not whole.cut and whole.point == pytest.approx([99.5, 99.5], abs=0.2)
    assert whole.half_length == pytest.approx(20 / 60, abs=0.01)
    rgb, clear = _two_slots(tool_right=98)  # only x 98-119 of each slot left: centroids at 108.5
    cut = find_slots(rgb, [40, 40, 160, 160], clear=clear, half_length=whole.half_length)
    assert cut.cut and cut.spacing == pytest.approx(60, abs=0.5)
    assert cut.point == pytest.approx([99.5, 99.5], abs=0.5)
    assert find_slots(rgb, [40, 40, 160, 160]) is None  # without the tool's silhouette: two specks, no pair
    rgb, clear = _two_slots(tool_right=125)  # all hidden
    assert find_slots(rgb, [40, 40, 160, 160], clear=clear) is None


def test_a_slot_touching_the_tool_only_from_the_side_is_whole():
    """A speck of the tool's silhouette beside a whole slot's end (within 2.5 px of the blob, not of its
    end): the slot is measured by its centroid, not refused."""
    rgb = np.full((200, 200, 3), 200, np.uint8)
    for y in (70, 130):
        rgb[y - 5 : y + 5, 80:120] = 20
    tool = np.zeros((200, 200), bool)
    tool[:64, :80] = True  # ends one row above the upper slot, left of its end
    clear = distance_to(tool)
    pair = find_slots(rgb, [40, 40, 160, 160], clear=clear)
    assert pair is not None and not pair.cut
    assert pair.point == pytest.approx([99.5, 99.5], abs=0.2)


def _tool_scene(shift: int):
    """A light face with two 40 x 10 px slots 60 px apart (x 110-150, rows 70 and 130, moved ``shift`` px
    right), the tool dark at x < 82 where its nominal silhouette is x < 70; (image, depth [m]: 0 on the
    tool, nearer than the depth's range)."""
    rgb = np.full((480, 640, 3), 200, np.uint8)
    for y in (70, 130):
        rgb[y - 5 : y + 5, 110 + shift : 150 + shift] = 20
    rgb[:, :82] = 30
    depth = np.full((480, 640), 0.3, np.float32)
    depth[:, :82] = 0.0
    return rgb, depth


def test_the_tool_seen_in_depth_is_its_silhouette():
    from ckm_drake.tool_mask import tool_silhouette

    nominal = np.zeros((480, 640), bool)
    nominal[:, :70] = True
    _, depth = _tool_scene(0)
    depth[300:310, 300:310] = 0.0  # a hole far from the tool is not the tool
    tool = tool_silhouette(nominal, depth, band_px=24.0, grow_px=2)
    assert tool[:, :84].all() and not tool[:, 84:].any()
    assert tool_silhouette(nominal, depth[:, :320]) is None  # not this image's
    assert tool_silhouette(nominal, np.zeros_like(depth)) is None  # nothing in range around it


def test_the_tracker_paints_over_the_tool_as_the_depth_image_shows_it():
    """The tool reaches 12 px past its nominal silhouette. Frame 1: the slots whole; frame 2: 30 px left,
    their left ends under the tool. With the depth image the tracker measures them from their free ends
    with the half length frame 1 measured: the true midpoint. Without it the tool's unpainted strip joins
    both slots, and no pair is found."""
    from pydrake.systems.analysis import Simulator
    from pydrake.systems.framework import DiagramBuilder
    from pydrake.systems.sensors import ImageDepth32F

    from ckm_drake.images import rgb_to_image
    from ckm_drake.servo import CameraIntrinsics
    from ckm_drake.yolo import Detection
    from systems.target_tracker import TargetTracker
    from systems.yolo_detector import DetectionResult

    nominal = np.zeros((480, 640), bool)
    nominal[:, :70] = True
    found = {}
    for with_depth in (True, False):
        builder = DiagramBuilder()
        tracker = builder.AddSystem(
            TargetTracker(CameraIntrinsics(), "socket", 0.032, period=0.1, offset=0.0, mask=nominal)
        )
        simulator = Simulator(builder.Build())
        context = tracker.GetMyMutableContextFromRoot(simulator.get_mutable_context())
        box = Detection(np.array([60.0, 30.0, 200.0, 170.0]), 0, "socket", 0.9)
        for k, shift in enumerate((0, -30)):
            rgb, depth = _tool_scene(shift)
            tracker.GetInputPort("rgb_image").FixValue(context, rgb_to_image(rgb))
            if with_depth:
                image = ImageDepth32F(640, 480)
                image.mutable_data[:, :, 0] = depth
                tracker.GetInputPort("depth_image").FixValue(context, image)
            tracker.GetInputPort("detections").FixValue(context, DetectionResult((box,), 0.1 * k))
            simulator.AdvanceTo(0.1 * k + 0.05)
            found[with_depth, k] = tracker.GetOutputPort("target").Eval(context)
    assert found[True, 0].found and found[True, 0].pixel == pytest.approx([129.5, 99.5], abs=0.2)
    assert found[True, 1].found and found[True, 1].cut
    assert found[True, 1].pixel == pytest.approx([99.5, 99.5], abs=0.5)
    assert found[False, 0].found and not found[False, 1].found


def test_a_detection_is_used_once_and_later_frames_coast_on_the_slots():
    """YOLO on every other frame (or slower than the camera): its box is used on the first image at or after
    it; the next image, with the same result, is tracked by its slots inside that box moved with them, and
    each measurement carries its own image's time."""
    import cv2
    from pydrake.systems.analysis import Simulator

    from ckm_drake.images import rgb_to_image
    from ckm_drake.servo import CameraIntrinsics
    from ckm_drake.yolo import Detection
    from systems.target_tracker import TargetTracker
    from systems.yolo_detector import DetectionResult

    def face(shift: int) -> np.ndarray:
        rgb = np.full((480, 640, 3), 200, np.uint8)
        cv2.rectangle(rgb, (250 + shift, 180), (390 + shift, 340), (235, 232, 225), -1)
        for x in (285, 345):
            cv2.rectangle(rgb, (x + shift, 240), (x + 8 + shift, 280), (15, 15, 15), -1)
        return rgb

    tracker = TargetTracker(CameraIntrinsics(), "socket", 0.032, period=0.1, offset=0.0)
    simulator = Simulator(tracker)
    context = simulator.get_mutable_context()
    box = Detection(np.array([250.0, 180.0, 390.0, 340.0]), 0, "socket", 0.9)
    far = Detection(np.array([0.0, 0.0, 100.0, 100.0]), 0, "socket", 0.9)  # a box where no slots are
    frames = [(face(0), 0.0), (face(5), 0.0), (face(10), 0.0), (face(15), 0.3)]
    seen = []
    for k, (rgb, detected_at) in enumerate(frames):
        tracker.GetInputPort("rgb_image").FixValue(context, rgb_to_image(rgb))
        tracker.GetInputPort("image_time").FixValue(context, [0.1 * k])
        detections = (box,) if detected_at == 0.0 else (far,)
        tracker.GetInputPort("detections").FixValue(context, DetectionResult(detections, detected_at))
        simulator.AdvanceTo(0.1 * k + 0.05)
        seen.append(tracker.GetOutputPort("target").Eval(context))
    assert [m.time for m in seen] == pytest.approx([0.0, 0.1, 0.2, 0.3])
    assert all(m.valid and m.found for m in seen[:3])
    for k in (1, 2):  # coasting: moved with the slots, the box with them
        assert seen[k].pixel - seen[0].pixel == pytest.approx([5.0 * k, 0.0], abs=0.05)
        assert seen[k].box - seen[0].box == pytest.approx([5.0 * k, 0.0] * 2, abs=0.05)
    assert not seen[3].valid  # a new result is used as it is: its box holds no slots
