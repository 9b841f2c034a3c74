"""Opens the robot for a session and always closes it: the Teensy link (or a spawned emulator) and the
camera; faults cleared and the sliders homed before, disabled (stopped) after, also on an error or
Ctrl-C. Each run in between enables the robot for its own duration (``Hardware.armed``)."""

import contextlib
import os
import signal
import subprocess
import sys
import threading
from pathlib import Path

from diagrams.heart import Hardware
from hardware_interface.cameras import OpenCvCamera, RealSenseCamera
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


@contextlib.contextmanager
def hardware_session(port: str, camera: str, out_dir: str | Path):
    """Yields a :class:`Hardware`; the link logs every frame to OUT/teensy.log."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    _warm_up()
    emulator = None
    link = cam = None
    try:
        if port == "emulator":
            link_path = str((out / "teensy-emulator").resolve())
            emulator = subprocess.Popen(
                [
                    sys.executable,
                    "-m",
                    "diagrams.cli",
                    "emulate-teensy",
                    "--link",
                    link_path,
                    "--parent-pid",
                    str(os.getpid()),
                ],
                stdout=subprocess.PIPE,
                text=True,
            )
            port = emulator.stdout.readline().strip()
            if not port:
                raise RuntimeError("the Teensy emulator did not start")
        link = TeensyLink(port, log_path=out / "teensy.log")
        cam = (
            RealSenseCamera()
            if camera == "realsense"
            else OpenCvCamera(int(camera) if camera.isdigit() else camera)
        )
        cam.start()
        for command in (Command.CLEAR_FAULT, Command.HOME):
            link.command(command)  # each run enables the robot for itself (Hardware.armed)
        yield Hardware(link, cam)
    finally:
        with _sigint_deferred():  # a second Ctrl-C must not cut the clean-up short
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


@contextlib.contextmanager
def _sigint_deferred():
    """Holds SIGINT back for the block (in the main thread; elsewhere it is not delivered anyway) and
    raises the KeyboardInterrupt after it, unless one is already on its way."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    pressed = []
    previous = signal.signal(signal.SIGINT, lambda *_: pressed.append(True))
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
    if pressed and not isinstance(sys.exc_info()[1], KeyboardInterrupt):
        raise KeyboardInterrupt
