"""What every command does alike: its robot, its output on stdout, its --json FILE."""

import json

from diagrams.checks import existing_file, one_line, writable_file


def robot_params(args):
    """``--robot FILE`` loaded and checked, or None where it is not given."""
    from ckm_drake.params import load_robot_params

    if getattr(args, "robot", None) is None:
        return None
    from diagrams.scenario_yaml import check_unique_keys

    check_unique_keys("--robot", existing_file("--robot", args.robot).read_text())
    try:
        return load_robot_params(args.robot)
    except Exception as e:  # noqa: BLE001 - YAML syntax, unknown fields, wrong types and bad values alike
        raise ValueError(f"--robot {args.robot}: {one_line(e)}") from e


def robot_or_default(args):
    from ckm_drake.params import RobotParams

    return robot_params(args) or RobotParams()


def emit(args, payload: dict, text: str) -> None:
    print(json.dumps(payload) if args.json is True else text)


def json_file(args) -> str | None:
    """``--json FILE`` (checked for writing, not yet written), or None for a plain ``--json``/none."""
    if isinstance(args.json, str):
        writable_file("--json", args.json)
        return args.json
    return None
