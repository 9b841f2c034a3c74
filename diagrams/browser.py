"""Screenshots of Meshcat recordings in Debian's headless Chromium (used by the browser tests and by
scripts/readme_images.py). Installs nothing: `chromium()` is None where the browser is absent."""

import contextlib
import os
import shutil
import signal
import subprocess
from pathlib import Path


def chromium() -> str | None:
    return shutil.which("chromium") or shutil.which("chromium-browser")


def screenshot(html: Path, png: Path, profile: Path, size: tuple[int, int] = (1200, 800)) -> None:
    """Writes a screenshot of `html` once it has loaded (WebGL 2 on SwiftShader).

    `--timeout` (shoot when loaded, at most 5 s on) rather than `--virtual-time-budget`: with the latter,
    Chromium 156 hung about one start in six here on a file it drew in 5 s otherwise. A browser that still
    hangs is killed with all its processes and started once more."""
    browser = chromium()
    if browser is None:
        raise FileNotFoundError("no chromium here (Debian: apt-get install chromium)")
    command = [
        browser, "--headless", "--no-sandbox", "--disable-gpu", "--enable-unsafe-swiftshader",
        "--use-angle=swiftshader", "--disable-background-networking", "--disable-component-update",
        "--disable-sync", "--no-first-run", f"--user-data-dir={profile}",
        f"--window-size={size[0]},{size[1]}", "--timeout=5000", f"--screenshot={png}", f"file://{html}",
    ]  # fmt: skip
    for attempt in range(2):
        process = subprocess.Popen(
            command, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, start_new_session=True
        )
        try:
            _, stderr = process.communicate(timeout=60)
        except subprocess.TimeoutExpired:
            if attempt == 1:
                raise
            continue
        finally:
            with contextlib.suppress(ProcessLookupError):  # the browser's helpers, if any outlived it
                os.killpg(process.pid, signal.SIGKILL)
            process.wait()
        if process.returncode != 0 or not png.exists():
            raise RuntimeError(f"chromium failed ({process.returncode}): {stderr.decode()[-500:]}")
        return
