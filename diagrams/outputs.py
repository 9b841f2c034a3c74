"""Output folders that lose nothing: one run at a time holds a folder, and a run moves an earlier run's files
aside (under a name it prints) before it writes its own."""

import contextlib
import fcntl
import os
import time
from collections.abc import Iterator
from pathlib import Path

LOCK_NAME = ".ckm-lock"


@contextlib.contextmanager
def hold(folder: Path, option: str = "--out") -> Iterator[Path]:
    """Holds ``folder`` for this process (created if need be); ValueError naming the holder's pid where
    another run holds it. The lock goes with the process, also when it is killed."""
    folder.mkdir(parents=True, exist_ok=True)
    fd = os.open(folder / LOCK_NAME, os.O_RDWR | os.O_CREAT, 0o644)
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = os.pread(fd, 32, 0).decode(errors="replace").strip() or "unknown"
            raise ValueError(
                f"{option} {folder}: in use by another ckm run (pid {holder}); allowed: a folder no other "
                "run holds (wait for it, or choose another --out)"
            ) from None
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
        yield folder
    finally:
        os.close(fd)


def set_aside(folder: Path, patterns: list[str]) -> Path | None:
    """Moves the files of ``folder`` that match ``patterns`` (globs, top level only) into a new subfolder
    ``earlier-YYYYmmdd-HHMMSS``; returns it, or None where there was nothing to move."""
    found = sorted({p for pattern in patterns for p in folder.glob(pattern) if p.is_file()})
    if not found:
        return None
    stamp = time.strftime("%Y%m%d-%H%M%S")
    aside = folder / f"earlier-{stamp}"
    k = 1
    while aside.exists():
        k += 1
        aside = folder / f"earlier-{stamp}-{k}"
    aside.mkdir()
    for path in found:
        path.rename(aside / path.name)
    return aside
