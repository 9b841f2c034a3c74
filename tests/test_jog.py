"""``ckm jog``: Meshcat sliders move the robot through the experiments' command chain; the robot is
disabled when the jog ends, also on a signal; both emulator devices."""

import json
import signal
import subprocess
import sys
import threading
import time

import numpy as np
import pytest
from conftest import all_gone, descendants, signal_and_wait, teensy_emulator

from ckm_drake.kinematics import bending_to_arc_config
from ckm_drake.params import RobotParams
from hardware_interface.protocol import Command


def ckm_command(tmp_path, *args):
    return [sys.executable, "-m", "diagrams.cli", "jog", "--port", "emulator", "--out", str(tmp_path), *args]


@pytest.fixture
def session(tmp_path):
    """The Python emulator on a thread and a homed link to it, as the hardware session opens them."""
    from diagrams.stations.session import Hardware, warm_up
    from hardware_interface.teensy_emulator import PtyEmulator
    from hardware_interface.teensy_link import TeensyLink

    warm_up()  # as the session does: no compile inside the jog's run (the watchdog would stop it)
    emu = PtyEmulator(str(tmp_path / "teensy"))
    threading.Thread(target=emu.serve, kwargs={"duration": 30.0}, daemon=True).start()
    link = TeensyLink(emu.link_path, log_path=tmp_path / "link.log")
    link.command(Command.CLEAR_FAULT)
    link.home()
    yield emu, Hardware(link, None)
    link.close()
    emu.stop()


def _jog(hardware, by, command, seconds):
    from pydrake.geometry import Meshcat

    from diagrams import runner
    from diagrams.jog import build_jog

    diagram = build_jog(RobotParams(), hardware.link, by, Meshcat())
    simulator = runner.make_simulator(diagram, on_hardware=True)
    context = simulator.get_mutable_context()
    diagram.GetInputPort("command").FixValue(context, command)
    with hardware.armed():
        runner.advance(simulator, diagram, seconds)
    return diagram.GetOutputPort("slider_status").Eval(context)


def test_a_module_bent_by_its_slider_moves_the_tables_the_cable_mapper_says(session):
    from systems.cable_mapper import CableMapper

    emu, hardware = session
    robot = RobotParams()
    bending = np.array([1.5, -0.8, 0.0, 0.0, 0.0, 0.0])  # CKM1 bent [1/m]
    arc = bending_to_arc_config(robot, bending)
    status = _jog(hardware, "bending", arc, 1.5)
    expected = CableMapper(robot).ideal_setpoints(arc)
    assert np.abs(expected - robot.sliders.home).max() > 1e-3  # the tables do move
    np.testing.assert_allclose(emu.device.positions, expected, atol=2e-5)  # float32 on the wire
    np.testing.assert_allclose(status, expected, atol=2e-5)
    assert not emu.device.enabled  # disabled when the jog ended


def test_a_slider_past_its_travel_stops_at_its_end(session):
    emu, hardware = session
    sliders = RobotParams().sliders
    targets = np.array(sliders.home, float)
    targets[0] += 1.0  # a metre: far past the travel
    targets[4] -= 0.004
    _jog(hardware, "slider", targets, 2.5)  # 30 mm of travel at the jog's 20 mm/s
    assert emu.device.positions[0] == pytest.approx(sliders.upper[0], abs=2e-5)
    assert emu.device.positions[4] == pytest.approx(targets[4], abs=2e-5) and not emu.device.faults


@pytest.mark.parametrize("device", ["python", "firmware"])
def test_the_command_jogs_then_disables(device, tmp_path):
    r = subprocess.run(ckm_command(tmp_path, "--device", device, "--parked", "--duration", "1", "--json"),
                       capture_output=True, text=True, timeout=120)  # fmt: skip
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert out["by"] == "bending" and np.allclose(
        out["slider_status_m"], RobotParams().sliders.home, atol=1e-6
    )
    log = (tmp_path / "teensy.log").read_text()
    assert log.count(" tx SETPOINT ") > 50 and log.rfind("DISABLE") > log.rfind(" tx SETPOINT ")


def test_a_signal_ends_the_jog_with_the_robot_disabled(tmp_path):
    proc = subprocess.Popen(ckm_command(tmp_path), start_new_session=True, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)  # fmt: skip
    log = tmp_path / "teensy.log"
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and not (log.exists() and log.read_text().count(" tx SETPOINT ") > 20):
        time.sleep(0.2)
    helpers = descendants(proc.pid)  # the emulator
    err = signal_and_wait(proc)
    assert proc.returncode == 128 + signal.SIGTERM, err
    text = log.read_text()
    assert text.rfind("DISABLE") > text.rfind(" tx SETPOINT ") and helpers and all_gone(helpers)


def test_a_bad_port_is_refused_before_anything_starts(tmp_path):
    r = subprocess.run([sys.executable, "-m", "diagrams.cli", "jog", "--port", str(tmp_path / "none")],
                       capture_output=True, text=True, timeout=60)  # fmt: skip
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1 and "no such device" in r.stderr


def test_a_failed_homing_ends_the_jog_naming_the_slider(tmp_path):
    """The session homes before the first ENABLE: a dead switch ends the command (exit 1, one line naming
    the slider) before anything is enabled."""
    link = tmp_path / "teensy"
    with teensy_emulator(link, "--dead-switch", "2"):
        r = subprocess.run([sys.executable, "-m", "diagrams.cli", "jog", "--port", str(link), "--out",
                            str(tmp_path / "out"), "--duration", "1"],
                           capture_output=True, text=True, timeout=120)  # fmt: skip
    last = r.stderr.strip().splitlines()[-1]  # after Meshcat's line
    assert r.returncode == 1 and last.startswith("ckm jog: failed: homing failed"), r.stderr
    assert "slider 2 did not close" in last and "CKM_TRACEBACK" not in last
    log = (tmp_path / "out" / "teensy.log").read_text()
    assert " ENABLE" not in log and " tx SETPOINT " not in log


def test_a_signal_during_the_homing_stops_the_tables(tmp_path):
    proc = subprocess.Popen(ckm_command(tmp_path), start_new_session=True, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)  # fmt: skip
    log = tmp_path / "teensy.log"
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and not (log.exists() and " HOME" in log.read_text()):
        time.sleep(0.05)
    time.sleep(0.3)  # the tables on their way to the switches (homing takes seconds)
    err = signal_and_wait(proc)
    assert proc.returncode == 128 + signal.SIGTERM, err
    text = log.read_text()
    assert text.rfind("DISABLE") > text.rfind(" HOME") and " ENABLE" not in text


def test_parked_tables_are_zeroed_where_they_stand(tmp_path):
    r = subprocess.run(ckm_command(tmp_path, "--parked", "--duration", "0.5"), capture_output=True, text=True,
                       timeout=120)  # fmt: skip
    assert r.returncode == 0, r.stderr
    log = (tmp_path / "teensy.log").read_text()
    assert " ZERO" in log and " HOME" not in log
