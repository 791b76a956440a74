"""How many threads the parallel kernels use: chosen by measuring, step by step.

Two threads help a large model on an idle machine (a 300 x 300 net: 190 against 119
steps/s here) but ruin a small one when another process holds a core: OpenMP's threads
spin at every barrier waiting for a partner that is not scheduled, and a 10 x 10 net fell
from 12,500 to 470 steps/s with one core busy. No fixed rule gets both right, so a
``ThreadTuner`` times the steps: it runs a window of steps with one setting, now and then
a window with the other, and keeps the faster. The kernels give the same bits with any
number of threads (each row is written by one thread, sums run in a fixed order), so the
choice changes speed only, never results.
"""

from __future__ import annotations

import time

import numba

WINDOW_S = 0.2  # seconds of stepping per measurement
PROBE_EVERY_S = 2.0  # how soon the other setting is tried again, at first
PROBE_AT_MOST_S = 60.0


class ThreadTuner:
    """Picks 1 or ``most`` threads (default: all numba was started with) for the calling
    thread's kernels, by timing; or always ``fixed`` threads if given. A probe of the
    other setting that loses waits twice as long before the next (up to a minute), so a
    steady machine pays little for probing.

    Call ``before()`` ahead of each step, ``after()`` behind its physics and
    ``restore()`` at its end: the caller's own setting is put back, so nothing outside
    the step (the user's kernels, another model's) runs with the tuner's choice.
    """

    def __init__(self, most: int | None = None, fixed: int | None = None) -> None:
        limit = numba.config.NUMBA_NUM_THREADS
        self.choices = [min(fixed, limit)] if fixed else sorted({1, min(most or limit, limit)})
        self.best = self.choices[-1]
        self.current = self.best
        self.rate: dict[int, float] = {}
        self._window_start = 0.0
        self._window_steps = 0
        self._last_probe = 0.0
        self._probe_every = PROBE_EVERY_S
        self._caller = self.best

    def before(self) -> None:
        """Set this thread's kernel threads for the next step (numba's setting is per
        thread: read back, it is set again only when it differs)."""
        self._caller = numba.get_num_threads()
        if self._caller != self.current:
            numba.set_num_threads(self.current)
        if self._window_steps == 0:
            self._window_start = time.perf_counter()

    def restore(self) -> None:
        """Put back the kernel threads the caller had before the step."""
        if numba.get_num_threads() != self._caller:
            numba.set_num_threads(self._caller)

    def after(self) -> None:
        """Count the step; at the end of a window, judge it and pick the next setting."""
        if len(self.choices) < 2:
            return
        now = time.perf_counter()
        self._window_steps += 1
        elapsed = now - self._window_start
        if elapsed < WINDOW_S:
            return
        self.rate[self.current] = self._window_steps / elapsed
        self._window_steps = 0
        if len(self.rate) == len(self.choices):
            best = max(self.rate, key=self.rate.__getitem__)
            if self.current != self.best:  # that window was a probe
                won = best == self.current
                self._probe_every = PROBE_EVERY_S if won else \
                    min(2 * self._probe_every, PROBE_AT_MOST_S)
            self.best = best
        probing = self.current != self.best
        if probing or (now - self._last_probe < self._probe_every and len(self.rate) > 1):
            self.current = self.best
            return
        # time to measure the other setting again (the machine's load may have changed)
        self._last_probe = now
        self.current = next(c for c in self.choices if c != self.current)
