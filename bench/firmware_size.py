"""The firmware core's code size for the Teensy 4.0's Cortex-M7 (Debian's arm-none-eabi toolchain).

Run: .venv/bin/python bench/firmware_size.py (prints what to install where the toolchain is absent)
"""

import subprocess
import sys
from pathlib import Path

FIRMWARE = Path(__file__).parent.parent / "firmware"


def main() -> int:
    result = subprocess.run(["make", "-s", "-C", str(FIRMWARE), "size"], capture_output=True, text=True)
    if result.returncode != 0:
        print((result.stdout + result.stderr).strip().splitlines()[-1])
        return 0  # a missing toolchain is reported, not a failure of the benchmark run
    rows = [line.split() for line in result.stdout.splitlines() if line.strip()[:1].isdigit()]
    total = sum(int(r[0]) for r in rows)
    for r in rows:
        print(f"{Path(r[5]).name:16s} text {int(r[0]):6d} B  data {int(r[1]):4d} B  bss {int(r[2]):5d} B")
    print(f"firmware core for the Cortex-M7 (-Os, hard float): {total} bytes of code")
    return 0


if __name__ == "__main__":
    sys.exit(main())
