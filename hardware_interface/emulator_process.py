"""The Python Teensy emulator as a process of its own: serves a pty until its time is up, it is stopped
(SIGINT, SIGTERM) or the process that spawned it is gone. ``diagrams.stations.session`` spawns it for a dry
run (``python -m hardware_interface.emulator_process --link PATH --parent-pid PID``); ``ckm emulate-teensy``
runs :func:`serve` in its own process. Prints the link's path as its first line on stdout."""

import argparse
import contextlib
import os
import signal
import threading

from hardware_interface.teensy_emulator import EmulatorConfig, PtyEmulator


def alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def serve(link: str, config: EmulatorConfig, duration: float | None = None, unplug_at: float | None = None,
          parent_pid: int | None = None) -> None:  # fmt: skip
    emulator = PtyEmulator(link, config)
    print(link, flush=True)  # the path to open, as the first line on stdout
    server = threading.Thread(target=emulator.serve, args=(duration,), kwargs={"unplug_at": unplug_at})
    server.start()
    try:
        while server.is_alive():
            server.join(0.5)
            if parent_pid and not alive(parent_pid):
                break  # whoever spawned us is gone: a dry run must not leave an emulator behind
    except KeyboardInterrupt:
        pass
    finally:
        emulator.stop()
        server.join(5)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--link", required=True)
    parser.add_argument("--parent-pid", dest="parent_pid", type=int)
    parser.add_argument("--tables-at", dest="tables_at", help="9 comma-separated metres (EmulatorConfig)")
    parser.add_argument("--dead-switch", dest="dead_switch", type=int, default=0)
    args = parser.parse_args()
    tables = tuple(float(v) for v in args.tables_at.split(",")) if args.tables_at else (0.0,) * 9
    signal.signal(signal.SIGTERM, signal.default_int_handler)
    with contextlib.suppress(KeyboardInterrupt):
        config = EmulatorConfig(tables_at=tables, dead_switch=args.dead_switch)
        serve(args.link, config, parent_pid=args.parent_pid)


if __name__ == "__main__":
    main()
