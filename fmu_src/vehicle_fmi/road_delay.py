"""The wheelbase delay: the rear axle sees the front axle's road heights L/V seconds later.

FMI co-simulation holds an input constant over each communication step, so the front road
input is piecewise constant. The rear input is the same staircase shifted by the delay; this
class stores the staircase and cuts any window of it into its constant pieces.
"""

from __future__ import annotations

import math

#: A switch of the delayed input closer than this fraction of the step to either end of the
#: step is moved to that end. Where the wheelbase is a whole number of steps' travel (the
#: harness's one road sample per step), every rear switch falls on a communication point; a
#: host whose step is off by a rounding (libcosim counts whole nanoseconds) would otherwise put
#: it a sliver before the point, and the rear tyre force read there would jump to the next
#: road sample (about 300 N on an IRI 2 road). Moving a switch by 0.1 % of a step moves the
#: rear road by 0.1 % of a sample (docs/model.md, section 7).
SWITCH_SNAP = 1e-3


class DelayLine:
    """Piecewise-constant history of (left, right) road heights, read back with a delay."""

    def __init__(self, delay_s: float, initial: tuple[float, float]) -> None:
        self.delay_s = delay_s
        # Piece k holds values[k] from starts[k] until starts[k + 1]. Before the start of the
        # simulation the road is taken to have been at its initial height.
        self._starts: list[float] = [-math.inf]
        self._values: list[tuple[float, float]] = [initial]
        self._cursor = 0

    def advance(
        self, time_s: float, step_s: float, left: float, right: float
    ) -> list[tuple[float, float, float]]:
        """Record that the front axle sees (left, right) from time_s on, and return the delayed
        signal over [time_s, time_s + step_s] as (offset_end_s, left, right) pieces.

        Offsets are measured from time_s; the last piece always ends at step_s. A step repeated
        from an earlier time (after a discarded one) replaces what was recorded from then on.
        """
        starts, values = self._starts, self._values
        if time_s <= starts[-1]:
            while len(starts) > 1 and starts[-1] >= time_s:
                starts.pop()
                values.pop()
            self._cursor = min(self._cursor, len(starts) - 1)
        starts.append(time_s)
        values.append((left, right))
        start = time_s - self.delay_s
        end = start + step_s
        last = len(starts) - 1
        cursor = self._cursor
        while cursor < last and starts[cursor + 1] <= start:
            cursor += 1
        self._cursor = cursor
        tolerance = SWITCH_SNAP * step_s
        out = []
        k = cursor
        while k < last and starts[k + 1] < end - tolerance:
            boundary = starts[k + 1] - start
            if boundary > tolerance:
                out.append((boundary, *values[k]))
            k += 1
        out.append((step_s, *values[k]))
        if cursor > 4096:
            self._forget(cursor)
        return out

    def _forget(self, cursor: int) -> None:
        """Drop pieces that the delayed window has passed, keeping the list short."""
        del self._starts[:cursor]
        del self._values[:cursor]
        self._cursor = 0
