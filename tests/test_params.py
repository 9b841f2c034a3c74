import pytest

from ckm_drake.params import CkmParams, RobotParams, load_robot_params


def test_defaults_are_the_papers():
    p = RobotParams()
    assert p.lengths == [0.17, 0.17, 0.17]
    assert p.connector_lengths == [0.07, 0.09]
    assert p.limits.max_bending_deg == 90.0 and p.limits.spring_travel == 0.02


def test_yaml_round_trip(tmp_path):
    f = tmp_path / "robot.yaml"
    f.write_text("connector_lengths: [0.05, 0.08]\nlimits:\n  spring_travel: 0.015\n")
    p = load_robot_params(f)
    assert p.connector_lengths == [0.05, 0.08] and p.limits.spring_travel == 0.015
    assert p.lengths == [0.17] * 3


def test_bad_values_name_the_field():
    with pytest.raises(ValueError, match=r"modules\[0\].length = -0.1"):
        RobotParams(modules=[CkmParams(length=-0.1), CkmParams(), CkmParams()])
    with pytest.raises(ValueError, match="connector_lengths has 1 entries; 2 needed"):
        RobotParams(connector_lengths=[0.07])


def _keys(tree, prefix=""):
    """Every field path of a nested dict (lists of dicts by index)."""
    out = set()
    items = tree.items() if isinstance(tree, dict) else enumerate(tree) if isinstance(tree, list) else []
    for key, value in items:
        path = f"{prefix}.{key}" if prefix else str(key)
        if isinstance(value, dict) or (isinstance(value, list) and value and isinstance(value[0], dict)):
            out |= _keys(value, path)
        else:
            out.add(path)
    return out


def test_scenario_yaml_spells_out_every_default():
    """diagrams/scenarios/heart.yaml lists each field of HeartScenario once, at its default value."""
    import dataclasses

    import yaml

    from diagrams.experiments.heart.scenario import SCENARIOS, HeartScenario, load_scenario

    path = SCENARIOS / "heart.yaml"
    assert load_scenario(path) == HeartScenario()
    written = _keys(yaml.safe_load(path.read_text()))
    assert written == _keys(dataclasses.asdict(HeartScenario()))


def test_tool_mounts_are_data_shared_by_the_plant():
    """Each tool has its own pose on the tip; the plant's frames are at exactly those poses."""
    import numpy as np
    from pydrake.systems.framework import DiagramBuilder

    from ckm_drake.params import ToolMount, ToolParams
    from ckm_drake.plant import PlantParams, add_ckm_plant

    tools = ToolParams(camera=ToolMount(xyz=[0.03, -0.01, 0.02], rpy_deg=[10.0, -20.0, 90.0]))
    robot = RobotParams(tools=tools)
    ckm = add_ckm_plant(DiagramBuilder(), robot, PlantParams(mode="kinematic"))
    poses = {}
    for name in ("laser", "camera", "gripper"):
        frame = ckm.plant.GetFrameByName(name)
        assert frame.body().name() == ckm.plant.GetFrameByName("tip").body().name()
        X_TE = (
            ckm.plant.GetFrameByName("tip").GetFixedPoseInBodyFrame().inverse()
            @ frame.GetFixedPoseInBodyFrame()
        )
        np.testing.assert_allclose(X_TE.GetAsMatrix4(), robot.tools.X_TE(name), atol=1e-12)
        poses[name] = X_TE.GetAsMatrix4()
    assert not np.allclose(poses["camera"], poses["laser"]) and not np.allclose(
        poses["gripper"], poses["laser"]
    )
    R = poses["camera"][:3, :3]  # roll 10, pitch -20, yaw 90 (extrinsic x, y, z): Rz Ry Rx
    c, s = np.cos, np.sin
    r, p, y = np.radians([10.0, -20.0, 90.0])
    Rx = np.array([[1, 0, 0], [0, c(r), -s(r)], [0, s(r), c(r)]])
    Ry = np.array([[c(p), 0, s(p)], [0, 1, 0], [-s(p), 0, c(p)]])
    Rz = np.array([[c(y), -s(y), 0], [s(y), c(y), 0], [0, 0, 1]])
    np.testing.assert_allclose(R, Rz @ Ry @ Rx, atol=1e-12)
    with pytest.raises(ValueError, match="tool = 'drill'; allowed: laser, camera, gripper"):
        robot.tools.X_TE("drill")
