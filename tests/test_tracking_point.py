"""The tracking point inside a receptacle's box: the midpoint of its slots, against the pinhole
projection of the receptacle frame's origin on rendered images."""

import numpy as np
import pytest
from pydrake.math import RigidTransform

from ckm_drake.socket_plug import SocketLook
from ckm_drake.tracking_point import find_slots
from diagrams.dataset import DatasetConfig, _look_at, boxes_from_labels, build_scene, render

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
