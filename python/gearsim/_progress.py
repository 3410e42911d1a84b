"""Progress of a study: a tqdm bar where tqdm is installed (tqdm.auto: a
widget in Jupyter, a bar in a terminal), plain lines on stderr otherwise."""

import sys
import time
from typing import List, Optional


class Progress:
    """Called by the extension every few tens of milliseconds with the
    members done, the total, the phase ("checked": sampling and checking the
    members; "members": computing them) and the run's notes."""

    PLAIN_EVERY_S = 5.0

    def __init__(self, enabled: bool = True, stream=None) -> None:
        self.enabled = enabled
        self.stream = stream if stream is not None else sys.stderr
        self.bar = None
        self.phase: Optional[str] = None
        self.last_plain = 0.0
        self.last_done = -1
        self._tqdm = None
        if enabled:
            try:
                from tqdm.auto import tqdm  # noqa: PLC0415 (optional dependency)

                self._tqdm = tqdm
            except ImportError:
                self._tqdm = None

    def __call__(self, done: int, total: int, phase: str, notes: List[str]) -> None:
        if not self.enabled:
            return
        for note in notes:
            self._write(f"note: {note}")
        if total == 0:
            return
        if phase != self.phase:
            self._close()
            self.phase = phase
            self.last_done = -1
            if self._tqdm is not None:
                self.bar = self._tqdm(total=total, desc=phase, unit=" members", file=self.stream)
        if done == self.last_done:
            return
        self.last_done = done
        if self.bar is not None:
            self.bar.total = total
            self.bar.n = done
            self.bar.refresh()
            return
        now = time.monotonic()
        if now - self.last_plain >= self.PLAIN_EVERY_S or done == total:
            self.last_plain = now
            self._write(f"ensemble: {done}/{total} {phase}")

    def _write(self, line: str) -> None:
        if self.bar is not None:
            self.bar.write(line, file=self.stream)
        else:
            print(line, file=self.stream, flush=True)

    def _close(self) -> None:
        if self.bar is not None:
            self.bar.close()
            self.bar = None

    def close(self) -> None:
        """Closes the bar (the study finished, failed or was interrupted)."""
        self._close()
