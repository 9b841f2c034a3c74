"""``ckm calibrate camera``: intrinsics recovered from views of a board, projected by a pinhole camera of our
own and rendered by the simulator through a camera of known intrinsics; the refusals; the camera YAML a
scenario takes."""

import json
import subprocess
import sys

import cv2
import numpy as np
import pytest
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix

from ckm_drake.camera_calibration import Board, CalibrationError, calibrate, project_board

K_TRUE = np.array([[615.0, 0.0, 321.3], [0.0, 612.0, 238.7], [0.0, 0.0, 1.0]])


def ckm(*args):
    return subprocess.run(
        [sys.executable, "-m", "diagrams.cli", *map(str, args)], capture_output=True, text=True, timeout=300
    )


def board_poses(board: Board, n: int, seed: int, tilt_deg: float = 35.0) -> list[RigidTransform]:
    """The board's frame in the camera's: 0.35-0.55 m away, tilted up to ``tilt_deg`` about x and y, its
    centre near the optical axis."""
    rng = np.random.default_rng(seed)
    w, h = board.size_m
    poses = []
    for _ in range(n):
        tilt = np.radians(
            [rng.uniform(-tilt_deg, tilt_deg), rng.uniform(-tilt_deg, tilt_deg), rng.uniform(-15, 15)]
        )
        R = RotationMatrix(RollPitchYaw(tilt))
        centre = [rng.uniform(-0.05, 0.05), rng.uniform(-0.04, 0.04), rng.uniform(0.35, 0.55)]
        poses.append(RigidTransform(R, np.array(centre) - R.matrix() @ [w / 2, h / 2, 0.0]))
    return poses


def projected_views(board: Board, poses, noise: float = 2.0, seed: int = 0):
    rng = np.random.default_rng(seed)
    views = []
    for k, X in enumerate(poses):
        image = project_board(board, K_TRUE, X.rotation().matrix(), X.translation(), (640, 480))
        image = np.clip(image + rng.normal(0.0, noise, image.shape), 0, 255).astype(np.uint8)
        views.append((f"view{k:02d}", image))
    return views


def assert_recovers(c, fx, fy, cx, cy):
    assert c.fx == pytest.approx(fx, rel=0.005) and c.fy == pytest.approx(fy, rel=0.005)
    assert abs(c.cx - cx) < 1.0 and abs(c.cy - cy) < 1.0


@pytest.mark.parametrize("kind", ["charuco", "chessboard"])
def test_views_projected_by_a_camera_of_our_own_give_its_intrinsics(kind):
    board = Board(kind=kind)
    c = calibrate(projected_views(board, board_poses(board, 20, seed=1)), board)
    assert_recovers(c, 615.0, 612.0, 321.3, 238.7)
    assert c.rms_reprojection_px < 0.3 and np.abs(c.distortion).max() < 0.05  # a camera without distortion
    assert all(v["used"] and v["rms_px"] < 0.5 for v in c.views) and (c.width, c.height) == (640, 480)


@pytest.fixture(scope="module")
def rendered(tmp_path_factory):
    """20 views of the default board rendered by the simulator (VTK, the camera's 2 levels of noise) through
    a camera of known intrinsics, saved as PNG files; and that camera."""
    from diagrams.calibration.board_views import render_board_views
    from systems.sim_camera import SimCameraConfig

    board = Board()
    camera = SimCameraConfig(fx=615.0, fy=612.0, cx=321.8, cy=239.2, noise_std=2.0, seed=3)
    folder = tmp_path_factory.mktemp("views")
    for name, rgb in render_board_views(board, camera, board_poses(board, 20, seed=1)):
        cv2.imwrite(str(folder / f"{name}.png"), cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))
    return folder, camera


def test_the_command_recovers_rendered_intrinsics_and_writes_a_camera_a_scenario_takes(rendered, tmp_path):
    folder, camera = rendered
    out = tmp_path / "camera.yaml"
    r = ckm("calibrate", "camera", "--images", folder, "--out", out, "--json")
    assert r.returncode == 0, r.stderr
    c = json.loads(r.stdout)
    truth = camera.intrinsics()  # OpenCV's convention, as the calibration's
    assert c["fx"] == pytest.approx(truth.fx, rel=0.005) and c["fy"] == pytest.approx(truth.fy, rel=0.005)
    assert abs(c["cx"] - truth.cx) < 1.0 and abs(c["cy"] - truth.cy) < 1.0
    assert len(c["distortion"]) == 5 and 0 < c["rms_reprojection_px"] < 0.5
    assert sum(v["used"] for v in c["views"]) == 20
    from diagrams.experiments.plug.scenario import PlugScenario
    from diagrams.scenario_yaml import load_typed

    scenario = load_typed(PlugScenario, out)  # the scenario takes the file as it is
    used = scenario.camera.intrinsics()
    assert (used.fx, used.fy) == pytest.approx((c["fx"], c["fy"]), abs=1e-3)
    assert (used.cx, used.cy) == pytest.approx((c["cx"], c["cy"]), abs=1e-3)
    assert scenario.camera.depth  # the rest of the plug camera stands


def test_the_board_to_print_is_the_one_it_finds(tmp_path):
    r = ckm("calibrate", "camera", "--write-board", tmp_path / "board.png")
    assert r.returncode == 0, r.stderr
    assert "print it at 270 x 180 mm of squares" in r.stdout
    picture = cv2.imread(str(tmp_path / "board.png"), cv2.IMREAD_GRAYSCALE)
    found = Board().detect(picture)
    assert found is not None and len(found[0]) == 8 * 5  # every inner corner


@pytest.mark.parametrize("kind", ["few", "alike", "no_folder", "bad_size", "marker_past_square"])
def test_bad_views_are_refused_in_one_line(kind, tmp_path):
    board = Board()
    if kind == "few":
        poses = board_poses(board, 5, seed=2)
    else:  # the same attitude, moved about: focal length and distance are confounded
        poses = [
            RigidTransform(RotationMatrix(RollPitchYaw(0.1, -0.1, 0.0)), X.translation())
            for X in board_poses(board, 12, seed=3)
        ]
    folder = tmp_path / "views"
    folder.mkdir()
    for name, image in projected_views(board, poses):
        cv2.imwrite(str(folder / f"{name}.png"), image)
    args = {"few": ["--images", folder], "alike": ["--images", folder],
            "no_folder": ["--images", tmp_path / "none"],
            "bad_size": ["--images", folder, "--board-size", "9by6"],
            "marker_past_square": ["--images", folder, "--square", "0.02"]}[kind]  # fmt: skip
    r = ckm("calibrate", "camera", *args, "--out", tmp_path / "camera.yaml")
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1, r.stderr
    word = {"few": "found in 5 of 5 views; at least 10 needed", "alike": "attitudes differ by",
            "no_folder": "no such folder", "bad_size": "--board-size 9by6",
            "marker_past_square": "--marker: board marker 0.022 m"}[kind]  # fmt: skip
    assert word in r.stderr and not (tmp_path / "camera.yaml").exists()


def test_calibrate_refuses_views_of_different_sizes():
    board = Board()
    views = projected_views(board, board_poses(board, 2, seed=4))
    views[1] = (views[1][0], cv2.resize(views[1][1], (320, 240)))
    with pytest.raises(CalibrationError, match="320 x 240 px; the first was 640 x 480 px"):
        calibrate(views, board)


def test_views_taken_from_a_live_camera(tmp_path):
    """``--camera SRC`` takes a view whenever the board is found (``--every`` s apart): here a video file
    played at its own rate as a live camera is."""
    board = Board()
    video = tmp_path / "board.avi"
    writer = cv2.VideoWriter(str(video), cv2.VideoWriter_fourcc(*"MJPG"), 10, (640, 480))
    for _, image in projected_views(board, board_poses(board, 16, seed=5)):
        writer.write(cv2.cvtColor(image, cv2.COLOR_GRAY2BGR))
    writer.release()
    r = ckm("calibrate", "camera", "--camera", video, "--views", "14", "--every", "0.05", "--duration", "10",
            "--out", tmp_path / "camera.yaml", "--json")  # fmt: skip
    assert r.returncode == 0, r.stderr
    c = json.loads(r.stdout)
    assert sum(v["used"] for v in c["views"]) >= 10
    assert c["fx"] == pytest.approx(615.0, rel=0.01) and abs(c["cx"] - 321.3) < 2.0  # MJPG's blocks
