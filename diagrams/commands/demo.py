"""``ckm demo``: every registered experiment's demo, its results beside the paper's, files under --out."""

from diagrams.checks import writable_dir
from diagrams.commands.common import emit, robot_params
from diagrams.experiments import registry
from diagrams.options import JOBS, add_json, add_out, add_robot

HELP = "the main simulated experiments, results beside the paper's"


def run(args) -> None:
    robot = robot_params(args)
    out = writable_dir("--out", args.out)
    payload, texts = {}, []
    for name in registry.names():
        payload[name], text = registry.get(name).demo(out, args.jobs, robot)
        texts.append(text)
    emit(args, payload, "\n\n".join(texts))


def register(sub) -> None:
    p = sub.add_parser("demo", help=HELP, description=HELP)
    add_json(p, False)
    add_robot(p)
    add_out(p)
    p.add_argument("--jobs", type=JOBS, default=2, help="trials in parallel processes, 1-64 (default 2)")
    p.set_defaults(func=run)
