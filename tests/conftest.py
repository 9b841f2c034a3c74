import contextlib
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from hypothesis import settings

from ckm_drake.params import RobotParams

# Derandomized: the same examples on every run, so that CI's verdict is reproducible; a failure that a
# random search finds is kept as an @example of the test that found it.
settings.register_profile("ci", max_examples=60, deadline=None, derandomize=True)
settings.load_profile("ci")


@pytest.fixture
def params() -> RobotParams:
    return RobotParams()


def paper_eq11(phi, kappa, length):
    """The paper's eq. 11 written out entry by entry (independent of the package's formulation)."""
    c, s = np.cos(phi), np.sin(phi)
    ck, sk = np.cos(kappa * length), np.sin(kappa * length)
    return np.array(
        [
            [c * c * (ck - 1) + 1, s * c * (ck - 1), c * sk, c * (1 - ck) / kappa],
            [s * c * (ck - 1), c * c * (1 - ck) + ck, s * sk, s * (1 - ck) / kappa],
            [-c * sk, -s * sk, ck, sk / kappa],
            [0, 0, 0, 1],
        ]
    )


def central_difference(f, x, h=1e-6):
    x = np.asarray(x, float)
    cols = []
    for i in range(len(x)):
        e = np.zeros_like(x)
        e[i] = h
        cols.append((np.asarray(f(x + e)) - np.asarray(f(x - e))) / (2 * h))
    return np.stack(cols, -1)


@pytest.fixture
def run_cli(capsys):
    """Runs ``ckm`` in this process (fast): returns (exit status, stdout, stderr); restores the signal
    handlers that the command line installs."""
    from diagrams.cli import main

    saved = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)}

    def run(*argv):
        status = main([str(a) for a in argv])
        out = capsys.readouterr()
        return status, out.out, out.err

    yield run
    for s, handler in saved.items():
        signal.signal(s, handler)


def descendants(pid: int) -> set[int]:
    """Every live process below ``pid`` (from /proc)."""
    children: dict[int, list[int]] = {}
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                with open(f"/proc/{entry}/stat") as f:
                    ppid = int(f.read().rsplit(")", 1)[1].split()[1])
            except (OSError, IndexError, ValueError):
                continue
            children.setdefault(ppid, []).append(int(entry))
    found, todo = set(), [pid]
    while todo:
        for child in children.get(todo.pop(), []):
            found.add(child)
            todo.append(child)
    return found


def alive(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


def all_gone(pids, within: float = 10.0) -> bool:
    """True once none of ``pids`` runs (multiprocessing's resource tracker ends a moment after its parent)."""
    deadline = time.monotonic() + within
    while any(alive(p) for p in pids):
        if time.monotonic() > deadline:
            return False
        time.sleep(0.1)
    return True


@contextlib.contextmanager
def teensy_emulator(link, *options):
    """``ckm emulate-teensy --link LINK OPTIONS`` as a process of its own, for a command given ``--port
    LINK``; stopped afterwards."""
    emulator = subprocess.Popen(
        [sys.executable, "-m", "diagrams.cli", "emulate-teensy", "--link", str(link), "--duration", "60",
         *map(str, options)],
        stdout=subprocess.PIPE, text=True,
    )  # fmt: skip
    try:
        assert emulator.stdout.readline().strip() == str(link)
        yield
    finally:
        emulator.terminate()
        emulator.wait(10)


def signal_and_wait(proc: subprocess.Popen, signum: int = signal.SIGTERM) -> str:
    """Sends ``signum`` to ``proc`` alone (as a terminal's Ctrl-C reaches the foreground job), waits for it
    and returns its stderr; then kills its process group (started with ``start_new_session``), so nothing
    of a failed run stays behind."""
    try:
        proc.send_signal(signum)
        _, err = proc.communicate(timeout=30)
    finally:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGKILL)
    return err
