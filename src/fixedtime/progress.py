"""Progress of long commands: a tqdm bar on a terminal, plain timestamped lines otherwise.

One :class:`Progress` per task (a paper's reproduction, a comparison, a Monte Carlo run):
``stage`` names what is happening now (compiling, simulating, writing, reporting) and
``advance`` counts finished units; the ETA is the mean time per finished unit times the
units left, shown once one unit has finished. Everything goes to stderr so stdout stays
the command's result.
"""

from __future__ import annotations

import sys
import time
from typing import IO, Any

STAGES = ("preparing", "compiling", "simulating", "writing", "reporting")


def _is_terminal(stream: IO[str]) -> bool:
    return bool(getattr(stream, "isatty", lambda: False)())


def format_seconds(seconds: float) -> str:
    seconds = max(0.0, float(seconds))
    if seconds < 60:
        return f"{seconds:.0f} s"
    m, s = divmod(int(round(seconds)), 60)
    if m < 60:
        return f"{m} min {s:02d} s"
    h, m = divmod(m, 60)
    return f"{h} h {m:02d} min"


class Progress:
    """``total`` units of ``desc`` (``None``: unknown, no ETA); ``enabled=False`` is silent;
    ``bar``: a tqdm bar (default: when ``stream`` is a terminal) or plain lines."""

    def __init__(
        self,
        desc: str,
        total: int | None = None,
        unit: str = "run",
        enabled: bool = True,
        stream: IO[str] | None = None,
        initial: int = 0,
        bar: bool | None = None,
    ) -> None:
        self.desc, self.total, self.unit, self.enabled = desc, total, unit, enabled
        self.stream = stream if stream is not None else sys.stderr
        self.done = initial
        self._done0 = initial
        self._stage = ""
        self._detail = ""
        self._t0 = time.perf_counter()
        self._bar: Any = None
        if enabled and (_is_terminal(self.stream) if bar is None else bar):
            from tqdm.auto import tqdm

            self._bar = tqdm(
                total=total, initial=initial, desc=desc, unit=unit, file=self.stream, leave=True
            )

    @property
    def elapsed_s(self) -> float:
        return time.perf_counter() - self._t0

    def eta_s(self) -> float | None:
        """Seconds left from the mean time of the units finished in this session."""
        n = self.done - self._done0
        if self.total is None or n <= 0:
            return None
        return self.elapsed_s / n * max(0, self.total - self.done)

    def _line(self) -> None:
        count = f"{self.done}/{self.total}" if self.total is not None else f"{self.done}"
        parts = [f"[{self.desc}] {count} {self.unit}s"]
        if self._stage:
            parts.append(f"{self._stage}{(' ' + self._detail) if self._detail else ''}")
        parts.append(f"elapsed {format_seconds(self.elapsed_s)}")
        eta = self.eta_s()
        if eta is not None:
            parts.append(f"ETA {format_seconds(eta)}")
        print(", ".join(parts), file=self.stream, flush=True)

    def stage(self, name: str, detail: str = "") -> None:
        """What is happening now (one of :data:`STAGES`, or any short word) and on what."""
        self._stage, self._detail = name, detail
        if not self.enabled:
            return
        if self._bar is not None:
            self._bar.set_postfix_str(f"{name} {detail}".strip())
        else:
            self._line()

    def advance(self, n: int = 1, stage: str | None = None, detail: str = "") -> None:
        """``n`` more units finished; ``stage``/``detail`` (optional) replace the stage shown."""
        if stage is not None:
            self._stage, self._detail = stage, detail
        self.done += n
        if not self.enabled:
            return
        if self._bar is not None:
            self._bar.update(n)
        else:
            self._line()

    def write(self, message: str) -> None:
        """A message that does not break the bar."""
        if not self.enabled:
            return
        if self._bar is not None:
            self._bar.write(message, file=self.stream)
        else:
            print(message, file=self.stream, flush=True)

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()
            self._bar = None

    def __enter__(self) -> Progress:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
