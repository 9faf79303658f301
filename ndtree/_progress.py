"""A tiny text progress bar for long runs (no tqdm dependency).

On a terminal the bar is redrawn in place with ``\\r``.  When the stream is not
a TTY (a log file, CI, a pipe) no control characters are written at all:
instead a plain line is printed now and then (every ``every`` percent of the
work, or at least every ``interval`` seconds, and at the end).

>>> import io
>>> buf = io.StringIO()
>>> with Progress(4, label="runs", file=buf, every=50) as bar:
...     for i in range(4):
...         bar.update(info=f"item {i}")
>>> "\\r" in buf.getvalue()
False
>>> buf.getvalue().splitlines()[-1].startswith("runs 4/4 100%")
True
"""
from __future__ import annotations

import sys
import time

__all__ = ["Progress"]


def _format_seconds(s: float) -> str:
    s = max(0.0, float(s))
    if s < 60:
        return f"{s:4.1f}s"
    m, s = divmod(int(round(s)), 60)
    if m < 60:
        return f"{m}m{s:02d}s"
    h, m = divmod(m, 60)
    return f"{h}h{m:02d}m"


class Progress:
    """Progress over ``total`` steps, written to ``file`` (default ``sys.stderr``).

    Parameters
    ----------
    total : int
        Number of steps; ``total`` may be raised later with :meth:`add`.
    label : str
        Printed before the counts.
    file : text stream, optional
        Default ``sys.stderr``.
    enabled : bool
        ``False`` prints nothing at all (``--quiet``).
    width : int
        Bar width in characters (TTY only).
    every : float
        Without a TTY: print a line each time another ``every`` percent is done.
    interval : float
        Without a TTY: print a line at least this often (seconds) while steps complete.
    tty : bool or None
        Force TTY behaviour on or off; ``None`` asks ``file.isatty()``.
    """

    def __init__(self, total: int, label: str = "", *, file=None, enabled: bool = True,
                 width: int = 28, every: float = 10.0, interval: float = 15.0, tty=None):
        self.total = max(0, int(total))
        self.label = label
        self.file = sys.stderr if file is None else file
        self.enabled = bool(enabled)
        self.width = int(width)
        self.every = float(every)
        self.interval = float(interval)
        if tty is None:
            isatty = getattr(self.file, "isatty", None)
            try:
                tty = bool(isatty()) if isatty is not None else False
            except (ValueError, OSError):  # closed or odd streams
                tty = False
        self.tty = bool(tty)
        self.done = 0
        self.info = ""
        self._t0 = time.perf_counter()
        self._last_line_t = self._t0
        self._last_line_pct = -1.0
        self._drawn = 0  # length of the line currently on screen (TTY)
        self._closed = False

    # ------------------------------------------------------------------
    def add(self, n: int) -> None:
        """Raise the total by ``n`` steps (work discovered on the way)."""
        self.total += int(n)

    def update(self, n: int = 1, info: str = "") -> None:
        """Mark ``n`` more steps done; ``info`` describes the latest one."""
        self.done += int(n)
        if info:
            self.info = info
        if not self.enabled:
            return
        if self.tty:
            self._draw()
            return
        pct = self._pct()
        now = time.perf_counter()
        due = (pct - self._last_line_pct >= self.every or now - self._last_line_t >= self.interval
               or self.done >= self.total)
        if due:
            self._line()

    def write(self, message: str) -> None:
        """Print a message line without garbling the bar."""
        if not self.enabled:
            return
        if self.tty and self._drawn:
            self.file.write("\r" + " " * self._drawn + "\r")
            self._drawn = 0
        self.file.write(message.rstrip("\n") + "\n")
        if self.tty and not self._closed:
            self._draw()
        self.file.flush()

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        if not self.enabled:
            return
        if self.tty:
            self._draw()
            self.file.write("\n")
        elif self._last_line_pct < 100.0 or self.done < self.total:
            self._line()
        self.file.flush()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False

    # ------------------------------------------------------------------
    def _pct(self) -> float:
        return 100.0 * self.done / self.total if self.total else 100.0

    def _counts(self) -> str:
        elapsed = time.perf_counter() - self._t0
        text = f"{self.done}/{self.total} {self._pct():3.0f}% {_format_seconds(elapsed)}"
        if 0 < self.done < self.total:
            eta = elapsed * (self.total - self.done) / self.done
            text += f" eta {_format_seconds(eta)}"
        return text

    def _draw(self) -> None:
        frac = min(1.0, self.done / self.total) if self.total else 1.0
        fill = int(round(frac * self.width))
        bar = "#" * fill + "-" * (self.width - fill)
        prefix = f"{self.label} " if self.label else ""
        text = f"{prefix}[{bar}] {self._counts()}"
        if self.info:
            text += f"  {self.info}"
        text = text[:159]
        pad = max(0, self._drawn - len(text))
        self.file.write("\r" + text + " " * pad)
        self.file.flush()
        self._drawn = len(text)

    def _line(self) -> None:
        prefix = f"{self.label} " if self.label else ""
        text = f"{prefix}{self._counts()}"
        if self.info:
            text += f"  {self.info}"
        self.file.write(text + "\n")
        self.file.flush()
        self._last_line_t = time.perf_counter()
        self._last_line_pct = self._pct()
