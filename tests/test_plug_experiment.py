"""`ckm plug` end to end on the simulated station: one plug-in trial through the shipped detector, the
tracker, the sequencer, the camera twist to the base and the tendon plant; what it writes and what the
closed loop reached (the alignment through the camera alone)."""

import csv
import json

import numpy as np
import pytest

from ckm_drake.plug_task import Phase
from ckm_drake.socket_plug import BLADE_LENGTH
from diagrams.experiments.plug.scenario import DEFAULT_MODEL


@pytest.mark.skipif(not DEFAULT_MODEL.exists(), reason=f"no shipped detector at {DEFAULT_MODEL}")
def test_a_plugin_trial_aligns_through_the_camera_and_reports_its_outcome(run_cli, tmp_path):
    status, out, err = run_cli(
        "plug", "--task", "plugin", "--trials", "1", "--jobs", "1", "--seed", "3", "--out", str(tmp_path),
        "--json", str(tmp_path / "plug.json"), "--scenario-text", "{phase_timeout: 12.0, settle: 2.5}",
    )  # fmt: skip
    assert status == 0, err
    payload = json.loads((tmp_path / "plug.json").read_text())
    result = payload["results"]["plugin"]
    assert result["trials"] == 1 and payload["status"] == "complete"
    trial = result["trials_run"][0]
    # seed 3 is a success (the simulation is deterministic): every phase in order, the blades home
    assert trial["success"] and trial["reason"] == "" and trial["phase_reached"] == "done"
    assert result["successes"] == 1 and result["failures"] == {}
    assert "Table 5" in out and "paper" in out
    with open(tmp_path / "plugin_trial1.csv") as f:
        rows = list(csv.DictReader(f))
    phase = np.array([float(r["phase"]) for r in rows])
    visited = [int(p) for k, p in enumerate(phase) if k == 0 or p != phase[k - 1]]
    assert visited == [Phase.SETTLE, Phase.DETECT, Phase.ALIGN, Phase.STROKE, Phase.GRIP, Phase.RETREAT,
                       Phase.DONE]  # fmt: skip
    k = int(np.argmax(phase == Phase.STROKE))  # aligned through the camera: the point at its goal
    assert np.hypot(float(rows[k - 1]["du_px"]), float(rows[k - 1]["dv_px"])) < 1.5
    insertion = np.array([float(r["insertion_m"]) for r in rows])
    assert insertion[-1] >= 0.9 * BLADE_LENGTH and trial["insertion_depth_mm"] == pytest.approx(
        insertion[-1] * 1000, abs=0.5
    )
    assert float(rows[-1]["valve"]) == 0.0 and float(rows[-1]["grasp"]) == 0.0  # let go, and left it in


def test_the_unplug_align_goal_keeps_the_plug_inside_the_depth_range():
    """Unplug's servo reads the plug face's Z from the depth image: its align goal sits where the face
    is at least 15 mm beyond the depth's minimum range; plug-in's (Z from the slots) is the scenario's."""
    from ckm_drake.plug_task import desired_features
    from diagrams.experiments.plug.experiment import align_standoff, task_config
    from diagrams.experiments.plug.scenario import load_scenario

    s = load_scenario()
    unplug = task_config(s, "unplug")
    assert unplug.standoff > s.standoff and unplug.stroke == unplug.standoff
    assert desired_features(unplug, unplug.standoff)[1] == pytest.approx(s.camera.depth_min_range + 0.015)
    assert align_standoff(s, "plugin") == s.standoff
    far = load_scenario(text="{standoff: 0.15}")
    assert align_standoff(far, "unplug") == 0.15  # already far enough


def test_the_extended_gripper_rig_shortens_the_blind_end_of_the_unplug_stroke():
    """diagrams/scenarios/plug_extended_gripper.yaml: its start is reachable, and the last stretch of the
    unplug stroke, where the plug's back face is nearer than the depth's minimum range and the servo goes
    blind, is 2.3 cm long instead of the default rig's 8.2 cm."""
    from pathlib import Path

    from diagrams.experiments.plug.scenario import load_scenario
    from diagrams.experiments.plug.trial import X_TC, X_TG, nominal_start, target_offset

    def face_z_at_grasp(s) -> float:
        X_CG = (X_TC(s).inverse() @ X_TG(s)).GetAsMatrix4()
        return float((X_CG @ [0.0, 0.0, target_offset(s, "unplug"), 1.0])[2])

    path = Path(__file__).parents[1] / "diagrams" / "scenarios" / "plug_extended_gripper.yaml"
    rig = load_scenario(path)
    assert rig.robot.tools.gripper.xyz == [0.0, 0.0, 0.12] and rig.socket_xyz == [0.43, 0.0, 0.52]
    assert rig.robot.tools.camera.rpy_deg == load_scenario().robot.tools.camera.rpy_deg  # the rest kept
    nominal_start(rig)  # reachable: raises where it is not
    blind = rig.camera.depth_min_range - face_z_at_grasp(rig)
    default_blind = load_scenario().camera.depth_min_range - face_z_at_grasp(load_scenario())
    assert blind == pytest.approx(0.023, abs=1e-3) and default_blind == pytest.approx(0.082, abs=1e-3)


def test_a_held_plug_is_off_only_where_parallel_jaws_let_it_be():
    """Plug-in's grasp offset: the jaws close along their y, so they centre the plug along y and square it
    about x and z; it sits off along x and z (within grasp_jitter) and pivots about y (grasp_jitter_deg)."""
    from pydrake.math import RollPitchYaw

    from diagrams.experiments.plug.scenario import load_scenario
    from diagrams.experiments.plug.trial import draw_trial

    s = load_scenario()
    offsets, turns = [], []
    for seed in range(12):
        X_GH = draw_trial(s, "plugin", seed).X_GH_held
        offsets.append(X_GH.translation())
        turns.append(np.degrees(RollPitchYaw(X_GH.rotation()).vector()))
    offsets, turns = np.array(offsets), np.array(turns)
    assert np.all(offsets[:, 1] == 0.0) and np.all(turns[:, [0, 2]] == 0.0)
    assert np.all(np.abs(offsets[:, [0, 2]]) <= s.grasp_jitter) and np.all(np.abs(turns[:, 1]) <= 2.0)
    assert np.ptp(offsets[:, 0]) > s.grasp_jitter and np.ptp(turns[:, 1]) > 2.0  # and they do vary
    assert draw_trial(s, "unplug", 0).X_GH_held.IsExactlyIdentity()
