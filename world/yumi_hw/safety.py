"""Make sure the arms stop however the process ends: signals unwind the stack, atexit closes the backend.

Signal handlers never talk to the controller themselves (they may interrupt an RWS call half-way); they raise
``KeyboardInterrupt`` (SIGINT) or ``SystemExit`` (SIGTERM, SIGHUP) so that the ``except``/``finally`` blocks of
:meth:`YumiRobot.execute` and the world's context manager stop EGM and RAPID on the way out, and ``atexit`` closes
whatever is still connected. The exception is also remembered, so one swallowed by a library's bare ``except:``
is raised again at the next streaming cycle (:func:`raise_pending`).
"""

from __future__ import annotations

import atexit
import logging
import signal
import threading
from typing import Callable

log = logging.getLogger(__name__)
_SIGNALS = tuple(s for s in (getattr(signal, "SIGINT", None), getattr(signal, "SIGTERM", None),
                             getattr(signal, "SIGHUP", None)) if s is not None)


_pending: list[BaseException] = []  # a signal's exception until it is known to have been delivered


def _unwind(signum, frame):
    exc = KeyboardInterrupt() if signum == signal.SIGINT else SystemExit(128 + signum)
    _pending[:] = [exc]
    raise exc


def raise_pending() -> None:
    """Raise again a signal's exception that a bare ``except:`` swallowed (abb-robot-client 0.4.0 wraps its EGM
    ``recvfrom``/``sendto`` in one). The streaming loop calls this every cycle, and ``execute`` after the stream
    and after its stop path (a swallowed ``sendto`` ends the stream early as a failed send)."""
    if _pending:
        raise _pending.pop()


def clear_pending() -> None:
    """The signal's exception is being handled (or is stale): forget it."""
    _pending.clear()


class StopGuard:
    """Installs the handlers and the atexit hook while a backend is connected; ``on_exit`` must be idempotent."""

    def __init__(self, on_exit: Callable[[], None]):
        self._on_exit = on_exit
        self._previous: dict[int, object] = {}
        self.installed = False

    def install(self) -> None:
        if self.installed:
            return
        atexit.register(self._at_exit)
        if threading.current_thread() is threading.main_thread():
            for s in _SIGNALS:
                self._previous[s] = signal.signal(s, _unwind)
        else:
            log.warning("not on the main thread: SIGINT/SIGTERM handlers not installed, relying on atexit")
        self.installed = True

    def uninstall(self) -> None:
        if not self.installed:
            return
        atexit.unregister(self._at_exit)
        for s, prev in self._previous.items():
            signal.signal(s, prev)
        self._previous.clear()
        self.installed = False

    def _at_exit(self) -> None:
        try:
            self._on_exit()
        except Exception:  # at exit nobody can handle it any more: log it
            log.exception("stopping the robot at exit failed")
