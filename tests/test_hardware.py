"""The Teensy protocol, the link against the emulator (with faults), the Drake systems and stations."""

import json
import subprocess
import sys
import threading
import time

import cv2
import numpy as np
import pytest
from conftest import all_gone, descendants, signal_and_wait
from hypothesis import given
from hypothesis import strategies as st

from hardware_interface.protocol import (
    Command,
    Fault,
    FrameReader,
    MsgType,
    ProtocolError,
    Setpoint,
    cobs_decode,
    cobs_encode,
    crc16,
    decode,
    encode,
)
from hardware_interface.teensy_emulator import EmulatorConfig, PtyEmulator, TeensyDevice
from hardware_interface.teensy_link import CommandRefusedError, LinkError, TeensyLink

# --- protocol -------------------------------------------------------------------------------------------


def test_crc_check_value():
    assert crc16(b"123456789") == 0x29B1


def _run(start, stop):
    return bytes(range(start, stop))


COBS_VECTORS = [  # the standard examples (Cheshire and Baker; the usual table), delimiter left out
    (b"\x00", b"\x01\x01"),
    (b"\x00\x00", b"\x01\x01\x01"),
    (b"\x00\x11\x00", b"\x01\x02\x11\x01"),
    (b"\x11\x22\x00\x33", b"\x03\x11\x22\x02\x33"),
    (b"\x11\x22\x33\x44", b"\x05\x11\x22\x33\x44"),
    (b"\x11\x00\x00\x00", b"\x02\x11\x01\x01\x01"),
    (_run(1, 255), b"\xff" + _run(1, 255)),  # 254 non-zero bytes: one full block
    (_run(0, 255), b"\x01\xff" + _run(1, 255)),
    (_run(1, 256), b"\xff" + _run(1, 255) + b"\x02\xff"),  # 255 non-zero bytes: a block and one more
    (_run(2, 256) + b"\x00", b"\xff" + _run(2, 256) + b"\x01\x01"),
    (_run(3, 256) + b"\x00\x01", b"\xfe" + _run(3, 256) + b"\x02\x01"),
]


@pytest.mark.parametrize(
    "data, encoded", COBS_VECTORS, ids=[f"{len(d)}B-{d[:2].hex()}" for d, _ in COBS_VECTORS]
)
def test_cobs_standard_vectors(data, encoded):
    assert cobs_encode(data) == encoded
    assert cobs_decode(encoded) == data


def test_cobs_long_zero_free_runs():
    for n in (253, 254, 255, 508, 509, 600):
        data = bytes((k % 255) + 1 for k in range(n))
        encoded = cobs_encode(data)
        assert 0 not in encoded and len(encoded) == n + 1 + (n - 1) // 254  # one code byte per 254
        assert cobs_decode(encoded) == data


def test_sequence_byte_order_and_wrap_around():
    """0x1234 shows the byte order that 0xFFFF cannot: little-endian, low byte first, after version and
    type; and 0x0000 counts as newer than 0xFFFF (16-bit wrap)."""
    from hardware_interface.teensy_emulator import _newer

    frame = encode(MsgType.COMMAND, 0x1234, bytes([Command.HOME]))
    body = cobs_decode(frame[:-1])
    assert body[2:4] == b"\x34\x12"
    assert decode(frame[:-1]).sequence == 0x1234
    assert _newer(0x0000, 0xFFFF) and not _newer(0xFFFF, 0x0000) and _newer(0x1234, 0x1233)


def test_device_motion_profile_obeys_its_speed_and_acceleration_limits():
    """The emulated sliders in simulated time: a 20 mm move never exceeds 80 mm/s or 2 m/s^2, arrives
    exactly, and takes the trapezoid's time (a profile with the limits removed fails both ways)."""
    config = EmulatorConfig()
    device = TeensyDevice(config)
    now, dt = 0.0, 1e-3
    for seq, cmd in enumerate((Command.CLEAR_FAULT, Command.ZERO, Command.ENABLE), 1):
        device.receive(encode(MsgType.COMMAND, seq, bytes([cmd])), now)
    target = np.linspace(-0.02, 0.02, 9)
    device.receive(encode(MsgType.SETPOINT, 10, Setpoint(tuple(target * 0.99), False).pack()), now)
    positions = []
    for _ in range(1000):
        now += dt
        device.step(now, dt)
        device.receive(
            encode(MsgType.SETPOINT, 11 + len(positions), Setpoint(tuple(target * 0.99), False).pack()), now
        )
        positions.append(list(device.positions))
    p = np.vstack([np.zeros(9), positions])
    v = np.diff(p, axis=0) / dt
    a = np.diff(v, axis=0) / dt
    assert np.abs(v).max() <= config.max_velocity * (1 + 1e-9)
    goal = np.asarray(target * 0.99, np.float32).astype(float)  # what the set-point frame carries
    np.testing.assert_array_equal(p[-1], goal)  # arrived exactly
    for i in range(9):
        k = np.argmax(p[:, i] == goal[i])  # the step at which slider i arrives
        if k < 2:
            continue  # the middle slider does not move
        assert np.abs(a[: k - 2, i]).max() <= config.max_acceleration * (1 + 1e-6) + 1e-9
        assert abs(v[k - 2, i]) < 0.015  # the stop on arrival: from under 15 mm/s (a snap of one step)
    k = np.argmax(np.all(p == goal, axis=1))  # all arrived
    d = 0.0198  # the longest move [m]
    t_min = d / config.max_velocity + config.max_velocity / config.max_acceleration  # trapezoid
    assert t_min - 0.01 <= k * dt <= t_min + 0.05


@given(st.binary(max_size=600))
def test_cobs_round_trip_and_no_zeros(data):
    encoded = cobs_encode(data)
    assert 0 not in encoded
    assert cobs_decode(encoded) == data


def test_frame_round_trip_and_rejections():
    sp = Setpoint(tuple(np.linspace(-0.01, 0.01, 9)), True)
    frame = encode(MsgType.SETPOINT, 65535, sp.pack())
    assert frame.endswith(b"\x00") and frame.count(0) == 1
    msg = decode(frame[:-1])
    assert msg.type is MsgType.SETPOINT and msg.sequence == 65535
    np.testing.assert_allclose(Setpoint.unpack(msg.payload).positions, sp.positions, atol=1e-7)
    corrupted = bytearray(frame[:-1])
    corrupted[5] ^= 0x01
    with pytest.raises(ProtocolError):
        decode(bytes(corrupted))
    with pytest.raises(ProtocolError, match="payload is 3 bytes"):
        encode(MsgType.SETPOINT, 1, b"abc")


def test_reader_survives_garbage_and_split_frames():
    reader = FrameReader()
    frame = encode(MsgType.COMMAND, 7, bytes([Command.HOME]))
    stream = b"\x13\x37garbage\x00" + frame[:3]
    assert reader.feed(stream) == []
    msgs = reader.feed(frame[3:] + frame)
    assert [m.sequence for m in msgs] == [7, 7] and reader.bad_frames == 1


# --- the link against the emulator ----------------------------------------------------------------------


class FirmwareDevice:
    """The firmware core's PC build on a pty, started as a process with the same fault options."""

    def __init__(self, link_path: str, config: EmulatorConfig | None, serve: dict):
        from diagrams.firmware import firmware_device

        config = config or EmulatorConfig()
        argv = [str(firmware_device()), "--link", link_path, "--duration", str(serve.get("duration", 20.0))]
        argv += ["--drop", str(config.drop_probability), "--corrupt", str(config.corrupt_probability)]
        argv += ["--delay", str(config.reply_delay), "--seed", str(config.seed)]
        argv += ["--tables-at", ",".join(map(repr, config.tables_at))]
        argv += ["--dead-switch", str(config.dead_switch)]
        for key in ("unplug_at", "stall_at", "stall_for"):
            if serve.get(key) is not None:
                argv += ["--" + key.replace("_", "-"), str(serve[key])]
        assert serve.get("replug_after", 0.5) == 0.5, "the firmware device replugs after 0.5 s"
        self.link_path = link_path
        self.process = subprocess.Popen(argv, stdout=subprocess.PIPE, text=True)
        assert self.process.stdout.readline().strip() == link_path
        self.started = time.monotonic()

    def stop(self) -> None:
        self.process.terminate()
        self.process.wait(timeout=5)


@pytest.fixture(params=["python", "firmware"])
def emulator(request, tmp_path):
    """Starts devices (with serve()'s fault options) and stops them afterwards: the Python emulator on a
    thread, and the firmware's C++ core built for the PC as a process; the link tests run against both."""
    running = []

    def start(config=None, **serve):
        if request.param == "firmware":
            emu = FirmwareDevice(str(tmp_path / "teensy"), config, {"duration": 20.0, **serve})
            running.append((emu, None))
            return emu
        emu = PtyEmulator(str(tmp_path / "teensy"), config)
        options = {"duration": 20.0, **serve}
        thread = threading.Thread(target=emu.serve, kwargs=options, daemon=True)
        thread.start()
        running.append((emu, thread))
        return emu

    start.kind = request.param
    yield start
    for emu, thread in running:
        emu.stop()
        if thread is not None:
            thread.join(timeout=5)


def open_link(emu, tmp_path, **kw):
    return TeensyLink(emu.link_path, log_path=tmp_path / "link.log", **kw)


def enable(link):
    """Zeroed where the tables stand (ZERO, as parked) and enabled: the link tests need no homing."""
    link.command(Command.CLEAR_FAULT)
    link.command(Command.ZERO)
    link.command(Command.ENABLE)


def stream(link, positions, seconds, rate=100.0):
    t_end = time.monotonic() + seconds
    while time.monotonic() < t_end:
        link.send_setpoint(positions)
        time.sleep(1.0 / rate)


def wait_status(link, predicate, timeout=2.0):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        status, _ = link.status()
        if status is not None and predicate(status):
            return status
        time.sleep(0.01)
    raise AssertionError(f"status never satisfied the condition; last {link.status()}")


def test_commands_ack_nak_and_motion(emulator, tmp_path):
    emu = emulator()
    with open_link(emu, tmp_path) as link:
        with pytest.raises(CommandRefusedError, match="NOT_HOMED"):
            link.command(Command.ENABLE)
        enable(link)
        target = np.linspace(-0.02, 0.02, 9)
        stream(link, target * 0, 0.1)
        for k in range(1, 41):  # a 0.4 s ramp, well inside the device's rate limit
            link.send_setpoint(target * k / 40)
            time.sleep(0.01)
        stream(link, target, 0.5)
        f32 = np.asarray(target, np.float32)  # what the set-point frame carries
        status = wait_status(link, lambda s: np.array_equal(np.asarray(s.positions, np.float32), f32))
        assert status.enabled and status.faults == 0 and status.applied_sequence > 0
    log = (tmp_path / "link.log").read_text()
    assert "tx SETPOINT" in log and "rx STATUS" in log and "close" in log


TABLES = (0.0, 0.030, -0.030, 0.012, -0.0325, 0.0, -0.005, 0.021, -0.018)
"""Where the simulated tables stand at power-up [m from home]: at the far ends, on the switch (table 5) and
between."""


def test_homing_finds_every_switch_from_anywhere(emulator, tmp_path):
    """HOME takes every table to its switch and back to its zero, wherever it stood, on its switch too; the
    zero is the physical home (the switch closes at -32 mm): a table then sent to -30 mm keeps its switch
    open. Both devices."""
    config = EmulatorConfig(tables_at=TABLES)
    emu = emulator(config)
    with open_link(emu, tmp_path) as link:
        link.command(Command.CLEAR_FAULT)
        before = wait_status(link, lambda s: True)
        assert before.end_stops == 1 << 4 and not before.homed  # table 5 stands on its switch
        with pytest.raises(CommandRefusedError, match="NOT_HOMED"):
            link.command(Command.ENABLE)
        start = time.monotonic()
        status = link.home()
        seconds = time.monotonic() - start
        far = config.travel + config.home_offset  # the longest seek, from the far end
        assert far / config.home_fast_speed < seconds < 10.0
        assert status.homed and not status.homing and status.faults == 0 and status.end_stops == 0
        assert status.positions == (0.0,) * 9
        if emulator.kind == "python":  # the simulated tables themselves: at home within a few slow ticks
            at = np.add(TABLES, np.add(emu.device.positions, emu.device.origin))
            assert np.abs(at).max() <= 1e-4  # 4 mm/s x the loop's tick (2 ms, more on a loaded machine)
        link.command(Command.ENABLE)
        for k in range(1, 31):  # to -30 mm, near the switches: none closes
            link.send_setpoint(np.full(9, -0.001 * k))
            time.sleep(0.02)
        status = wait_status(link, lambda s: np.allclose(s.positions, -0.030, atol=1e-6))
        assert status.enabled and status.faults == 0 and status.end_stops == 0
    log = (tmp_path / "link.log").read_text()
    assert "COMMAND" in log and " HOME" in log


def test_a_dead_switch_fails_the_homing_within_the_travel(emulator, tmp_path):
    """A switch that never closes: its table goes no farther than its travel plus the margin, everything
    stops, HOME_FAILED is latched, the link names the slider, and nothing can be enabled. Both devices."""
    from hardware_interface.teensy_link import HomingError

    config = EmulatorConfig(tables_at=(0.0, 0.0, 0.0, 0.030, 0.0, 0.0, 0.0, 0.0, 0.0), dead_switch=4)
    emu = emulator(config)
    with open_link(emu, tmp_path) as link:
        link.command(Command.CLEAR_FAULT)
        with pytest.raises(HomingError, match="slider 4 did not close"):
            link.home()
        status, _ = link.status()
        assert status.faults & Fault.HOME_FAILED and status.home_failed == 1 << 3
        assert not status.homed and not status.homing and not status.enabled
        seek = config.travel + config.home_offset + config.home_margin  # the whole travel and the margin
        assert status.positions[3] == pytest.approx(-seek, abs=1e-6)
        time.sleep(0.3)
        assert link.status()[0].positions == status.positions  # nothing moves after the fault
        if emulator.kind == "python":
            assert config.tables_at[3] + emu.device.positions[3] + emu.device.origin[3] >= -seek - 1e-9
        with pytest.raises(CommandRefusedError, match="NOT_HOMED"):
            link.command(Command.ENABLE)


def test_setpoint_outside_travel_is_refused(emulator, tmp_path):
    emu = emulator()
    with open_link(emu, tmp_path) as link:
        enable(link)
        stream(link, np.full(9, 0.05), 0.1)
        status = wait_status(link, lambda s: s.faults & Fault.OUT_OF_TRAVEL)
        assert max(abs(p) for p in status.positions) == 0.0


def test_device_refuses_jumps_but_not_a_catch_up_after_a_stall():
    """TOO_FAST is about distance from where a slider is: a PC that stalled and now sends 10 ms of
    trajectory per millisecond is followed (at the profile's speed); a jump of more than max_jump is not."""
    device = TeensyDevice(EmulatorConfig())
    seq, now = 0, 0.0

    def send(payload, msg_type=MsgType.SETPOINT):
        nonlocal seq
        seq += 1
        return device.receive(encode(msg_type, seq, payload), now)

    def run_for(seconds):
        nonlocal now
        for _ in range(round(seconds / device.config.tick)):
            now += device.config.tick
            device.step(now, device.config.tick)

    for command in (Command.ZERO, Command.ENABLE):
        send(bytes([command]), MsgType.COMMAND)
    speed = 0.05  # [m/s], below the 0.08 m/s limit
    for k in range(1, 31):  # 0.3 s of a ramp, streamed on time
        send(Setpoint((speed * 0.01 * k,) * 9).pack())
        run_for(0.01)
    run_for(0.12)  # the PC stalls for 120 ms (inside the 250 ms watchdog) ...
    for k in range(31, 44):  # ... and catches up: 130 ms of trajectory, one set-point per millisecond
        send(Setpoint((speed * 0.01 * k,) * 9).pack())
        run_for(0.001)
        assert device.faults == Fault.NONE and device.applied_sequence == seq
    run_for(0.2)  # nothing sent: under the watchdog time
    np.testing.assert_allclose(device.positions, speed * 0.43, atol=1e-9)
    max_jump = device.config.max_jump
    send(Setpoint((speed * 0.43 - 1.5 * max_jump,) * 9).pack())  # a jump: refused, the slider stays
    assert device.faults & Fault.TOO_FAST and device.applied_sequence == seq - 1
    run_for(0.1)
    np.testing.assert_allclose(device.positions, speed * 0.43, atol=1e-9)
    send(Setpoint((speed * 0.43 - 0.5 * max_jump,) * 9).pack())  # within max_jump: accepted ...
    assert device.faults == Fault.NONE
    run_for(0.05)
    assert max(abs(v) for v in device.velocities) <= device.config.max_velocity + 1e-12  # ... at the limit
    assert device.positions[0] > speed * 0.43 - 0.5 * max_jump


@pytest.mark.parametrize("slider", range(9))
@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_the_device_refuses_a_set_point_with_one_slider_out_of_travel(slider, sign):
    """One slider past its travel (the others at home) refuses the whole frame: no slider moves."""
    device = TeensyDevice(EmulatorConfig())
    seq = 0

    def send(payload, msg_type=MsgType.SETPOINT):
        nonlocal seq
        seq += 1
        device.receive(encode(msg_type, seq, payload), 0.0)

    for command in (Command.ZERO, Command.ENABLE):
        send(bytes([command]), MsgType.COMMAND)
    inside = [0.0] * 9
    inside[slider] = sign * 0.5 * device.config.max_jump  # inside travel, within a jump: accepted
    send(Setpoint(tuple(inside)).pack())
    assert device.faults == Fault.NONE and device.applied_sequence == seq
    outside = [0.0] * 9
    outside[slider] = sign * (device.config.travel + 1e-4)
    send(Setpoint(tuple(outside)).pack())
    assert device.faults & Fault.OUT_OF_TRAVEL and device.applied_sequence == seq - 1
    assert device.targets == pytest.approx(inside)


def test_a_closed_link_lets_go_of_its_port_and_its_reader(emulator, tmp_path):
    """close() leaves nothing open: the port (opened exclusively) opens again at once, the reader ends."""
    emu = emulator()
    link = open_link(emu, tmp_path)
    wait_status(link, lambda s: True)
    serial_port = link._serial
    link.close()
    assert not link._thread.is_alive()
    assert serial_port is not None and not serial_port.is_open
    with open_link(emu, tmp_path) as again:  # an exclusive port still held would refuse this
        assert again._serial is not None and again._serial.is_open
        wait_status(again, lambda s: True)


def test_each_armed_run_disables_the_robot_when_it_ends(emulator, tmp_path):
    """Hardware.armed() enables for one run and disables after it, while the session's link stays open:
    between runs the robot is stopped, not only at the session's end."""
    from diagrams.stations.session import Hardware

    emu = emulator()
    with open_link(emu, tmp_path) as link:
        link.command(Command.CLEAR_FAULT)
        link.command(Command.ZERO)
        hardware = Hardware(link, camera=None)
        for _ in range(2):
            with hardware.armed():
                assert wait_status(link, lambda s: s.enabled).enabled
            assert not wait_status(link, lambda s: not s.enabled).enabled
        with pytest.raises(RuntimeError), hardware.armed():
            raise RuntimeError("a run that fails")
        assert not wait_status(link, lambda s: not s.enabled).enabled


def test_garbage_and_corrupted_frames_are_counted_and_survived(emulator, tmp_path):
    emu = emulator(EmulatorConfig(corrupt_probability=0.2, seed=3))
    with open_link(emu, tmp_path) as link:
        enable_with_retries(link)
        link._serial.write(b"\xde\xad\xbe\xef\x00\x01\x02\x00")  # garbage from the PC side too
        stream(link, np.zeros(9), 0.5)
        assert link.counters.bad_frames > 5  # corrupted status frames rejected by CRC
        assert link.counters.frames_received > 20
        status = wait_status(link, lambda s: s.bad_frames >= 1)
        assert status.enabled


def enable_with_retries(link):
    for _ in range(5):
        try:
            enable(link)
            return
        except LinkError:
            continue
    raise AssertionError("could not enable through the corrupting link")


def test_stalled_pc_trips_the_watchdog(emulator, tmp_path):
    emu = emulator()
    with open_link(emu, tmp_path) as link:
        enable(link)
        stream(link, np.full(9, 0.005), 0.3)
        time.sleep(0.4)  # the PC stops sending
        status = wait_status(link, lambda s: s.faults & Fault.WATCHDOG)
        assert not status.enabled
        moving = status.positions
        time.sleep(0.1)
        assert link.status()[0].positions == moving  # stopped
        with pytest.raises(CommandRefusedError, match="FAULT_LATCHED"):
            link.command(Command.ENABLE)
        link.command(Command.CLEAR_FAULT)
        link.command(Command.ENABLE)


def test_stalled_device_times_out_without_hanging(emulator, tmp_path):
    emu = emulator(duration=5.0, stall_at=0.5, stall_for=2.0)
    with open_link(emu, tmp_path, write_timeout=0.02) as link:
        enable(link)
        time.sleep(0.6)
        t = time.monotonic()
        with pytest.raises(LinkError, match="no answer to HOME"):
            link.command(Command.HOME, timeout=0.05, retries=2)
        sent = 0
        while link.counters.write_timeouts == 0 and sent < 50_000:  # fill the pty until a write blocks
            link.send_setpoint(np.zeros(9))
            sent += 1
        assert time.monotonic() - t < 30.0  # a guard against a hang, not a speed bound
        assert link.counters.write_timeouts > 0


def test_estop_during_motion(emulator, tmp_path):
    emu = emulator()
    with open_link(emu, tmp_path) as link:
        enable(link)
        for k in range(1, 31):
            link.send_setpoint(np.full(9, 0.0006 * k))
            time.sleep(0.01)
        link.command(Command.ESTOP)
        status = wait_status(link, lambda s: s.faults & Fault.ESTOP)
        assert not status.enabled
        held = status.positions
        stream(link, np.full(9, 0.02), 0.2)  # set-points are ignored while stopped
        assert link.status()[0].positions == held


@pytest.mark.parametrize("emulator", ["python"], indirect=True)
def test_burst_after_stall_applies_the_newest(emulator, tmp_path):
    """The Python device, through its log of applied set-points; the firmware's core is held to the same
    rule, with bursts in one read, by its own C++ test (test_a_burst_applies_only_its_newest_setpoint, run
    by tests/test_firmware.py)."""
    emu = emulator(duration=4.0, stall_at=1.0, stall_for=0.15)
    with open_link(emu, tmp_path) as link:
        enable(link)
        stream(link, np.zeros(9), 0.9 - (time.monotonic() - emu.started))  # the stall starts at 1.0 s
        first = link._sequence + 1
        for k in range(26):  # 0.26 s of set-points: 15 of them are sent during the 0.15 s stall
            link.send_setpoint(np.full(9, 0.0001 * k))
            time.sleep(0.01)
        last = link._sequence
        stream(link, np.full(9, 0.0025), 0.3)  # the newest again, as the PC streams it
        applied = [seq for _, seq in emu.device.applied_setpoints if first <= seq <= last]
        # During the stall the frames pile up; after it the burst is read at once and only its newest
        # frame is applied: about 15 set-points are skipped, none is applied late.
        assert len(applied) <= 26 - 10
        assert applied == sorted(applied)
        status = wait_status(link, lambda s: abs(s.positions[0] - 0.0025) < 1e-6)
        assert status.faults == 0


def test_unplug_and_reconnect(emulator, tmp_path):
    emu = emulator(duration=5.0, unplug_at=1.0, replug_after=0.5)
    with open_link(emu, tmp_path) as link:
        enable(link)
        stream(link, np.zeros(9), 0.8)
        time.sleep(0.5)
        assert not link.connected
        deadline = time.monotonic() + 3
        while not link.connected and time.monotonic() < deadline:
            time.sleep(0.05)
        assert link.connected and link.counters.reconnects >= 1
        before = link.counters.frames_received
        link.command(Command.CLEAR_FAULT)
        time.sleep(0.2)
        assert link.counters.frames_received > before


def test_134_baud_is_refused():
    with pytest.raises(LinkError, match="134 baud"):
        TeensyLink("/dev/null", baudrate=134)


# --- Drake side -----------------------------------------------------------------------------------------


def test_stations_export_the_same_ports(emulator, tmp_path):
    from diagrams.experiments.heart.scene import screen_scene
    from diagrams.stations.hardware import make_hardware_station
    from diagrams.stations.sim import make_sim_station
    from hardware_interface.cameras import OpenCvCamera
    from systems.sim_camera import SimCameraConfig

    sim, _ = make_sim_station(camera=SimCameraConfig(), scene=screen_scene(0.9))
    emu = emulator(duration=2.0)
    video = _video(tmp_path)
    with open_link(emu, tmp_path) as link, OpenCvCamera(str(video)) as cam:
        from ckm_drake.params import RobotParams

        hw, _ = make_hardware_station(RobotParams(), link, cam)

        def ports(d, prefix_exclude):
            names = {d.get_input_port(i).get_name() for i in range(d.num_input_ports())}
            names |= {d.get_output_port(i).get_name() for i in range(d.num_output_ports())}
            return {n for n in names if not n.startswith(prefix_exclude)}

        # The heart's scene has no gripper; the plug's has, and then the two stations match exactly.
        assert ports(sim, "truth.") == ports(hw, "hardware.") - {"gripper.valve"}
        assert {"robot.slider_command", "robot.slider_status", "camera0.rgb_image"} <= ports(sim, "truth.")
        from ckm_drake.socket_plug import SocketLook
        from diagrams.experiments.plug.scenario import PlugScenario
        from diagrams.experiments.plug.scene import PlugScene

        s = PlugScenario()
        scene = PlugScene(s.socket, s.gripper, s.X_WR(), SocketLook(), retention_force=3.0)
        plug_sim, _ = make_sim_station(s.robot, s.plant, camera=SimCameraConfig(), scene=scene)
        assert ports(plug_sim, "truth.") == ports(hw, "hardware.")


def _video(tmp_path):
    path = tmp_path / "dot.avi"
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), 30, (640, 480))
    for k in range(120):
        img = np.full((480, 640, 3), 200, np.uint8)
        cv2.circle(img, (320 + k % 20, 240), 4, (30, 30, 255), -1)  # BGR red dot
        writer.write(img)
    writer.release()
    return path


def test_teensy_systems_against_the_emulator(emulator, tmp_path):
    from pydrake.systems.analysis import Simulator
    from pydrake.systems.framework import DiagramBuilder

    from ckm_drake.params import RobotParams
    from systems.teensy_sink import TeensySink
    from systems.teensy_source import TeensySource

    emu = emulator(duration=4.0)
    with open_link(emu, tmp_path) as link:
        enable(link)
        builder = DiagramBuilder()
        sink = builder.AddSystem(TeensySink(link, RobotParams().sliders, period=0.01))
        source = builder.AddSystem(TeensySource(link, period=0.01))
        builder.ExportInput(sink.GetInputPort("slider_setpoints"), "setpoints")
        builder.ExportOutput(source.GetOutputPort("slider_status"), "status")
        builder.ExportOutput(source.GetOutputPort("link_ok"), "ok")
        diagram = builder.Build()
        sim = Simulator(diagram)
        sim.set_target_realtime_rate(1.0)
        ctx = sim.get_mutable_context()
        target = np.linspace(0.0, 0.01, 9)
        diagram.GetInputPort("setpoints").FixValue(ctx, target)
        sim.AdvanceTo(1.0)
        np.testing.assert_allclose(diagram.GetOutputPort("status").Eval(ctx), target, atol=1e-6)
        assert diagram.GetOutputPort("ok").Eval(ctx)[0] == 1.0
        diagram.GetInputPort("setpoints").FixValue(ctx, np.full(9, 0.2))  # far outside travel: clamped
        sim.AdvanceTo(1.2)
        assert sink.clamped_count > 0
        held = diagram.GetOutputPort("status").Eval(ctx).copy()
        diagram.GetInputPort("setpoints").FixValue(ctx, np.full(9, -0.025))  # a jump: refused by the device
        sim.AdvanceTo(1.4)
        assert int(source.GetOutputPort("faults").Eval(source.GetMyContextFromRoot(ctx))[0]) & Fault.TOO_FAST
        np.testing.assert_allclose(diagram.GetOutputPort("status").Eval(ctx), held, atol=1e-6)
        assert diagram.GetOutputPort("ok").Eval(ctx)[0] == 1.0  # a refused set-point does not end the run


def _dry_run_command(tmp_path, video, scenario: str) -> list[str]:
    """`ckm heart --hardware` against a spawned emulator, a video file as the camera, one 42-point run."""
    return [
        sys.executable,
        "-m",
        "diagrams.cli",
        "heart",
        "--hardware",
        "--port",
        "emulator",
        "--camera",
        str(video),
        "--points",
        "42",
        "--runs",
        "1",
        "--out",
        str(tmp_path),
        "--scenario-text",
        scenario,
    ]


@pytest.mark.parametrize("device", ["python", "firmware"])
def test_heart_dry_run_against_the_emulator(tmp_path, device):
    """The tables homed on their switches before the first ENABLE (the firmware device), or zeroed where
    they stand (``station.parked``, the Python one)."""
    video = _video(tmp_path)
    parked = device == "python"
    scenario = (
        "{heart_duration: 7.0, first_points: 3, approach_time: 0.5, calibration_offsets: [-0.005, 0.005],"
        f" calibration_settle: 0.3, station: {{emulator: {device}, parked: {str(parked).lower()}}}}}"
    )
    r = subprocess.run(
        _dry_run_command(tmp_path, video, scenario) + ["--json"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert r.returncode == 0, r.stderr
    payload = json.loads(r.stdout)
    run = payload["results"]["42"]["runs"][0]
    assert run["frames"] > 10  # the camera's frames reached the detector on the wall clock
    log = (tmp_path / "teensy.log").read_text()
    assert "COMMAND" in log and "SETPOINT" in log and "close" in log
    first = " ZERO" if parked else " HOME"
    assert first in log and log.find(first) < log.find(" ENABLE") and (" HOME" in log) != parked
    assert (tmp_path / "heart_42_run1.csv").stat().st_size > 0


@pytest.mark.parametrize("signum", ["SIGINT", "SIGTERM", "SIGHUP"])
def test_a_signal_stops_the_robot_and_keeps_the_logs(tmp_path, signum):
    """Ctrl-C, a `systemctl stop` or `timeout` (SIGTERM) and a dropped ssh session (SIGHUP) end a dry run
    alike: the sliders disabled after the last set-point, the link closed, the JSON kept, no process left."""
    import signal

    video = _video(tmp_path)
    proc = subprocess.Popen(
        _dry_run_command(tmp_path, video, "{calibration_offsets: [-0.005, 0.005], calibration_settle: 0.3}"),
        start_new_session=True,  # its own process group, so that the clean-up below reaches the emulator too
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    deadline = time.monotonic() + 60
    csv_path = tmp_path / "heart_42_run1.csv"
    while not (csv_path.exists() and csv_path.stat().st_size > 500) and time.monotonic() < deadline:
        time.sleep(0.2)  # wait until the heart run is under way
    helpers = descendants(proc.pid)  # the emulator
    err = signal_and_wait(proc, getattr(signal, signum))
    assert proc.returncode == 128 + getattr(signal, signum), err
    assert f"stopped by {signum}" in err and "Traceback" not in err
    assert helpers and all_gone(helpers)
    log = (tmp_path / "teensy.log").read_text()
    assert log.rstrip().splitlines()[-1].split()[1] == "close"
    assert "COMMAND" in log and "DISABLE" in log.split("SETPOINT")[-1]  # disabled after the last set-point
    assert csv_path.stat().st_size > 500
    payload = json.loads((tmp_path / "heart.json").read_text())
    assert payload["experiment"] == "heart_tracking" and payload["status"].startswith("interrupted")
    assert "calibration" in payload


def test_sigterm_stops_a_parallel_simulated_run_and_its_workers(tmp_path):
    import signal

    scenario = (
        "{heart_duration: 12.0, approach_time: 0.5, calibration_offsets: [-0.01, 0.01],"
        " calibration_settle: 0.3}"
    )
    proc = subprocess.Popen(
        [sys.executable, "-m", "diagrams.cli", "heart", "--points", "42", "--runs", "4", "--jobs", "2",
         "--out", str(tmp_path), "--scenario-text", scenario],
        start_new_session=True,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )  # fmt: skip
    deadline = time.monotonic() + 90
    csvs = [tmp_path / f"heart_42_run{k}.csv" for k in (1, 2)]
    while not all(p.exists() and p.stat().st_size > 300 for p in csvs) and time.monotonic() < deadline:
        time.sleep(0.2)  # both workers are running
    workers = descendants(proc.pid)
    err = signal_and_wait(proc)
    assert proc.returncode == 128 + signal.SIGTERM, err
    assert "stopped by SIGTERM" in err and "Traceback" not in err
    assert len(workers) >= 2 and all_gone(workers)
    payload = json.loads((tmp_path / "heart.json").read_text())
    assert payload["status"].startswith("interrupted") and payload["planned_runs"] == 4
    assert payload["finished_runs"] < 4


def test_plug_dry_run_against_the_emulator(tmp_path):
    """`ckm plug --hardware` on the emulator with a video that shows no socket: the robot is enabled for
    the trial, the valve (closed on the plug, plug-in) rides on every set-point frame, the trial ends as a
    lost detection (or the detect phase's timeout), the robot is disabled and the JSON written. The start
    is searched for from 0.13 m, where the default's search ends: from 0.30 m its pure-Python IK took 109 s
    of the 120 s limit on a slow 2-core machine (2026-12-17)."""
    video = _video(tmp_path)
    r = subprocess.run(
        [sys.executable, "-m", "diagrams.cli", "plug", "--hardware", "--port", "emulator", "--camera",
         str(video), "--task", "plugin", "--trials", "1", "--out", str(tmp_path), "--json",
         "--scenario-text", "{settle: 1.0, lost_timeout: 0.5, phase_timeout: 2.0, start_distance: 0.13}"],
        capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert r.returncode == 0, r.stderr
    trial = json.loads(r.stdout)["results"]["plugin"]["trials_run"][0]
    assert trial["success"] is False and trial["reason"] in ("lost detection", "timeout (detect)")
    assert trial["insertion_depth_mm"] is None  # nothing on the robot measures it
    log = (tmp_path / "teensy.log").read_text()
    setpoints = [line for line in log.splitlines() if "SETPOINT" in line]
    assert len(setpoints) > 20 and all(line.rstrip().endswith("True") for line in setpoints[:20])
    assert log.rfind("DISABLE") > log.rfind("SETPOINT")  # disabled after the last set-point
