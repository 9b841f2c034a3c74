"""SIGINT, SIGTERM and SIGHUP end a run the same way: as a KeyboardInterrupt in the main thread, so that
every ``finally`` (results written, workers stopped, the robot disabled, the link closed) runs for each."""

import contextlib
import signal
import sys
import threading

STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)


class Stopped(KeyboardInterrupt):
    """A run ended by a signal; ``signum`` says which."""

    def __init__(self, signum: int):
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


_received: list[int] = []
"""The stop signals this process has received since :func:`install_stop_handlers`."""


def stop_in(error: BaseException | None) -> "Stopped | None":
    """The stop that ``error`` really is, or None: the :class:`Stopped` a signal raised somewhere under it,
    or, where a signal came and its exception was lost, a new one. A C extension that a signal handler
    raises inside returns with the exception set (numba's dispatcher: a SystemError caused by it) or drops
    it (pybind11 trying an overload's argument conversions: a TypeError of its own)."""
    seen = set()
    while error is not None and id(error) not in seen:
        if isinstance(error, Stopped):
            return error
        seen.add(id(error))
        error = error.__cause__ or error.__context__
    return Stopped(_received[-1]) if _received else None


def raise_if_stopped() -> None:
    """Raises :class:`Stopped` if a stop signal came whose exception something swallowed."""
    if _received:
        raise Stopped(_received[-1])


def _raise_stopped(signum, _frame) -> None:
    _received.append(signum)
    raise Stopped(signum)


def install_stop_handlers() -> None:
    """Each stop signal raises :class:`Stopped` in the main thread, also where the shell started us with
    SIGINT ignored (a background job) and a robot must still stop on Ctrl-C."""
    _received.clear()
    for signum in STOP_SIGNALS:
        signal.signal(signum, _raise_stopped)


@contextlib.contextmanager
def stop_signals_deferred():
    """Holds the stop signals back for the block (clean-up that must finish) and raises :class:`Stopped`
    after it, unless a KeyboardInterrupt is already on its way. Only the main thread gets signals."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    pending: list[int] = []
    previous = {s: signal.signal(s, lambda signum, _f: pending.append(signum)) for s in STOP_SIGNALS}
    try:
        yield
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)
    if pending and not isinstance(sys.exc_info()[1], KeyboardInterrupt):
        raise Stopped(pending[0])
