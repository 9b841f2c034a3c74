"""``ckm config robot|calibrate-robot|heart|plug|velocity``: the complete default YAML, every field with its
help, unit and allowed range as comments; a user starts their own file from it."""

import dataclasses

import yaml

from diagrams.experiments import registry

HELP = "print the complete default YAML of the robot or an experiment's scenario, commented"


def _leaf(name: str, value, pad: str) -> list[str]:
    if isinstance(value, list) and any(isinstance(v, dict) for v in value):
        text = yaml.safe_dump({name: value}, default_flow_style=False, sort_keys=False).rstrip()
        return [pad + line for line in text.split("\n")]
    flow = yaml.safe_dump(value, default_flow_style=True, width=10_000).split("\n")[0]
    return [f"{pad}{name}: {flow}"]


def commented_yaml(obj, plain: dict, indent: int = 0) -> list[str]:
    """``obj``'s fields as YAML (their values from ``plain``, its typed dump), each under its comment."""
    from ckm_drake import declared

    pad = " " * indent
    docs = declared.docstrings(type(obj))
    lines = []
    for f in dataclasses.fields(obj):
        value = getattr(obj, f.name)
        meta = f.metadata
        comment = docs.get(f.name, "")
        if any(meta.get(k) is not None for k in ("range", "choices")) or meta.get("note"):
            comment += f"{' ' if comment else ''}Allowed: {declared.allowed(meta)}."
        elif meta.get("unit"):
            comment += f" [{meta['unit']}]"
        for line in _wrap(comment, 100 - indent):
            lines.append(f"{pad}# {line}")
        if dataclasses.is_dataclass(value):
            lines.append(f"{pad}{f.name}:")
            lines += commented_yaml(value, plain[f.name], indent + 2)
        else:
            lines += _leaf(f.name, plain[f.name], pad)
    return lines


def _wrap(text: str, width: int) -> list[str]:
    import textwrap

    return textwrap.wrap(text, width) if text else []


def default_yaml(name: str) -> str:
    from pydrake.common.yaml import yaml_dump_typed

    if name == "robot":
        from ckm_drake.params import RobotParams

        obj = RobotParams()
        title = "robot parameters (--robot FILE)"
    elif name == "calibrate-robot":
        from diagrams.calibration.robot_session import RobotCalibrationScenario

        obj = RobotCalibrationScenario()
        title = "the robot calibration session (--scenario FILE; `ckm calibrate robot`)"
    else:
        exp = registry.get(name)
        obj = exp.scenario_type()()
        title = f"the {name} scenario (--scenario FILE; `ckm {name}`)"
    plain = yaml.safe_load(yaml_dump_typed(obj))
    head = [f"# ckm config {name}: every field of {title}, at its default, in SI units."]
    return "\n".join(head + commented_yaml(obj, plain)) + "\n"


def run(args) -> None:
    print(default_yaml(args.what), end="")


def register(sub) -> None:
    p = sub.add_parser("config", help=HELP, description=HELP)
    p.add_argument("what", choices=["robot", "calibrate-robot", *registry.names()])
    p.set_defaults(func=run)
