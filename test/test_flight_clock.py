"""The replanner's flight time follows the navigation states, not /clock (runtime/flight_clock.py)."""

from mav_replan_ros.runtime.flight_clock import ClockWatch, FlightClock


class Wall:
    """A compute clock moved by hand."""

    def __init__(self):
        self.t = 0.0

    def __call__(self) -> float:
        return self.t


def test_the_flight_time_is_the_newest_stamp_and_its_age_at_the_sim_rate():
    wall = Wall()
    clock = FlightClock(wall)
    assert clock.age() == float("inf") and clock.now() == 0.0
    for k in range(3):  # 20 sim seconds per wall second
        wall.t = 0.5 * k
        clock.take(30.0 + 10.0 * k)
    assert clock.rate == 20.0
    wall.t += 0.1
    assert abs(clock.age() - 2.0) < 1e-9 and abs(clock.now() - 52.0) < 1e-9


def test_implausible_clock_jumps_are_counted_and_true_steps_are_not():
    wall = Wall()
    watch = ClockWatch(lambda: 20.0, lambda: 2.0, wall)
    said = []
    for k in range(5):
        wall.t = 0.01 * k
        said.append(watch.take(30.0 + 0.2 * k))  # the true clock at 20 x
    assert said == [None] * 5 and watch.jumps == 0
    wall.t += 0.01
    assert "ahead" in watch.take(1030.0)
    wall.t += 0.01
    assert "went back" in watch.take(31.2)  # the true clock again
    assert "before zero" in watch.take(-79.0)
    assert watch.jumps == 3
