"""The firmware's PC build: found, or built with the firmware's own Makefile when missing or stale."""

import shutil
import subprocess
from pathlib import Path

FIRMWARE = Path(__file__).parent.parent / "firmware"
DEVICE = FIRMWARE / "build" / "ckm-teensy-pc"


def _stale() -> bool:
    if not DEVICE.exists():
        return True
    built = DEVICE.stat().st_mtime
    sources = list((FIRMWARE / "core").glob("*")) + list((FIRMWARE / "host").glob("*"))
    return any(p.stat().st_mtime > built for p in sources)


def firmware_device() -> Path:
    """The path of ``ckm-teensy-pc``; raises RuntimeError (one line) when it cannot be built here."""
    if not (FIRMWARE / "Makefile").exists():
        raise RuntimeError(f"no firmware sources at {FIRMWARE} (an installed package carries none)")
    if _stale():
        missing = [tool for tool in ("make", "g++") if shutil.which(tool) is None]
        if missing:
            raise RuntimeError(f"building the firmware's PC device needs {' and '.join(missing)}")
        result = subprocess.run(["make", "-s", "-C", str(FIRMWARE), "host"], capture_output=True, text=True)
        if result.returncode != 0:
            tail = (result.stderr or result.stdout).strip().splitlines()[-1:] or ["no output"]
            raise RuntimeError(f"make -C firmware host failed: {tail[0]}")
    return DEVICE
