"""Guards that end every run: a budget of steps, of events and of wall time.

A run that would go on without end (a step held tiny by the excitation, a
chatter of events, a duration far beyond what the machine can step) ends
``failed`` with a message naming the guard and the time it reached, and
keeps what it computed.  The stepping loops pause every ``CHECK_STEPS``
steps and ``CHECK_EVENTS`` events (the compiled loop has no clock), the
guard is checked, and the loop goes on where it paused.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

from ..errors import ParameterError

#: the loops pause for a check at most this many steps (accepted and rejected) and events apart:
#: some hundredths of a second of work, and a pause costs microseconds (and, in a sweep's
#: chunk, its run's return to Python: the paper's maps log at most some 2000 events a run)
CHECK_STEPS = 5_000
CHECK_EVENTS = 5_000
#: defaults far beyond an ordinary run (a 10-s run takes hundreds of steps and
#: tens of events; the paper's rk4 run at 1e-6 s, ten million steps)
MAX_STEPS = 20_000_000
MAX_EVENTS = 1_000_000
MAX_WALL = 600.0
#: the default guard of a fixed-step run covers twice its steps up to this many (some 20 min of rk4)
MAX_FIXED_STEPS = 1_000_000_000


def _whole(name, value, default):
    if value is None:
        return default
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not value >= 1 or value != int(value):
        raise ParameterError(name, value, "a whole number >= 1 (or None for the default)")
    return int(value)


@dataclass
class Guard:
    """The guards of one run and its clock (started when the guard is made, and again when the
    run's loop starts: :meth:`start_clock`).

    ``max_steps``: steps, accepted and rejected (default ``MAX_STEPS``, or
    twice the fixed steps of the run where that is more, up to
    ``MAX_FIXED_STEPS``); ``max_events``:
    located events (``MAX_EVENTS``); ``max_wall``: seconds of wall time
    (``MAX_WALL``).
    """

    max_steps: int
    max_events: int
    max_wall: float
    t0: float

    @classmethod
    def make(cls, max_steps=None, max_events=None, max_wall=None, fixed_steps: float = 0.0) -> Guard:
        steps = _whole("max_steps", max_steps, max(MAX_STEPS, int(min(2.0 * fixed_steps, MAX_FIXED_STEPS))))
        events = _whole("max_events", max_events, MAX_EVENTS)
        if max_wall is None:
            wall = MAX_WALL
        elif isinstance(max_wall, bool) or not isinstance(max_wall, (int, float)) or not max_wall > 0:
            raise ParameterError("max_wall", max_wall, "a time in seconds > 0 (or None for the default)")
        else:
            wall = float(max_wall)
        return cls(steps, events, wall, time.monotonic())

    def start_clock(self) -> None:
        """Start the wall-time clock again: when the run's loop starts (a sweep sets up a chunk's runs
        before it runs any, and each run has its own ``max_wall``)."""
        self.t0 = time.monotonic()

    def step_budget(self, steps: float) -> float:
        """Steps after which the loop pauses next."""
        return float(min(steps + CHECK_STEPS, self.max_steps))

    def event_budget(self, events: float) -> float:
        """Events after which the loop pauses next."""
        return float(min(events + CHECK_EVENTS, self.max_events))

    def exceeded(self, steps: float, events: float, t: float) -> str | None:
        """The message of the guard a run has reached at time ``t``, or ``None``."""
        if steps >= self.max_steps:
            what = f"max_steps = {self.max_steps} (steps, accepted and rejected)"
        elif events >= self.max_events:
            what = f"max_events = {self.max_events} (events)"
        elif time.monotonic() - self.t0 > self.max_wall:
            what = f"max_wall = {self.max_wall:g} s (wall time)"
        else:
            return None
        name = what.split(" ", 1)[0]
        return f"Guard {what} reached at t = {t:.9g} s; the run was stopped there (raise {name} to go on)."


def fixed_steps(duration: float, dt: float) -> float:
    """Steps of a fixed-step run of ``duration`` (s); 0 for an adaptive one (``dt = 0``)."""
    return duration / dt if dt > 0.0 and math.isfinite(duration / dt) else 0.0
