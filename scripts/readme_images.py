"""Makes the README's pictures from real runs: each experiment's Meshcat recording as headless Chromium
shows it, and its plot. Needs Debian's chromium (apt-get install chromium).

Run: .venv/bin/python scripts/readme_images.py   (writes docs/images/*.png; about a minute)
"""

import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent.parent))
from diagrams import browser  # noqa: E402

ROOT = Path(__file__).parent.parent
IMAGES = ROOT / "docs" / "images"
SHORT_HEART = (
    "{first_points: 20, heart_duration: 12.0, approach_time: 1.0, calibration_offsets: [-0.01, 0.01],"
    " calibration_settle: 0.5}"
)


def ckm(*args: str) -> None:
    subprocess.run([sys.executable, "-m", "diagrams.cli", *args], check=True, cwd=ROOT)


def screenshot(html: Path, png: Path, profile: Path) -> None:
    if browser.chromium() is None:
        raise SystemExit("scripts/readme_images.py: needs chromium (Debian: apt-get install chromium)")
    browser.screenshot(html, png, profile, size=(1000, 700))


def main() -> None:
    IMAGES.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        ckm("show", "--duration", "0.2", "--record", str(tmp / "show.html"))
        screenshot(tmp / "show.html", IMAGES / "meshcat_show.png", tmp / "profile")
        ckm("heart", "--points", "42", "--runs", "1", "--jobs", "1", "--meshcat", "--out", str(tmp),
            "--scenario-text", SHORT_HEART)  # fmt: skip
        screenshot(tmp / "heart_42_run1.html", IMAGES / "meshcat_heart.png", tmp / "profile")
        shutil.copy(tmp / "heart_42.png", IMAGES / "heart_42_short.png")
    print(f"wrote {', '.join(p.name for p in sorted(IMAGES.glob('*.png')))} in {IMAGES}")


if __name__ == "__main__":
    main()
