"""``ckm campaign EXPERIMENT``: many randomized trials of a registered experiment with parameter sweeps;
resumable; local processes or Ray."""

from diagrams.checks import writable_dir
from diagrams.commands.common import emit, json_file
from diagrams.commands.experiment import add_experiment_options, load_scenario
from diagrams.experiments import registry

HELP = "many randomized trials of an experiment with parameter sweeps; resumable; local processes or Ray"


def run(args) -> None:
    from diagrams.campaign.plan import make_plan, parse_sweep
    from diagrams.campaign.run import run_campaign

    exp = registry.get(args.experiment)
    scenario = load_scenario(exp, args)
    if getattr(scenario, "station", None) is not None and scenario.station.on_hardware:
        raise ValueError(
            f"station.backend = {scenario.station.backend!r}; allowed: 'simulated' in a campaign"
        )
    if args.address and args.engine != "ray":
        raise ValueError(f"--address {args.address}: goes with --engine ray")
    if args.engine == "ray":
        from diagrams.campaign.engines import import_ray

        import_ray()  # a missing extra is refused here, before any trial
    cases = exp.cases(args)
    sweeps = [parse_sweep(text) for text in args.sweep]
    trials, seed = getattr(args, "trials", 1), getattr(args, "seed", 0)
    specs = make_plan(exp.name, scenario, exp.validate, sweeps, cases, trials, seed)
    for variant in {id(s.scenario): s.scenario for s in specs}.values():
        exp.check_before_start(variant)  # every variant's refusals before any trial
    json_path = json_file(args)
    writable_dir("--out", args.out)
    plan = {
        "sweeps": {s.field: list(s.values) for s in sweeps},
        "cases": cases,
        "trials_per_case": trials,
        "seed": seed,
        "scenario": args.scenario,
        "scenario_text": args.scenario_text,
    }
    payload, text = run_campaign(
        specs,
        args.out,
        engine=args.engine,
        jobs=args.jobs,
        address=args.address,
        json_path=json_path,
        plan=plan,
    )
    emit(args, payload, text)


def register(sub) -> None:
    p = sub.add_parser("campaign", help=HELP, description=HELP)
    experiments = p.add_subparsers(
        dest="experiment", required=True, metavar="EXPERIMENT", parser_class=type(p)
    )
    for name in registry.names():
        exp = registry.get(name)
        e = experiments.add_parser(name, help=exp.help, description=f"{HELP}: {exp.help}")
        add_experiment_options(e, exp, campaign=True)
        e.add_argument(
            "--sweep",
            action="append",
            default=[],
            metavar="FIELD=V1,V2,...",
            help="a scenario field and its values (a grid if repeated), e.g. plant.payload_scale=0.7,1,1.3",
        )
        e.add_argument("--engine", choices=["local", "ray"], default="local", help="local processes, or Ray")
        e.add_argument("--address", help="with --engine ray: the cluster to join (default: start one here)")
        e.set_defaults(func=run)
