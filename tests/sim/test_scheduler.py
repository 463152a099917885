"""The multirate scheduler: ordering at equal instants, exact time over long runs, stop, cancel."""

from __future__ import annotations

from collections.abc import Callable

import pytest

from atcctl.sim.scheduler import Priority, Scheduler

Trace = list[tuple[str, int]]


def recorder(trace: Trace, name: str) -> Callable[[int], None]:
    def action(t_ms: int) -> None:
        trace.append((name, t_ms))

    return action


@pytest.mark.parametrize("order", [list(Priority), list(reversed(Priority))])
def test_equal_instants_run_in_priority_order_whatever_the_registration_order(
    order: list[Priority],
) -> None:
    scheduler = Scheduler()
    trace: Trace = []
    for priority in order:
        scheduler.every(10, priority, recorder(trace, priority.name))
    scheduler.run(50)
    expected = [(p.name, t) for t in range(0, 51, 10) for p in Priority]
    assert trace == expected
    assert [p.name for p in Priority] == ["DELIVERY", "GLOBAL", "SETPOINT", "LOCAL", "PLANT", "LOG"]


def test_multirate_instants_keep_the_priority_order() -> None:
    # The rates of a bi-level run (c_r 60, c_s 30, c_d 10, c_sim 5, log 5), registered backwards.
    scheduler = Scheduler()
    trace: Trace = []
    periods = {
        Priority.LOG: 5,
        Priority.PLANT: 5,
        Priority.LOCAL: 10,
        Priority.SETPOINT: 30,
        Priority.GLOBAL: 60,
    }
    for priority, period in periods.items():
        scheduler.every(period, priority, recorder(trace, priority.name))
    scheduler.run(600)
    expected = [
        (p.name, t) for t in range(0, 601, 5) for p in sorted(periods) if t % periods[p] == 0
    ]
    assert trace == expected


def test_events_of_one_priority_and_period_run_in_registration_order() -> None:
    scheduler = Scheduler()
    trace: Trace = []
    for name in ("c", "a", "d", "b"):
        scheduler.every(7, Priority.LOCAL, recorder(trace, name))
    scheduler.run(70)
    assert trace == [(name, t) for t in range(0, 71, 7) for name in ("c", "a", "d", "b")]


def test_the_same_schedule_gives_the_same_trace() -> None:
    def trace_of() -> Trace:
        scheduler = Scheduler()
        trace: Trace = []
        for i, period in enumerate((3, 1, 2, 6, 4)):
            scheduler.every(period, Priority.LOCAL, recorder(trace, f"e{i}"), start_ms=i)
        scheduler.run(1000)
        return trace

    first = trace_of()
    assert len(first) > 1000
    assert trace_of() == first


def test_a_million_1_ms_steps_end_at_exactly_one_million_ms() -> None:
    scheduler = Scheduler()
    times: list[int] = []
    scheduler.every(1, Priority.PLANT, times.append, start_ms=1)
    reached = scheduler.run(10**6)
    assert reached == 10**6
    assert scheduler.now_ms == 10**6
    assert scheduler.fired == 10**6
    assert len(times) == 10**6
    assert times[-1] == 10**6
    assert all(type(t) is int for t in times[:: 10**5])
    # no drift anywhere: the k-th firing is at exactly k ms
    assert times == list(range(1, 10**6 + 1))


def test_7_ms_and_3_ms_events_interleave_at_exactly_their_multiples() -> None:
    scheduler = Scheduler()
    trace: Trace = []
    scheduler.every(7, Priority.LOCAL, recorder(trace, "seven"))
    scheduler.every(3, Priority.PLANT, recorder(trace, "three"))
    until = 3 * 7 * 500  # 10 500 ms: 1 501 + 3 501 firings, 501 instants in common
    scheduler.run(until)
    sevens = [t for name, t in trace if name == "seven"]
    threes = [t for name, t in trace if name == "three"]
    assert sevens == list(range(0, until + 1, 7))
    assert threes == list(range(0, until + 1, 3))
    assert len(trace) > 4000
    # globally in time order; at common multiples of 21 the LOCAL event comes first
    assert [t for _, t in trace] == sorted(t for _, t in trace)
    for i in range(len(trace) - 1):
        (name, t), (next_name, next_t) = trace[i], trace[i + 1]
        if t == next_t:
            assert t % 21 == 0 and (name, next_name) == ("seven", "three")


def test_start_offsets_are_exact() -> None:
    scheduler = Scheduler()
    trace: Trace = []
    scheduler.every(250, Priority.LOG, recorder(trace, "log"), start_ms=125)
    scheduler.run(10**7)
    times = [t for _, t in trace]
    assert times[:3] == [125, 375, 625]
    assert times[-1] == 125 + 250 * ((10**7 - 125) // 250)
    assert all((t - 125) % 250 == 0 for t in times)


def test_run_stops_at_until_and_can_continue() -> None:
    scheduler = Scheduler()
    trace: Trace = []
    scheduler.every(10, Priority.PLANT, recorder(trace, "p"))
    assert scheduler.run(25) == 20
    assert [t for _, t in trace] == [0, 10, 20]
    assert scheduler.run(40) == 40
    assert [t for _, t in trace] == [0, 10, 20, 30, 40]


def test_stop_ends_the_run_after_the_current_instant_completes() -> None:
    scheduler = Scheduler()
    trace: Trace = []
    seen_by_stop: list[Trace] = []
    for priority in Priority:
        scheduler.every(10, priority, recorder(trace, priority.name))
    scheduler.every(5, Priority.LOCAL, recorder(trace, "half"))

    def stop() -> bool:
        seen_by_stop.append(list(trace))
        return bool(trace) and trace[-1][1] >= 10

    reached = scheduler.run(1000, stop=stop)
    assert reached == 10
    # every event of instant 10 ran, none of instant 15
    assert trace[-6:] == [
        ("GLOBAL", 10),
        ("SETPOINT", 10),
        ("LOCAL", 10),
        ("half", 10),
        ("PLANT", 10),
        ("LOG", 10),
    ]
    assert max(t for _, t in trace) == 10
    # stop was asked once per instant, each time after the whole instant had run
    assert [s[-1] for s in seen_by_stop] == [("LOG", 0), ("half", 5), ("LOG", 10)]


def test_stop_at_the_first_instant() -> None:
    scheduler = Scheduler()
    trace: Trace = []
    scheduler.every(10, Priority.GLOBAL, recorder(trace, "g"))
    scheduler.every(10, Priority.PLANT, recorder(trace, "p"))
    assert scheduler.run(1000, stop=lambda: True) == 0
    assert trace == [("g", 0), ("p", 0)]


def test_stop_is_asked_after_an_instant_that_ends_with_a_cancelled_event() -> None:
    scheduler = Scheduler()
    trace: Trace = []
    scheduler.every(10, Priority.PLANT, recorder(trace, "plant"))
    log = scheduler.every(10, Priority.LOG, recorder(trace, "log"))
    scheduler.cancel(log)
    assert scheduler.run(1000, stop=lambda: True) == 0
    assert trace == [("plant", 0)]


def test_cancel_before_and_during_a_run() -> None:
    scheduler = Scheduler()
    trace: Trace = []
    never = scheduler.every(10, Priority.GLOBAL, recorder(trace, "never"))
    scheduler.cancel(never)
    later = scheduler.every(10, Priority.LOG, recorder(trace, "later"))

    def cancel_later(t_ms: int) -> None:
        trace.append(("plant", t_ms))
        if t_ms == 20:
            scheduler.cancel(later)  # same instant, lower priority: already gone at 20

    scheduler.every(10, Priority.PLANT, cancel_later)
    scheduler.run(50)
    assert trace == [
        ("plant", 0),
        ("later", 0),
        ("plant", 10),
        ("later", 10),
        ("plant", 20),
        ("plant", 30),
        ("plant", 40),
        ("plant", 50),
    ]
    assert scheduler.fired == 8


@pytest.mark.parametrize("period", [0, -1, -1000])
def test_a_period_that_is_not_positive_is_a_value_error(period: int) -> None:
    scheduler = Scheduler()
    with pytest.raises(ValueError, match=f"positive number of ms, found {period}"):
        scheduler.every(period, Priority.PLANT, lambda t: None)


def test_events_are_named() -> None:
    scheduler = Scheduler()

    def plant_step(t_ms: int) -> None:
        pass

    assert scheduler.every(5, Priority.PLANT, plant_step).name == "plant_step"
    assert scheduler.every(5, Priority.PLANT, plant_step, name="p").name == "p"


def test_a_one_shot_event_fires_once_in_priority_order_at_its_instant() -> None:
    scheduler = Scheduler()
    trace: Trace = []
    scheduler.every(10, Priority.LOCAL, recorder(trace, "solve"))
    scheduler.every(5, Priority.PLANT, recorder(trace, "plant"))

    def deliver_later(t_ms: int) -> None:
        trace.append(("solve", t_ms))
        if t_ms == 10:  # scheduled from inside the run, as a delayed plan is
            scheduler.at(20, Priority.DELIVERY, recorder(trace, "deliver"))
            scheduler.at(17, Priority.DELIVERY, recorder(trace, "between"), name="between")

    scheduler.every(10, Priority.GLOBAL, deliver_later, start_ms=10)
    scheduler.run(30)
    assert [x for x in trace if x[0] in ("deliver", "between")] == [
        ("between", 17),
        ("deliver", 20),
    ]
    at_20 = [name for name, t in trace if t == 20]
    assert at_20 == ["deliver", "solve", "solve", "plant"]  # before the global solve at 20


def test_a_one_shot_event_can_be_cancelled_and_not_set_in_the_past() -> None:
    scheduler = Scheduler()
    trace: Trace = []
    event = scheduler.at(5, Priority.DELIVERY, recorder(trace, "gone"))
    scheduler.cancel(event)
    scheduler.at(0, Priority.PLANT, recorder(trace, "now"))
    scheduler.every(4, Priority.LOCAL, recorder(trace, "tick"))
    scheduler.run(8)
    assert trace == [("tick", 0), ("now", 0), ("tick", 4), ("tick", 8)]
    with pytest.raises(ValueError, match="before now"):
        scheduler.at(7, Priority.DELIVERY, recorder(trace, "late"))
