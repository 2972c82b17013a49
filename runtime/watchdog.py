"""A wall-clock watchdog for robot calls: a call that takes too long is abandoned, not awaited.

Python cannot stop a function that is running, so each call runs on one worker thread (a
daemon, reused from call to call) and the caller waits at most the call's time limit for it.
A call over its limit raises `CallTimeout` in the caller; the worker is left to finish that
call on its own and a fresh worker serves the next one. Without a limit (`call_timeout` None
and no deadline) calls run directly in the caller's thread.
"""

from __future__ import annotations

import queue
import threading
import time
from collections.abc import Callable

#: Default limit of one robot call (`move`, `squeeze`, `push`, the factory), in seconds.
DEFAULT_CALL_TIMEOUT = 10.0


class CallTimeout(Exception):
    """A robot call did not return within its time limit (per call or per script)."""


class _Job:
    __slots__ = ("fn", "args", "done", "value", "error")

    def __init__(self, fn, args):
        self.fn, self.args = fn, args
        self.done = threading.Event()
        self.value = self.error = None


def _serve(jobs: queue.SimpleQueue) -> None:
    while True:
        job = jobs.get()
        if job is None:
            return
        try:
            job.value = job.fn(*job.args)
        except BaseException as e:  # noqa: BLE001 - handed to the waiting caller
            job.error = e
        job.done.set()


class Watchdog:
    """Runs calls under a per-call limit and an overall deadline (`time.monotonic()` seconds)."""

    def __init__(self, call_timeout: float | None = DEFAULT_CALL_TIMEOUT,
                 script_timeout: float | None = None):
        for name, value in (("call_timeout", call_timeout), ("script_timeout", script_timeout)):
            if value is not None and not value > 0:
                raise ValueError(f"{name} must be positive (or None for no limit), not {value!r}")
        self.call_timeout = call_timeout
        self.deadline = None if script_timeout is None else time.monotonic() + script_timeout
        self._jobs: queue.SimpleQueue | None = None

    def expired(self) -> bool:
        return self.deadline is not None and time.monotonic() >= self.deadline

    def _limit(self) -> tuple[float | None, str]:
        left = None if self.deadline is None else self.deadline - time.monotonic()
        if left is not None and (self.call_timeout is None or left < self.call_timeout):
            return left, f"the script's time limit ({max(left, 0.0):.3g} s were left)"
        if self.call_timeout is None:
            return None, "no limit"
        return self.call_timeout, f"the call time limit of {self.call_timeout:g} s"

    def call(self, fn: Callable, *args):
        limit, what = self._limit()
        if limit is None:
            return fn(*args)
        if limit <= 0:
            raise CallTimeout("not called: the script's time limit is used up")
        if self._jobs is None:
            self._jobs = queue.SimpleQueue()
            threading.Thread(target=_serve, args=(self._jobs,), daemon=True,
                             name="mplan-robot-call").start()
        job = _Job(fn, args)
        self._jobs.put(job)
        if not job.done.wait(limit):
            self._jobs.put(None)  # the worker stops once the abandoned call returns
            self._jobs = None
            raise CallTimeout(f"no answer within {what}")
        if job.error is not None:
            raise job.error
        return job.value


__all__ = ["CallTimeout", "DEFAULT_CALL_TIMEOUT", "Watchdog"]
