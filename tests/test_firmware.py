"""The firmware: its core's own C++ tests on the PC, and the cross-compile check for the Teensy's M7."""

import re
import shutil
import subprocess
from pathlib import Path

import pytest

FIRMWARE = Path(__file__).parent.parent / "firmware"


def _make(target: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        ["make", "-s", "-C", str(FIRMWARE), target], capture_output=True, text=True, timeout=300
    )


@pytest.mark.skipif(shutil.which("g++") is None or shutil.which("make") is None, reason="needs g++ and make")
def test_firmware_core_tests_pass_on_the_pc():
    result = _make("test")
    summary = re.search(r"(\d+) passed, (\d+) failed", result.stdout)
    assert result.returncode == 0 and summary, result.stdout + result.stderr
    assert int(summary.group(2)) == 0 and int(summary.group(1)) >= 40


@pytest.mark.skipif(
    shutil.which("arm-none-eabi-g++") is None,
    reason="no arm-none-eabi-g++ here (Debian: apt-get install gcc-arm-none-eabi libnewlib-arm-none-eabi "
    "libstdc++-arm-none-eabi-dev)",
)
def test_firmware_core_cross_compiles_for_the_cortex_m7():
    result = _make("size")
    assert result.returncode == 0, result.stdout + result.stderr
    text = re.findall(r"^\s*(\d+)\s+(\d+)\s+(\d+)", result.stdout, re.M)
    assert len(text) == 2 and all(int(t[0]) > 200 for t in text)  # real code in both objects


def test_make_firmware_says_what_is_missing_without_installing(tmp_path):
    """`make cross` with no cross compiler on the PATH names the packages instead of fetching anything."""
    result = subprocess.run(
        ["make", "-s", "-C", str(FIRMWARE), "cross", "ARM=arm-none-eabi-g++-that-is-not-here"],
        capture_output=True,
        text=True,
    )
    assert result.returncode != 0 and "apt-get install gcc-arm-none-eabi" in result.stdout + result.stderr


@pytest.mark.skipif(shutil.which("g++") is None or shutil.which("make") is None, reason="needs g++ and make")
def test_teensy_layer_compiles_against_the_teensyduino_calls_it_makes():
    result = _make("teensy-check")
    assert result.returncode == 0, result.stdout + result.stderr


@pytest.mark.skipif(shutil.which("g++") is None or shutil.which("make") is None, reason="needs g++ and make")
def test_the_pc_device_refuses_bad_options_in_one_line(tmp_path):
    from diagrams.firmware import firmware_device

    device = str(firmware_device())
    for args, message in [
        (["--link", str(tmp_path / "t"), "--drop", "2"], "--drop 2; allowed: 0 to 1"),
        (["--link", str(tmp_path / "t"), "--duration", "nan"], "--duration nan; allowed"),
        (["--drop", "0.1"], "--link PATH is required"),
        (["--link", str(tmp_path / "t"), "--frobnicate", "1"], "unknown option --frobnicate"),
        (["--link", "/proc/no/such/dir/link"], "cannot make the pty link"),
    ]:
        r = subprocess.run([device, *args], capture_output=True, text=True, timeout=10)
        assert r.returncode == 2 and message in r.stderr and len(r.stderr.strip().splitlines()) == 1, r.stderr
