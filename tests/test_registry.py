"""The experiment seam: a toy experiment, one folder (``tests/toy_experiment``) plus one registry line, runs
through ``ckm toy``, ``ckm campaign toy`` and ``ckm config toy`` with no other file touched."""

import json

import numpy as np
import pytest

from diagrams import cli
from diagrams.experiments import registry


@pytest.fixture
def toy(monkeypatch):
    monkeypatch.setitem(registry.EXPERIMENTS, "toy", "toy_experiment")  # the one line
    return registry.get("toy")


def _walk(seed: int, dims: int) -> float:
    """The toy's walk, computed here independently of its module."""
    steps = np.random.default_rng(seed).choice([-0.01, 0.01], (100, dims))
    return float(np.linalg.norm(steps.sum(0)))


def test_a_registered_experiment_runs_through_campaign(toy, tmp_path, capsys):
    out = tmp_path / "campaign"
    status = cli.main(
        ["campaign", "toy", "--trials", "4", "--seed", "7", "--jobs", "1", "--out", str(out), "--json"]
    )
    assert status == 0, capsys.readouterr().err
    payload = json.loads(capsys.readouterr().out)
    assert payload["experiment"] == "toy" and payload["finished_trials"] == 8
    for record in payload["trials"]:
        distance = _walk(record["seed"], record["case"]["dims"])
        assert record["metrics"]["distance"] == pytest.approx(distance)
        assert record["success"] == (distance <= 0.15)
    groups = {g["case"]["dims"]: g for g in payload["groups"]}
    assert groups[1]["successes"] == sum(_walk(7 + k, 1) <= 0.15 for k in range(4))
    # a rerun finds every trial finished and runs none
    assert (
        cli.main(["campaign", "toy", "--trials", "4", "--seed", "7", "--jobs", "1", "--out", str(out)]) == 0
    )
    assert "resuming: 8 of 8 trials" in capsys.readouterr().err


def test_a_registered_experiment_is_a_command_with_a_sweep_and_a_config(toy, tmp_path, capsys):
    out = tmp_path / "walk"
    assert cli.main(["toy", "--dims", "2", "--trials", "3", "--jobs", "1", "--out", str(out)]) == 0
    payload = json.loads((out / "walk.json").read_text())
    means = np.mean([_walk(k, 2) for k in range(3)])
    assert payload["results"]["2"]["mean_distance"] == pytest.approx(means)
    assert sorted(p.name for p in out.glob("walk_*.json")) == [
        "walk_2d_1.json",
        "walk_2d_2.json",
        "walk_2d_3.json",
    ]
    capsys.readouterr()
    argv = [
        "campaign",
        "toy",
        "--sweep",
        "step=0.01,0.5",
        "--trials",
        "2",
        "--jobs",
        "1",
        "--out",
        str(tmp_path / "c"),
    ]
    assert cli.main([*argv, "--json"]) == 0
    groups = json.loads(capsys.readouterr().out)["groups"]
    assert {g["variant"]["step"] for g in groups} == {0.01, 0.5}
    for g in groups:  # the distance scales with the step: 50 times the 0.01 m walk's
        scale = g["variant"]["step"] / 0.01
        assert g["successes"] == sum(scale * _walk(k, g["case"]["dims"]) <= 0.15 for k in range(2))
    assert cli.main(["config", "toy"]) == 0
    text = capsys.readouterr().out
    assert "# Length of one step. Allowed: 0 to 1 m." in text and "step: 0.01" in text
    assert cli.main(["toy", "--scenario-text", "{step: 2}"]) == 2
    assert "step = 2.0; allowed: 0 to 1 m" in capsys.readouterr().err


def test_every_built_in_experiment_declares_its_hooks():
    for name in registry.names():
        exp = registry.get(name)
        assert exp.name == name and exp.json_name and exp.help and exp.success_means
        scenario = exp.scenario_type()()
        exp.validate(scenario)  # the defaults are valid
        assert registry.EXPERIMENTS[name].startswith("diagrams.experiments.")
    with pytest.raises(ValueError, match="experiment 'dance'; allowed: heart, velocity, plug"):
        registry.get("dance")
