"""Progress display of the report's stages: rich bars on a terminal, lines otherwise, or none."""

from __future__ import annotations

import sys
import time
from contextlib import contextmanager

__all__ = ["Progress"]


class _Stage:
    def __init__(self):
        self.notes: list[str] = []

    def note(self, text: str) -> None:
        self.notes.append(text)


class _Open:
    """A stage that runs elsewhere (a worker process); :meth:`done` closes it."""

    def __init__(self, progress: "Progress", name: str):
        self.progress, self.name = progress, name
        self.t0 = time.perf_counter()
        self.task = (progress._rich.add_task(name, total=1, note="")
                     if progress._rich is not None else None)

    def done(self, note: str = "") -> None:
        dt = time.perf_counter() - self.t0
        p = self.progress
        p.timings[self.name] = p.timings.get(self.name, 0.0) + dt
        if self.task is not None:
            p._rich.update(self.task, completed=1, note=note)
        elif not p.quiet:
            print(f"hsea-report: {self.name}: {note + ', ' if note else ''}{dt:.1f} s",
                  file=p.stream, flush=True)


class Progress:
    """One bar per stage (rich) on a terminal; plain lines on stderr when not; none if quiet.

    Use as a context manager; :meth:`stage` wraps one stage.
    """

    def __init__(self, quiet: bool = False, stream=None):
        self.quiet = quiet
        self.stream = stream if stream is not None else sys.stderr
        self._rich = None
        self.timings: dict[str, float] = {}

    def __enter__(self) -> "Progress":
        if not self.quiet and getattr(self.stream, "isatty", lambda: False)():
            from rich.console import Console
            from rich.progress import (BarColumn, Progress as RichProgress, SpinnerColumn,
                                       TextColumn, TimeElapsedColumn)

            self._rich = RichProgress(
                SpinnerColumn(), TextColumn("{task.description}"), BarColumn(),
                TextColumn("{task.fields[note]}"), TimeElapsedColumn(),
                console=Console(file=self.stream), transient=False)
            self._rich.__enter__()
        return self

    def __exit__(self, *exc) -> None:
        if self._rich is not None:
            self._rich.__exit__(*exc)
            self._rich = None

    def start(self, name: str) -> _Open:
        """Open a bar for a stage running concurrently; call ``.done(note)`` when it ends."""
        return _Open(self, name)

    @contextmanager
    def stage(self, name: str):
        """Time the stage ``name``; yields an object whose ``note(text)`` annotates it."""
        st = _Stage()
        task = None
        if self._rich is not None:
            task = self._rich.add_task(name, total=1, note="")
        t0 = time.perf_counter()
        try:
            yield st
        finally:
            dt = time.perf_counter() - t0
            self.timings[name] = self.timings.get(name, 0.0) + dt
            note = ", ".join(st.notes)
            if task is not None:
                self._rich.update(task, completed=1, note=note)
            elif not self.quiet:
                print(f"hsea-report: {name}: {note + ', ' if note else ''}{dt:.1f} s",
                      file=self.stream, flush=True)
