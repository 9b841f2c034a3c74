"""Serial-link benchmark against both devices on a pty, the Python emulator and the firmware's C++ core
built for the PC: command round-trip latency (median, p99), a 100 Hz set-point stream (frames lost, by the
device's own received counter), and the device's STATUS stream as the PC receives it (rate, missed frames).
For the Python emulator also the jitter of the set-points as the device receives them.

Run: .venv/bin/python bench/serial_link.py [--seconds 30]
(Not bench/serial.py: run as a script, that name would shadow the pyserial package.)
"""

import argparse
import statistics
import subprocess
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

from diagrams.firmware import firmware_device
from hardware_interface.protocol import Command
from hardware_interface.teensy_emulator import PtyEmulator
from hardware_interface.teensy_link import TeensyLink


def measure(link_path: str, seconds: float, commands: int) -> dict:
    with TeensyLink(link_path) as link:
        link.command(Command.ZERO)
        rtts = []
        for _ in range(commands):
            t = time.perf_counter()
            link.command(Command.CLEAR_FAULT)
            rtts.append((time.perf_counter() - t) * 1e3)
        link.command(Command.ENABLE)
        time.sleep(0.05)
        received_before = link.status()[0].received_frames
        frames_before, gaps_before = link.counters.frames_received, link.counters.status_gaps
        first = link._sequence + 1
        period, start = 0.01, time.monotonic()
        k = 0
        while time.monotonic() - start < seconds:
            k += 1
            link.send_setpoint(np.full(9, 0.01 * np.sin(2 * np.pi * 0.2 * k * period)))
            time.sleep(max(0.0, start + k * period - time.monotonic()))
        elapsed = time.monotonic() - start
        time.sleep(0.1)
        status = link.status()[0]
        statuses = link.counters.frames_received - frames_before
        link.command(Command.DISABLE)
    rtts.sort()
    return {
        "rtt_median": statistics.median(rtts),
        "rtt_p99": rtts[int(0.99 * len(rtts))],
        "sent": k,
        "lost": k - (status.received_frames - received_before),
        "status_rate": statuses / (elapsed + 0.1),
        "status_missed": link.counters.status_gaps - gaps_before,
        "first": first,
    }


def report(name: str, m: dict, seconds: float, commands: int) -> None:
    rtt = f"{m['rtt_median']:.3f} ms median, {m['rtt_p99']:.3f} ms p99"
    print(f"== {name}")
    print(f"command round trip: {rtt} ({commands} commands)")
    print(f"100 Hz set-points for {seconds:.0f} s: {m['lost']} of {m['sent']} lost (the device's own count)")
    print(f"STATUS as received by the PC: {m['status_rate']:.1f} Hz, {m['status_missed']} missed")


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--seconds", type=float, default=30.0, help="length of each set-point stream")
    parser.add_argument("--commands", type=int, default=500)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        emu = PtyEmulator(str(Path(tmp) / "teensy"))
        thread = threading.Thread(target=emu.serve, daemon=True)
        thread.start()
        m = measure(emu.link_path, args.seconds, args.commands)
        received = [t for t, seq in emu.device.applied_setpoints if seq >= m["first"]]
        emu.stop()
        thread.join(timeout=5)
        report("Python emulator (hardware_interface/teensy_emulator.py)", m, args.seconds, args.commands)
        intervals = np.diff(received) * 1e3
        print(
            f"set-points as received by the device: interval {intervals.mean():.3f} ms mean, "
            f"{intervals.std():.3f} ms std, p99 |interval - 10 ms| "
            f"{np.percentile(np.abs(intervals - 10.0), 99):.3f} ms"
        )
        link = str(Path(tmp) / "firmware")
        device = subprocess.Popen([str(firmware_device()), "--link", link], stdout=subprocess.PIPE, text=True)
        device.stdout.readline()
        try:
            m = measure(link, args.seconds, args.commands)
        finally:
            device.terminate()
            device.wait(timeout=5)
        report("firmware core, PC build (firmware/host, ckm-teensy-pc)", m, args.seconds, args.commands)


if __name__ == "__main__":
    main()
