"""The ckm command line, run as a user would."""

import json
import subprocess
import sys

import numpy as np
import pytest

from ckm_drake.params import PAPER_START_Q, RobotParams


def ckm(*args):
    return subprocess.run([sys.executable, "-m", "diagrams.cli", *args], capture_output=True, text=True)


def test_fk_json():
    r = ckm("fk", "--q", ",".join(str(v) for v in PAPER_START_Q), "--json")
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    np.testing.assert_allclose(out["position"], [0.2796, -0.1015, 0.5868], atol=1e-4)
    R = np.array(out["rotation"])
    np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-12)


def test_ik_then_fk_round_trip():
    r = ckm("ik", "--target", "0.1,0.05,0.6", "--json")
    assert r.returncode == 0, r.stderr
    q = json.loads(r.stdout)["q"]
    r2 = ckm("fk", "--q", ",".join(map(str, q)), "--json")
    np.testing.assert_allclose(json.loads(r2.stdout)["position"], [0.1, 0.05, 0.6], atol=1e-5)


def test_cables_json():
    r = ckm("cables", "--q", ",".join(str(v) for v in PAPER_START_Q), "--json")
    out = json.loads(r.stdout)
    # eq. 9 written out: cable i of a module at angle b_i on the plates: l (1 - kappa d_C cos(b_i - phi))
    expected = []
    for i, module in enumerate(RobotParams().modules):
        phi, kappa, length = PAPER_START_Q[3 * i : 3 * i + 3]
        for b in np.radians(module.cable_angles_deg):
            expected.append(length * (1 - kappa * module.cable_offset * np.cos(b - phi)))
    np.testing.assert_allclose(out["cable_lengths"], expected, atol=1e-12)
    # a slider pulls its cable in by what it is longer than straight (home offsets 0)
    np.testing.assert_allclose(out["slider_displacements"], 0.17 - np.array(expected), atol=1e-12)


@pytest.mark.parametrize(
    "args, message",
    [
        (["ik", "--target", "1,1,0"], "no configuration inside the limits"),
        (["fk", "--q", "0,1,2"], "expected 9 comma-separated numbers"),
        (["fk", "--q", "0,9.3,0.17,0,0,0.17,0,0,0.17"], "bending angle"),
        (["cables", "--q", "a,b"], "expected 9"),
    ],
)
def test_errors_go_to_stderr_with_nonzero_exit(args, message):
    r = ckm(*args)
    assert r.returncode == 2
    assert message in r.stderr and r.stdout == ""


def test_every_subcommand_has_help():
    for sub in ("fk", "ik", "cables", "velocity", "demo"):
        r = ckm(sub, "--help")
        assert r.returncode == 0 and "--json" in r.stdout


def test_velocity_writes_files(tmp_path):
    r = ckm("velocity", "--out", str(tmp_path), "--duration", "0.2", "--dt", "0.004", "--json")
    assert r.returncode == 0, r.stderr
    payload = json.loads(r.stdout)
    assert len([r for d in payload["results"].values() for r in d["runs"]]) == 6
    for name in ("velocity_kinematics.json", "velocity_kinematics.csv", "velocity_kinematics.png"):
        assert (tmp_path / name).stat().st_size > 0


@pytest.mark.parametrize("mode", ["kinematic", "tendon"])
def test_show_records_self_contained_html(tmp_path, mode):
    html = tmp_path / "show.html"
    r = ckm("show", "--mode", mode, "--duration", "0.2", "--record", str(html), "--json")
    assert r.returncode == 0, r.stderr
    assert "http://localhost:" in r.stderr  # bound to localhost, URL printed
    out = json.loads(r.stdout)
    np.testing.assert_allclose(out["tip_position"], [0, 0, 0.67], atol=1e-3)
    text = html.read_text()
    assert html.stat().st_size > 100_000 and "<html" in text.lower()
