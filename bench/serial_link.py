"""Serial-link benchmark against the Teensy emulator on a pty: command round-trip latency (median, p99),
the jitter of a 100 Hz set-point stream as the device receives it, and frames lost (target: none).

Run: .venv/bin/python bench/serial_link.py [--seconds 60]
(Not bench/serial.py: run as a script, that name would shadow the pyserial package.)
"""

import argparse
import statistics
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

from hardware_interface.protocol import Command
from hardware_interface.teensy_emulator import PtyEmulator
from hardware_interface.teensy_link import TeensyLink


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--seconds", type=float, default=60.0, help="length of the set-point stream")
    parser.add_argument("--commands", type=int, default=500)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        emu = PtyEmulator(str(Path(tmp) / "teensy"))
        thread = threading.Thread(target=emu.serve, daemon=True)
        thread.start()
        with TeensyLink(emu.link_path) as link:
            link.command(Command.HOME)
            rtts = []
            for _ in range(args.commands):
                t = time.perf_counter()
                link.command(Command.CLEAR_FAULT)
                rtts.append((time.perf_counter() - t) * 1e3)
            link.command(Command.ENABLE)
            first = link._sequence + 1
            period, start = 0.01, time.monotonic()
            k = 0
            while time.monotonic() - start < args.seconds:
                k += 1
                link.send_setpoint(np.full(9, 0.01 * np.sin(2 * np.pi * 0.2 * k * period)))
                time.sleep(max(0.0, start + k * period - time.monotonic()))
            time.sleep(0.1)
            received = [t for t, seq in emu.device.applied_setpoints if seq >= first]
            sent = k
            status_gaps = link.counters.status_gaps
        emu.stop()
        thread.join(timeout=5)
    intervals = np.diff(received) * 1e3
    rtts.sort()
    print(
        f"command round trip through the pty: {statistics.median(rtts):.3f} ms median, "
        f"{rtts[int(0.99 * len(rtts))]:.3f} ms p99 ({args.commands} commands)"
    )
    print(
        f"100 Hz set-point stream for {args.seconds:.0f} s, as received by the device: interval "
        f"{intervals.mean():.3f} ms mean, {intervals.std():.3f} ms std, "
        f"p99 |interval - 10 ms| {np.percentile(np.abs(intervals - 10.0), 99):.3f} ms"
    )
    print(f"frames lost: {sent - len(received)} of {sent} set-points; status frames missed: {status_gaps}")


if __name__ == "__main__":
    main()
