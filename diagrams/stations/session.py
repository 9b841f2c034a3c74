"""Opens the robot for a session and always closes it: the Teensy link (or a spawned emulator) and the
camera; faults cleared and the sliders homed before, disabled (stopped) after, also on an error, Ctrl-C,
SIGTERM or SIGHUP. Each run in between enables the robot for its own duration (``Hardware.armed``)."""

import contextlib
import dataclasses
import os
import subprocess
import sys
from pathlib import Path

from diagrams.signals import stop_signals_deferred
from hardware_interface.cameras import LogCamera, OpenCvCamera, RealSenseCamera
from hardware_interface.protocol import Command
from hardware_interface.teensy_link import TeensyLink


def _warm_up() -> None:
    """Compiles the kinematics kernels now: a first compile inside a run would pause the set-point
    stream for seconds, and the Teensy's watchdog would stop the robot."""
    import numpy as np

    from ckm_drake.kinematics import Coordinates, tool_jacobian
    from ckm_drake.params import RobotParams

    for coords in Coordinates:
        tool_jacobian(RobotParams(), np.zeros(9 if coords is Coordinates.ARC else 6) + 0.1, coords)


@dataclasses.dataclass
class Hardware:
    """The real robot (or the emulator): its link and camera driver, opened by :func:`hardware_session`."""

    link: TeensyLink
    camera: object

    @contextlib.contextmanager
    def armed(self):
        """Enabled for one diagram's run, disabled (sliders stopped) after it, also on an error: between
        runs nothing streams set-points, and a disabled robot does not trip the watchdog meanwhile."""
        self.link.command(Command.ENABLE)
        try:
            yield
        finally:
            with stop_signals_deferred():
                self.link.command(Command.DISABLE)


def spawn_emulator(link_path: str, device: str) -> subprocess.Popen:
    """A Teensy emulator behind the pty ``link_path`` that ends with this process: the Python one
    (``hardware_interface.emulator_process``) or the firmware's core built for the PC."""
    parent = ["--parent-pid", str(os.getpid())]
    if device == "firmware":
        from diagrams.firmware import firmware_device

        argv = [str(firmware_device()), "--link", link_path, *parent]
    else:
        argv = [sys.executable, "-m", "hardware_interface.emulator_process", "--link", link_path, *parent]
    return subprocess.Popen(argv, stdout=subprocess.PIPE, text=True)


@contextlib.contextmanager
def hardware_session(port: str, camera: str, out_dir: str | Path, device: str = "python"):
    """Yields a :class:`Hardware`; the link logs every frame to OUT/teensy.log. With ``port`` 'emulator',
    ``device`` says which emulator is spawned: 'python' or 'firmware' (the C++ core built for the PC)."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    _warm_up()
    emulator = None
    link = cam = None
    try:
        if port == "emulator":
            link_path = str((out / "teensy-emulator").resolve())
            emulator = spawn_emulator(link_path, device)
            port = emulator.stdout.readline().strip()
            if not port:
                raise RuntimeError("the Teensy emulator did not start")
        link = TeensyLink(port, log_path=out / "teensy.log")
        if camera == "realsense":
            cam = RealSenseCamera()
        elif camera.endswith(".mcap"):
            cam = LogCamera(camera)
        else:
            cam = OpenCvCamera(int(camera) if camera.isdigit() else camera)
        cam.start()
        for command in (Command.CLEAR_FAULT, Command.HOME):
            link.command(command)  # each run enables the robot for itself (Hardware.armed)
        yield Hardware(link, cam)
    finally:
        with stop_signals_deferred():  # a second Ctrl-C or a SIGTERM must not cut the clean-up short
            if link is not None:
                with contextlib.suppress(Exception):
                    link.command(Command.DISABLE)  # stops the sliders where they are
                link.close()
            if cam is not None:
                cam.stop()
            if emulator is not None:
                emulator.terminate()
                try:
                    emulator.wait(timeout=5)
                except subprocess.TimeoutExpired:
                    emulator.kill()
