"""The disk cache of solutions (``diagrams.solve_cache``) and the plug start it keeps between processes."""

import json

import numpy as np
import pytest

from diagrams import solve_cache


@pytest.fixture
def cache(tmp_path, monkeypatch):
    monkeypatch.setenv("CKM_DRAKE_CACHE", str(tmp_path / "cache"))
    return tmp_path / "cache"


def test_a_stored_value_comes_back_exactly_for_its_key_only(cache):
    value = {"q": [0.1, 1 / 3, -2.5e-17], "distance": 0.12999999999999995}
    solve_cache.store("thing", "key a", value)
    assert solve_cache.load("thing", "key a") == value  # floats round-trip bit for bit
    assert solve_cache.load("thing", "key b") is None
    assert solve_cache.load("other", "key a") is None
    (path,) = cache.iterdir()
    assert json.loads(path.read_text())["code"] == solve_cache.code_digest()


def test_a_broken_or_unwritable_cache_only_means_solving_again(cache, tmp_path, monkeypatch):
    solve_cache.store("thing", "k", [1.0])
    (path,) = cache.iterdir()
    path.write_text("{not json")
    assert solve_cache.load("thing", "k") is None
    path.write_text(json.dumps({"key": "k", "code": "another version", "value": [1.0]}))
    assert solve_cache.load("thing", "k") is None  # written by other code
    blocker = tmp_path / "file"
    blocker.write_text("")
    monkeypatch.setenv("CKM_DRAKE_CACHE", str(blocker / "below a file"))
    solve_cache.store("thing", "k", [1.0])  # no error
    assert solve_cache.load("thing", "k") is None


def test_the_plug_start_is_searched_once_then_read_from_disk(cache, monkeypatch):
    """A new process (the in-memory starts cleared) gets the same start without one IK solve; a changed
    start distance is another problem, searched again."""
    from ckm_drake.arc import UnreachableError
    from diagrams.experiments.plug import trial as experiment
    from diagrams.experiments.plug.scenario import load_scenario

    calls = []

    def fake_ik(robot, p_WE, **kwargs):  # reaches only 0.15 m or nearer the socket
        calls.append(p_WE)
        s = load_scenario()
        d = float(np.linalg.norm(p_WE - s.X_WR().translation()))
        if d > 0.15 + 1e-9:
            raise UnreachableError("too far")
        return np.full(6, d)

    monkeypatch.setattr(experiment, "inverse_kinematics", fake_ik)
    monkeypatch.setattr(experiment, "_STARTS", {})
    s = load_scenario(text="{start_distance: 0.2}")
    q, d = experiment.nominal_start(s)
    assert d == pytest.approx(0.15) and len(calls) == 6  # 0.20, 0.19, ... 0.15
    monkeypatch.setattr(experiment, "_STARTS", {})  # as in a new process
    q2, d2 = experiment.nominal_start(s)
    assert len(calls) == 6 and d2 == d and np.array_equal(q2, q)
    experiment.nominal_start(load_scenario(text="{start_distance: 0.17}"))
    assert len(calls) == 9
