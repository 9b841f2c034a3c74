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
