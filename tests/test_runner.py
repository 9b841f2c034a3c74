"""The shared runner's pieces: parallel runs that stop at the first failure, whole-or-nothing results,
flushed CSV rows, the frame logger's rows, and the tip estimate's error."""

import json
import multiprocessing
import os
import time

import numpy as np
import pytest
from pydrake.math import RigidTransform
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from diagrams import runner


def _work(item):
    kind, value = item
    if kind == "fail":
        time.sleep(value)
        raise RuntimeError("this run failed")
    time.sleep(value)
    return os.getpid()


def test_a_failing_worker_stops_the_pool_promptly():
    work = [("fail", 0.2)] + [("sleep", 30.0)] * 5
    start = time.monotonic()
    with pytest.raises(RuntimeError, match="this run failed"):
        for _ in runner.run_parallel(_work, work, jobs=2):
            pass
    assert time.monotonic() - start < 15  # not the 30 s of the other runs
    deadline = time.monotonic() + 10
    while multiprocessing.active_children() and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not multiprocessing.active_children()  # the pool's workers are gone


def test_parallel_results_are_all_there():
    pids = list(runner.run_parallel(_work, [("sleep", 0.01)] * 4, jobs=2))
    assert len(pids) == 4 and os.getpid() not in pids  # ran in worker processes
    assert list(runner.run_parallel(_work, [("sleep", 0.0)], jobs=2)) == [os.getpid()]  # one: in process


def test_results_are_written_whole(tmp_path):
    path = tmp_path / "r.json"
    runner.write_json(path, {"a": 1})
    runner.write_json(path, {"a": 2, "b": [1, 2]})
    assert json.loads(path.read_text()) == {"a": 2, "b": [1, 2]}
    assert [p.name for p in tmp_path.iterdir()] == ["r.json"]  # no temporary file left


def test_csv_rows_reach_the_disk_as_they_are_written(tmp_path):
    path = tmp_path / "log.csv"
    with runner.csv_log(path, ["t_s", "x"]) as (sink, rows):
        sink([0.0, 1.5])
        sink([0.1, 2.5])
        assert path.read_text().splitlines() == ["t_s,x", "0.0,1.5", "0.1,2.5"]  # while still open
    assert rows == [[0.0, 1.5], [0.1, 2.5]]


def test_frame_logger_rows_and_the_estimate_error():
    rows = []
    inputs = [runner.LogInput("a", ["a0", "a1"]), *runner.ESTIMATE_INPUTS]
    builder = DiagramBuilder()
    logger = builder.AddSystem(runner.FrameLogger(inputs, period=0.1, offset=0.0, sink=rows.append))
    source = builder.AddSystem(ConstantVectorSource([3.0, 4.0]))
    builder.Connect(source.get_output_port(), logger.GetInputPort("a"))
    diagram = builder.Build()
    simulator = Simulator(diagram)
    ctx = logger.GetMyContextFromRoot(simulator.get_mutable_context())
    logger.GetInputPort("X_WT_estimated").FixValue(ctx, RigidTransform([0.1, 0.0, 0.6]))
    logger.GetInputPort("X_WT_true").FixValue(ctx, RigidTransform([0.1, 0.003, 0.596]))
    simulator.AdvanceTo(0.35)
    assert [r[0] for r in rows] == pytest.approx([0.0, 0.1, 0.2, 0.3])
    assert rows[0][1:] == pytest.approx([3.0, 4.0, 0.1, 0.0, 0.6, 0.1, 0.003, 0.596])
    columns = runner.log_columns(inputs)
    error = runner.estimate_error(np.array(rows), columns)
    assert error["tip_rms_mm"] == pytest.approx(5.0) and error["tip_max_mm"] == pytest.approx(5.0)
    unknown = np.array(rows)
    unknown[:, columns.index("tip_x")] = np.nan  # the hardware has no truth
    assert runner.estimate_error(unknown, columns) == {"tip_rms_mm": None, "tip_max_mm": None}
    late = np.array(rows)
    late[:2, columns.index("est_x")] += 1.0  # a metre off during the first two rows (a settle): left out
    assert runner.estimate_error(late, columns, start=0.15)["tip_max_mm"] == pytest.approx(5.0)
    trials = [{"estimate_error": {"tip_rms_mm": 3.0, "tip_max_mm": 5.0}},
              {"estimate_error": {"tip_rms_mm": 4.0, "tip_max_mm": 9.0}}]  # fmt: skip
    summary = runner.estimate_summary(trials)
    assert summary == {"estimate_error_rms_mm": pytest.approx(12.5**0.5), "estimate_error_max_mm": 9.0}


def test_a_signal_that_lands_inside_a_c_extension_still_stops_the_run():
    """A stop signal raised inside numba's dispatcher (compiling a kernel on its first call) comes out of
    the simulator as a SystemError caused by the Stopped: the runner raises the Stopped itself, so that
    every `except KeyboardInterrupt` (results written, status 'interrupted') and the exit status 130
    follow; any other SystemError is left as it is."""
    import signal

    from pydrake.systems.analysis import Simulator
    from pydrake.systems.framework import DiagramBuilder, LeafSystem

    from diagrams.runner import advance
    from diagrams.signals import Stopped, stop_in

    class Jit(LeafSystem):
        def __init__(self, error):
            super().__init__()
            self._error = error
            self.DeclarePeriodicPublishEvent(0.1, 0.05, self._publish)

        def _publish(self, context):
            if context.get_time() > 0.2:
                raise self._error

    def run(error):
        builder = DiagramBuilder()
        builder.AddSystem(Jit(error))
        diagram = builder.Build()
        advance(Simulator(diagram), diagram, 1.0, chunk=0.1)

    def wrapped(signum):
        try:
            raise Stopped(signum)
        except Stopped as stop:
            try:
                raise SystemError("CPUDispatcher(...) returned a result with an exception set") from stop
            except SystemError as e:
                return e

    with pytest.raises(Stopped) as caught:
        run(wrapped(signal.SIGINT))
    assert caught.value.signum == signal.SIGINT
    with pytest.raises(SystemError):
        run(SystemError("a real one"))
    assert stop_in(wrapped(signal.SIGTERM)).signum == signal.SIGTERM and stop_in(ValueError()) is None


def test_a_signal_whose_exception_an_extension_dropped_still_stops_the_run():
    """pybind11 trying an overload's argument conversions drops the Stopped a signal raised there and
    reports a TypeError of its own (seen in a fresh clone under SIGTERM), or nothing at all: the signal's
    record stops the run as the signal."""
    import signal

    from pydrake.systems.analysis import Simulator
    from pydrake.systems.framework import DiagramBuilder, LeafSystem

    from diagrams import signals
    from diagrams.runner import advance

    class Swallowing(LeafSystem):
        def __init__(self, error, signalled=True):
            super().__init__()
            self._error, self._signalled = error, signalled
            self.DeclarePeriodicPublishEvent(0.1, 0.05, self._publish)

        def _publish(self, context):
            if self._signalled and context.get_time() > 0.2 and not signals._received:
                signals._received.append(signal.SIGTERM)  # as the handler does, its exception then lost
                if self._error is not None:
                    raise self._error

    def run(error, signalled=True):
        builder = DiagramBuilder()
        builder.AddSystem(Swallowing(error, signalled))
        diagram = builder.Build()
        advance(Simulator(diagram), diagram, 1.0, chunk=0.1)

    try:
        for error in (TypeError("SetFromVector(): incompatible function arguments"), None):
            with pytest.raises(signals.Stopped) as caught:
                run(error)
            assert caught.value.signum == signal.SIGTERM
            signals._received.clear()
        run(None, signalled=False)  # no signal: runs to its end
        signals.install_stop_handlers()
        assert signals.stop_in(TypeError()) is None  # a new command starts with none received
    finally:
        signals._received.clear()
        for signum in signals.STOP_SIGNALS:
            signal.signal(signum, signal.default_int_handler if signum == signal.SIGINT else signal.SIG_DFL)
