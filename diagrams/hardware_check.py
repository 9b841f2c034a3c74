"""``ckm hardware check``: a newly wired robot's bring-up check, each line a measurement against what it must
be, and where it fails, what to look at."""

import dataclasses
import statistics
import time

import numpy as np

from hardware_interface.protocol import Command, Fault
from hardware_interface.teensy_link import HomingError

STATUS_RATE_HZ = 100.0
"""The firmware's status rate (docs/protocol.md)."""


@dataclasses.dataclass
class Check:
    name: str
    ok: bool
    value: str
    expected: str
    look_at: str = ""
    """Where it fails: what to look at."""

    def __post_init__(self) -> None:
        self.ok = bool(self.ok)  # numpy's comparisons give numpy's bool


def _status_rate(link, seconds: float) -> tuple[float, int]:
    start_frames, start_gaps = link.counters.frames_received, link.counters.status_gaps
    time.sleep(seconds)
    return (link.counters.frames_received - start_frames) / seconds, link.counters.status_gaps - start_gaps


def _round_trip(link, n: int = 5) -> float:
    times = []
    for _ in range(n):
        t = time.perf_counter()
        link.command(Command.CLEAR_FAULT, timeout=0.2)
        times.append(time.perf_counter() - t)
    return statistics.median(times)


def check_link(link, seconds: float = 1.0) -> list[Check]:
    """The status stream (its rate and gaps), the command round trip, the fault bits, the homed flag."""
    checks = []
    rate, gaps = _status_rate(link, seconds)
    checks.append(Check(
        "status rate", rate >= 0.9 * STATUS_RATE_HZ, f"{rate:.0f} Hz, {gaps} missed",
        f"{STATUS_RATE_HZ:.0f} Hz", "the USB cable and hub; another program holding the port",
    ))  # fmt: skip
    status, age = link.status()
    if status is None:
        checks.append(Check("status", False, "none", "frames of protocol version 1",
                            "the firmware (flashed? its protocol version?) and the port"))  # fmt: skip
        return checks
    bad = link.counters.bad_frames
    checks.append(Check("frames", bad == 0, f"{bad} bad", "0 bad (CRC, framing, protocol version)",
                        "the firmware's protocol version (docs/protocol.md), the cable"))  # fmt: skip
    rtt = _round_trip(link)
    checks.append(Check("command round trip", rtt < 0.02, f"{1000 * rtt:.1f} ms", "below 20 ms",
                        "the USB bus (a hub, a long cable), the PC's load"))  # fmt: skip
    status, _ = link.status()
    faults = Fault(status.faults)
    checks.append(Check("faults", status.faults == 0, str(faults) if status.faults else "none", "none",
                        "the fault: ESTOP the stop button's wiring; WATCHDOG a stalled PC"))  # fmt: skip
    closed = status.sliders(status.end_stops)
    checks.append(Check(
        "end-stops", not closed, "closed: slider " + ", ".join(map(str, closed)) if closed else "all open",
        "all open (no table on its switch)",
        "a table resting on its switch (jog it off), or a switch that is not closed = LOW as "
        "firmware/teensy/pins.h expects (normally open, to ground)",
    ))  # fmt: skip
    return checks


def check_homing(link, parked: bool) -> list[Check]:
    """The tables homed on their end-stop switches (HOME), or zeroed where they stand (``parked``)."""
    if parked:
        link.command(Command.ZERO)
        return [Check("homed", True, "zeroed where the tables stand (--parked)", "every table homed")]
    start = time.monotonic()
    try:
        status = link.home()
    except HomingError as e:
        status, _ = link.status()
        failed = status.sliders(status.home_failed)
        value = f"slider {', '.join(map(str, failed))}: switch failed" if failed else str(e)
        where = f"slider {', '.join(map(str, failed))}'s" if failed else "each"
        return [Check("homed", False, value, "every table homed on its switch",
                      f"{where} end-stop switch, its wiring and its pin (firmware/teensy/pins.h kEndStop); "
                      "the drivers' power if no table moved")]  # fmt: skip
    seconds = time.monotonic() - start
    return [Check("homed", status.homed, f"in {seconds:.1f} s", "every table homed on its switch",
                  "the firmware's homing (docs/protocol.md)")]  # fmt: skip


def check_motion(link, sliders, step: float = 0.001, tolerance: float = 5e-5) -> list[Check]:
    """Each slider stepped ``step`` [m] out and back, the others held, its status reading checked; the
    robot enabled for it only."""
    checks = []
    home = np.asarray(sliders.home, float)
    link.command(Command.ENABLE)
    try:
        for k in range(9):
            reached = []
            for target in (step, 0.0):
                setpoints = home.copy()
                setpoints[k] += target
                end = time.monotonic() + 0.6
                while time.monotonic() < end:  # a set-point stream, as the experiments send
                    link.send_setpoint(setpoints)
                    time.sleep(0.01)
                status, _ = link.status()
                reached.append(float(status.positions[k]) - home[k])
            error = max(abs(reached[0] - step), abs(reached[1]))
            checks.append(Check(
                f"slider {k + 1} +{1000 * step:g} mm and back", error <= tolerance,
                f"{1000 * reached[0]:.3f} mm, then {1000 * reached[1]:.3f} mm",
                f"within {1e6 * tolerance:.0f} um",
                f"slider {k + 1}: its driver's power and wiring, its step and direction pins, the lead screw",
            ))  # fmt: skip
    finally:
        link.command(Command.DISABLE)
    return checks


def check_camera(camera, fps: float, seconds: float = 2.0) -> list[Check]:
    """The camera's frame rate, and whether it gives depth and its own intrinsics."""
    first = camera.latest()
    start = first.sequence if first is not None else 0
    time.sleep(seconds)
    last = camera.latest()
    rate = ((last.sequence if last is not None else 0) - start) / seconds
    depth = last is not None and last.depth is not None
    intrinsics = getattr(camera, "intrinsics", None) is not None or getattr(camera, "K", None) is not None
    return [
        Check("camera rate", rate >= 0.8 * fps, f"{rate:.1f} fps", f"{fps:g} fps",
              "the camera's USB 3 port and cable; its mode (camera.width, height, fps)"),
        Check("camera depth", depth, "yes" if depth else "no", "yes (a D435i)",
              "the source: --camera realsense gives depth; an OpenCV camera does not"),
        Check("camera intrinsics", intrinsics, "from the device" if intrinsics else "none",
              "the device's own", "the source: a RealSense reports them; else run ckm calibrate camera"),
    ]  # fmt: skip


def table(checks: list[Check]) -> str:
    width = max(len(c.name) for c in checks)
    lines = []
    for c in checks:
        line = f"{'ok  ' if c.ok else 'FAIL'} {c.name:<{width}}  {c.value} (expected {c.expected})"
        lines.append(line if c.ok else f"{line}: look at {c.look_at}")
    return "\n".join(lines)
