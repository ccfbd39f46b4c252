"""Progress on the terminal for runs and batches, and JSON lines for scripts.

A Meter keeps one status line: rewritten in place (with a bar) on a terminal, otherwise
printed as a new line at every tenth of the work, so logs stay short. JsonLines writes one JSON
object per event to a stream (stdout), flushed at once, for a script that watches a run.
"""

from __future__ import annotations

import json
import math
import time
from typing import Any, TextIO

BAR_WIDTH = 20
REFRESH_SECONDS = 0.1


def duration_text(seconds: float | None) -> str:
    """'42 s', '3 min 05 s', '2 h 07 min'; '?' when unknown."""
    if seconds is None or not math.isfinite(seconds):
        return "?"
    seconds = max(0.0, seconds)
    if seconds < 60:
        return f"{seconds:.0f} s" if seconds >= 10 else f"{seconds:.1f} s"
    minutes, secs = divmod(round(seconds), 60)
    if minutes < 60:
        return f"{minutes} min {secs:02d} s"
    hours, minutes = divmod(minutes, 60)
    return f"{hours} h {minutes:02d} min"


class Meter:
    """One status line on `stream` for work measured by a fraction done in [0, 1]."""

    def __init__(self, stream: TextIO) -> None:
        self.stream = stream
        self.tty = bool(getattr(stream, "isatty", lambda: False)())
        self.start = time.perf_counter()
        self.shown_at = -math.inf  # wall time of the last redraw (terminal)
        self.shown_tenth = 0  # tenth of the work last printed (log)
        self.width = 0
        self.text = ""

    def elapsed(self) -> float:
        return time.perf_counter() - self.start

    def eta(self, fraction: float) -> float | None:
        return self.elapsed() * (1.0 - fraction) / fraction if fraction > 0 else None

    def show(self, fraction: float, text: str) -> None:
        fraction = min(max(fraction, 0.0), 1.0)
        self.text = text
        if self.tty:
            now = time.perf_counter()
            if now - self.shown_at >= REFRESH_SECONDS or fraction >= 1.0:
                self.shown_at = now
                filled = round(BAR_WIDTH * fraction)
                line = f"  [{'#' * filled}{'.' * (BAR_WIDTH - filled)}] {text}"
                self.stream.write("\r" + line.ljust(self.width))
                self.width = len(line)
                self.stream.flush()
        else:
            tenth = math.floor(10.0 * fraction + 1e-9)
            if tenth > self.shown_tenth:
                self.shown_tenth = tenth
                print(f"  {text}", file=self.stream, flush=True)

    def note(self, text: str) -> None:
        """A line of its own above the status line (which is drawn again at the next update)."""
        if self.tty and self.width:
            self.stream.write("\r" + " " * self.width + "\r")
            self.width = 0
            self.shown_at = -math.inf
        print(text, file=self.stream, flush=True)

    def close(self) -> None:
        if self.tty and self.width:
            self.stream.write("\n")
            self.stream.flush()
            self.width = 0


class RunMeter(Meter):
    """A dynamic run: simulated time, frames, steps, Newton iterations per second and the time
    left. Called as the run's progress callback, (t, info) after every frame."""

    def __call__(self, t: float, info: dict) -> None:
        duration = info.get("duration") or t or 1.0
        fraction = t / duration
        rate = info.get("total_iterations", 0) / max(self.elapsed(), 1e-9)
        self.show(fraction, f"t = {t:.4g} / {duration:.4g} s, frame {info.get('frame', 0)}/{info.get('frames', 0)}, "
                            f"{info.get('steps', 0)} steps, {rate:.0f} iterations/s, "
                            f"{duration_text(self.eta(fraction))} left")


class BatchMeter(Meter):
    """A batch: jobs done of those to run, failures, and the time left. Takes the batch's events."""

    def __call__(self, event: dict[str, Any]) -> None:
        if event["event"] != "job":
            return
        done, total = event["done"], event["to_run"]
        failed = f", {event['failed']} failed" if event["failed"] else ""
        self.show(done / total if total else 1.0,
                  f"{done}/{total} jobs{failed}, {duration_text(event['elapsed'])} elapsed, "
                  f"{duration_text(event['eta'])} left")


class JsonLines:
    """Each event as one line of JSON on `stream`; non-finite numbers become null."""

    def __init__(self, stream: TextIO) -> None:
        self.stream = stream

    def __call__(self, event: dict[str, Any]) -> None:
        self.stream.write(json.dumps(_finite(event), separators=(",", ":")) + "\n")
        self.stream.flush()


def _finite(value: Any) -> Any:
    if isinstance(value, dict):
        return {k: _finite(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_finite(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value
