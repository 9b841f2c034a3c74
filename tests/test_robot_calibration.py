"""``ckm calibrate robot``: the fit's mathematics on views the equilibrium model makes, and the whole
simulated session (rendered board, the Drake plant of a robot unlike the model) recovering that robot."""

import json
from pathlib import Path

import numpy as np
import pytest

from ckm_drake import equilibrium
from ckm_drake import robot_calibration as rc
from ckm_drake.params import load_robot_params
from diagrams.calibration import robot_session as rs

UNLIKE = Path(__file__).parent / "data" / "robot_unlike.yaml"


def _synthetic_views(truth, X_TC, scenario, count, noise_px, seed):
    """Views of the board as the equilibrium of ``truth`` sees it, with pixel noise."""
    rng = np.random.default_rng(seed)
    camera = rs.opencv_camera(scenario.camera)
    X_WB, points = scenario.board.X_WB(), scenario.board.inner_corners()
    model = equilibrium.static_model(truth)
    views = []
    for k, sliders in enumerate(rs.plan(scenario, seed)[:count]):
        X_WT = equilibrium.solve(model, sliders).X_WT
        X_CB = np.linalg.inv(X_WT @ X_TC) @ X_WB
        uv = camera.project(points @ X_CB[:3, :3].T + X_CB[:3, 3])
        inside = np.all((uv > 0) & (uv < [scenario.camera.width, scenario.camera.height]), axis=1)
        noisy = uv[inside] + rng.normal(0.0, noise_px, (inside.sum(), 2))
        views.append(rc.BoardView(f"v{k}", sliders, noisy, points[inside], X_WT))
    return views


def test_the_fit_recovers_what_made_the_views_and_its_std_is_honest():
    scenario = rs.RobotCalibrationScenario()
    nominal = scenario.robot
    x_true = np.r_[2600.0, 0.14, np.linspace(-0.8e-3, 0.8e-3, 9)]
    truth = rc.with_parameters(nominal, x_true)
    X_TC0 = rs.X_TC(nominal, scenario.camera)
    X_TC_true = rc._pose(X_TC0, X_TC0[:3, 3] + [0.002, -0.001, 0.001], np.radians([0.5, -0.4, 0.3]))
    views = _synthetic_views(truth, X_TC_true, scenario, 24, 0.2, seed=3)
    camera = rs.opencv_camera(scenario.camera)
    model = rc.Model(nominal, camera, views, np.eye(4), X_TC0)
    model.X_WB0 = rc.initial_board_pose(model, camera)
    first = rc.fit(model, [0, 1, *range(11, 17)])
    fit = rc.fit(model, list(range(len(rc.NAMES))), first.x)
    assert fit.rms_px == pytest.approx(0.2, rel=0.15)  # the noise, and nothing else left
    z = (fit.x[:11] - x_true) / fit.std[:11]
    assert np.all(np.abs(z) < 4.5), z  # within its own standard deviations
    assert np.linalg.norm(fit.X_TC[:3, 3] - X_TC_true[:3, 3]) < 2e-4
    np.testing.assert_allclose(fit.X_WB, scenario.board.X_WB(), atol=5e-4)
    # the reprojection residuals are the camera's model: a corner on the optical axis projects to (cx, cy)
    assert np.allclose(camera.project(np.array([[0.0, 0.0, 0.5]])), [[camera.cx, camera.cy]])


def test_the_jacobian_matches_central_differences():
    scenario = rs.RobotCalibrationScenario()
    views = _synthetic_views(scenario.robot, rs.X_TC(scenario.robot, scenario.camera), scenario, 3, 0.0, 1)
    model = rc.Model(scenario.robot, rs.opencv_camera(scenario.camera), views, scenario.board.X_WB(),
                     rs.X_TC(scenario.robot, scenario.camera))  # fmt: skip
    x = model.initial()
    tips = model.tips(x)
    r0 = model.residuals(x, tips)
    assert np.abs(r0).max() < 1e-6  # the model's own views are explained exactly
    free = [0, 1, 5, 12, 15, 18, 21]
    J = model.jacobian(x, free, r0, tips)
    for column, i in enumerate(free):
        h = np.zeros_like(x)
        h[i] = 10 * rc.STEPS[i]
        central = (model.residuals(x + h) - model.residuals(x - h)) / (2 * h[i])
        np.testing.assert_allclose(J[:, column], central, atol=1e-3 * np.abs(central).max() + 1e-9)


def test_the_poses_are_within_the_limits_and_let_cables_out():
    scenario = rs.RobotCalibrationScenario()
    robot = scenario.robot
    poses = rs.plan(scenario, 0)
    assert len(poses) == scenario.poses
    assert np.all(np.abs(np.array(poses) - robot.sliders.home) <= robot.sliders.travel)
    tensions = [equilibrium.solve(equilibrium.static_model(robot), s).tensions for s in poses]
    assert sum(t.min() == 0.0 for t in tensions) >= 5  # some cable slack: the home offsets seen absolutely


def test_calibrate_robot_simulated_recovers_an_unlike_robot_and_refits_from_its_log(run_cli, tmp_path):
    out = tmp_path / "fitted.yaml"
    status, text, err = run_cli("calibrate", "robot", "--simulate", "--plant-robot", UNLIKE, "--poses", 24,
                                "--out", out, "--json", tmp_path / "fit.json")  # fmt: skip
    assert status == 0, err
    report = json.loads((tmp_path / "fit.json").read_text())
    truth = load_robot_params(UNLIKE)
    p = report["parameters"]
    assert p["spring_rate"]["fitted"] == pytest.approx(truth.physical.spring_rate, rel=0.05)
    assert p["payload_mass"]["fitted"] == pytest.approx(truth.physical.payload_mass, rel=0.05)
    homes = [p[f"home_offsets[{k}]"]["fitted"] for k in range(9)]
    np.testing.assert_allclose(homes, truth.sliders.home_offsets, atol=2e-4)
    X_TC_true = rs.X_TC(truth, rs.RobotCalibrationScenario().camera)
    X_TC = np.array(p["camera.X_TC"]["fitted"])
    assert np.linalg.norm(X_TC[:3, 3] - X_TC_true[:3, 3]) < 1e-3
    angle = np.degrees(np.arccos(np.clip((np.trace(X_TC[:3, :3].T @ X_TC_true[:3, :3]) - 1) / 2, -1, 1)))
    assert angle < 0.5
    assert report["tip_error_mm"]["after"]["rms"] <= 3.0
    assert report["tip_error_mm"]["before"]["rms"] > 10.0  # the model as described was far off
    fitted = load_robot_params(out)  # a robot description every command takes
    assert fitted.physical.spring_rate == pytest.approx(p["spring_rate"]["fitted"])
    # the same fit from the session's log, without the robot
    log = out.with_suffix(".mcap")
    status, _, err = run_cli("calibrate", "robot", "--log", log, "--out", out,
                             "--json", tmp_path / "again.json")  # fmt: skip
    assert status == 0, err
    (earlier,) = tmp_path.glob("earlier-*")  # the first fit moved aside, not overwritten; the log stays
    assert (earlier / "fitted.yaml").is_file() and log.is_file()
    again = json.loads((tmp_path / "again.json").read_text())
    assert again["parameters"]["spring_rate"]["fitted"] == pytest.approx(p["spring_rate"]["fitted"], rel=1e-9)
    assert again["tip_error_mm"] == report["tip_error_mm"]
    assert out.read_text().startswith(f"# ckm calibrate robot: fitted from the log {log}")


@pytest.mark.parametrize(
    ("argv", "words"),
    [
        (["--simulate", "--poses", "3"], "--poses"),
        (["--simulate", "--port", "emulator"], "exactly one"),
        ([], "exactly one"),
        (["--simulate", "--plant-robot", "/nonexistent.yaml"], "--plant-robot"),
        (["--port", "emulator", "--plant-robot", str(UNLIKE)], "--plant-robot"),
        (["--log", "/nonexistent.mcap"], "--log"),
    ],
)
def test_bad_input_is_one_line_before_any_work(run_cli, tmp_path, argv, words):
    out = tmp_path / "fitted.yaml"
    out.write_text("earlier")
    status, _, err = run_cli("calibrate", "robot", *argv, "--out", out)
    assert status == 2
    assert words in err and len(err.strip().splitlines()) == 1
    assert out.read_text() == "earlier"


def test_a_board_out_of_sight_is_exit_1_saying_what_was_seen(run_cli, tmp_path):
    scenario = tmp_path / "behind.yaml"
    scenario.write_text("board:\n  centre: [-0.75, 0.0, 0.45]\n  facing: [-1.0, 0.0, 0.0]\n")
    status, _, err = run_cli("calibrate", "robot", "--simulate", "--scenario", scenario, "--out",
                             tmp_path / "fitted.yaml")  # fmt: skip
    assert status == 1
    assert "see the board" in err
    assert not (tmp_path / "fitted.yaml").exists()


def test_experiments_take_a_plant_robot_in_simulation_only(run_cli, tmp_path):
    status, _, err = run_cli("heart", "--plant-robot", tmp_path / "none.yaml", "--out", tmp_path)
    assert status == 2 and "--plant-robot" in err
    hardware = ["--hardware", "--port", "emulator", "--camera", "0"]
    status, _, err = run_cli("heart", *hardware, "--plant-robot", UNLIKE, "--out", tmp_path)
    assert status == 2 and "only in simulation" in err


def test_a_dry_run_on_the_emulator_homes_visits_every_pose_logs_them_and_disables(tmp_path):
    """``--port emulator`` with a video that shows no board: the tables are homed, every pose is visited and
    logged, the fit is refused as exit 1 naming what was seen, and the robot is disabled after the last
    set-point, with no emulator left behind."""
    import subprocess
    import sys

    import cv2

    from ckm_drake.flight_log.reader import FlightLog

    video = tmp_path / "wall.avi"
    writer = cv2.VideoWriter(str(video), cv2.VideoWriter_fourcc(*"MJPG"), 30, (640, 480))
    for _ in range(40 * 30):  # 40 s: a video that ends is a lost camera
        writer.write(np.full((480, 640, 3), 180, np.uint8))
    writer.release()
    scenario = tmp_path / "quick.yaml"
    scenario.write_text("settle: 0.2\nslider_rate: 0.05\n")
    out = tmp_path / "fitted.yaml"
    r = subprocess.run(
        [sys.executable, "-m", "diagrams.cli", "calibrate", "robot", "--port", "emulator",
         "--camera", str(video), "--poses", "8", "--scenario", str(scenario), "--out", str(out)],
        capture_output=True, text=True, timeout=180,
    )  # fmt: skip
    assert r.returncode == 1, r.stderr
    assert "never seen" in r.stderr and "0, 0, 0, 0, 0, 0, 0, 0" in r.stderr
    assert not out.exists()
    log = FlightLog(out.with_suffix(".mcap"))
    views = log.json(rs.VIEW)
    assert [v["index"] for v in views] == list(range(8))
    assert "X_WT_true" not in views[0]  # no truth on the hardware
    from diagrams.scenario_yaml import load_typed

    _, logged = rs.records_from_log(out.with_suffix(".mcap"))  # a refit takes the session's own scenario
    assert load_typed(rs.RobotCalibrationScenario, text=logged).settle == 0.2
    np.testing.assert_allclose(views[-1]["sliders"], views[-1]["set_points"], atol=2e-4)  # it got there
    teensy = (tmp_path / "teensy.log").read_text()
    assert "HOME" in teensy
    assert teensy.rfind("DISABLE") > teensy.rfind("SETPOINT")
    assert (
        "emulator_process" not in subprocess.run(["ps", "-eo", "args"], capture_output=True, text=True).stdout
    )


def test_ckm_config_calibrate_robot_reads_back_as_the_default_session():
    from diagrams.commands.config import default_yaml
    from diagrams.scenario_yaml import load_typed

    text = default_yaml("calibrate-robot")
    assert "# Allowed: 8 to 500." in text  # the poses' range, beside the field
    assert load_typed(rs.RobotCalibrationScenario, text=text) == rs.RobotCalibrationScenario()
