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


def stop_in(error: BaseException | None) -> "Stopped | None":
    """The :class:`Stopped` a signal raised somewhere under ``error``, or None. A C extension that a signal
    handler raises inside (numba's dispatcher, compiling a kernel on its first call) returns with the
    exception set, and Python reports a SystemError caused by it: the run was still stopped by a signal."""
    seen = set()
    while error is not None and id(error) not in seen:
        if isinstance(error, Stopped):
            return error
        seen.add(id(error))
        error = error.__cause__ or error.__context__
    return None


def _raise_stopped(signum, _frame) -> None:
    raise Stopped(signum)


def install_stop_handlers() -> None:
    """Each stop signal raises :class:`Stopped` in the main thread, also where the shell started us with
    SIGINT ignored (a background job) and a robot must still stop on Ctrl-C."""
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
