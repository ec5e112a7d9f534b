"""Progress of a sweep: a rich bar on a terminal, plain lines otherwise."""

from __future__ import annotations

import sys
import time


class NullProgress:
    def start(self, label):
        pass

    def add_total(self, n):
        pass

    def advance(self, n=1):
        pass

    def stop(self, outcome="done"):
        pass


class PlainProgress:
    """A line every few seconds: points done, rate, time left."""

    def __init__(self, stream=None, every: float = 5.0):
        self.stream = stream or sys.stdout
        self.every = every

    def start(self, label):
        self.label, self.total, self.done = label, 0, 0
        self.t0 = self.last = time.monotonic()

    def add_total(self, n):
        self.total += n

    def advance(self, n=1):
        self.done += n
        now = time.monotonic()
        if now - self.last >= self.every:
            self.last = now
            self._line(now)

    def _line(self, now, outcome=None):
        rate = self.done / max(now - self.t0, 1e-9)
        left = (self.total - self.done) / rate if rate > 0 else float("nan")
        tail = f"{outcome} after {now - self.t0:.1f} s" if outcome else f"{left:.0f} s left"
        print(f"{self.label}: {self.done}/{self.total} runs, {rate:.1f} runs/s, {tail}", file=self.stream, flush=True)

    def stop(self, outcome="done"):
        """The last line: ``done``, or ``stopped``/``failed`` for a sweep that did not finish."""
        self._line(time.monotonic(), outcome)


class RichProgress:
    """A rich progress bar with points done, rate and time left."""

    def start(self, label):
        from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn

        class Rate(TextColumn):
            def render(self, task):
                from rich.text import Text

                speed = task.finished_speed or task.speed
                return Text(f"{speed:.1f} runs/s" if speed else "- runs/s")

        self.progress = Progress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), Rate(""), TimeRemainingColumn())
        self.progress.start()
        self.task = self.progress.add_task(label, total=0)

    def add_total(self, n):
        t = self.progress.tasks[0]
        self.progress.update(self.task, total=(t.total or 0) + n)

    def advance(self, n=1):
        self.progress.advance(self.task, n)

    def stop(self, outcome="done"):
        if outcome != "done":
            t = self.progress.tasks[0]
            self.progress.update(self.task, description=f"{t.description} ({outcome})")
        self.progress.stop()


def make_progress(quiet: bool = False, stream=None):
    if quiet:
        return NullProgress()
    stream = stream or sys.stdout
    return RichProgress() if stream.isatty() else PlainProgress(stream)
