"""The discrete-event multirate scheduler (docs/control.md, "Scheduler").

SimPy-sized: an event heap keyed ``(time, priority, sequence)``. Time is exact integer
milliseconds; a periodic event's k-th firing is at ``start + k·period`` computed by
multiplication, so nothing accumulates; a one-shot event (:meth:`Scheduler.at`) fires once.
Events at the same instant run in priority order (plans taking effect, global solve, setpoint
advance, local solve, plant step, log), and in the order they were scheduled within a priority:
every run is repeatable.
"""

from __future__ import annotations

import heapq
from collections.abc import Callable
from dataclasses import dataclass, field
from enum import IntEnum


class Priority(IntEnum):
    DELIVERY = 0  # a delayed plan takes effect (atcctl/sim/delivery.py)
    GLOBAL = 1
    SETPOINT = 2
    LOCAL = 3
    PLANT = 4
    LOG = 5


@dataclass(order=True)
class _Entry:
    time_ms: int
    priority: int
    sequence: int
    event: _Periodic = field(compare=False)
    firing: int = field(compare=False)


@dataclass
class _Periodic:
    name: str
    start_ms: int
    period_ms: int  # 0: a one-shot event, at start_ms only
    action: Callable[[int], None]
    active: bool = True


class Scheduler:
    def __init__(self) -> None:
        self._heap: list[_Entry] = []
        self._sequence = 0
        self.now_ms = 0
        self.fired = 0

    def every(
        self,
        period_ms: int,
        priority: Priority,
        action: Callable[[int], None],
        *,
        start_ms: int = 0,
        name: str = "",
    ) -> _Periodic:
        """Run ``action(t)`` at start, start + period, start + 2·period, …"""
        if period_ms <= 0:
            raise ValueError(f"a period must be a positive number of ms, found {period_ms}")
        event = _Periodic(name or getattr(action, "__name__", "event"), start_ms, period_ms, action)
        self._push(event, 0, priority)
        return event

    def at(
        self, time_ms: int, priority: Priority, action: Callable[[int], None], *, name: str = ""
    ) -> _Periodic:
        """Run ``action(time_ms)`` once, at ``time_ms`` (now or later)."""
        if time_ms < self.now_ms:
            raise ValueError(
                f"cannot schedule an event at {time_ms} ms, before now ({self.now_ms} ms)"
            )
        event = _Periodic(name or getattr(action, "__name__", "event"), time_ms, 0, action)
        self._push(event, 0, priority)
        return event

    def _push(self, event: _Periodic, firing: int, priority: int) -> None:
        time_ms = event.start_ms + firing * event.period_ms
        heapq.heappush(self._heap, _Entry(time_ms, priority, self._sequence, event, firing))
        self._sequence += 1

    def cancel(self, event: _Periodic) -> None:
        event.active = False

    def run(self, until_ms: int, stop: Callable[[], bool] | None = None) -> int:
        """Fire events with time ≤ ``until_ms`` in order, until ``stop()`` says so after an
        instant has completed. Returns the time reached."""
        while self._next_active() and self._heap[0].time_ms <= until_ms:
            entry = heapq.heappop(self._heap)
            self.now_ms = entry.time_ms
            entry.event.action(entry.time_ms)
            self.fired += 1
            if entry.event.period_ms:
                self._push(entry.event, entry.firing + 1, entry.priority)
            instant_done = not self._next_active() or self._heap[0].time_ms > self.now_ms
            if stop is not None and instant_done and stop():
                break
        return self.now_ms

    def _next_active(self) -> bool:
        """Drop cancelled events from the top of the heap; is there one left?"""
        while self._heap and not self._heap[0].event.active:
            heapq.heappop(self._heap)
        return bool(self._heap)
