"""The vehicle's clock from telemetry stamps, on a wall clock the test moves."""

import pytest

from offboard.flight.link.vehicle_clock import MIN_SPAN_S, VehicleClockEstimate


class Wall:
    """A wall clock that moves only when told to."""

    def __init__(self) -> None:
        self.t = 100.0

    def __call__(self) -> float:
        """Wall time now, s."""
        return self.t


def stream(clock: VehicleClockEstimate, wall: Wall, rate: float, n: int,
           vehicle_t0: float = 5.0, dt_wall: float = 0.01) -> float:  # fmt: skip
    """``n`` stamps ``dt_wall`` apart of a vehicle at ``rate``; its last stamp."""
    v = vehicle_t0
    for _ in range(n):
        clock.observe(v)
        wall.t += dt_wall
        v += rate * dt_wall
    return v - rate * dt_wall


def test_no_time_before_the_first_stamp():
    clock = VehicleClockEstimate(Wall())
    assert not clock.synced and clock.rate == 1.0
    with pytest.raises(RuntimeError, match="no telemetry stamp"):
        clock.now()


def test_an_accelerated_vehicle_is_followed_at_its_rate():
    wall = Wall()
    clock = VehicleClockEstimate(wall)
    last = stream(clock, wall, rate=3.0, n=50)
    assert clock.synced
    assert clock.rate == pytest.approx(3.0, rel=1e-9)
    # extrapolated from the newest stamp, 10 ms of wall after it
    assert clock.now() == pytest.approx(last + 3.0 * 0.01, rel=1e-12)
    assert clock.wall_until(clock.now() + 0.3) == pytest.approx(0.1, rel=1e-9)
    assert clock.wall_until(clock.now() - 1.0) == 0.0


def test_the_rate_waits_for_stamps_spanning_enough_wall_time():
    wall = Wall()
    clock = VehicleClockEstimate(wall)
    n = int(MIN_SPAN_S / 0.01)  # spanning just under MIN_SPAN_S
    stream(clock, wall, rate=3.0, n=n)
    assert clock.rate == 1.0  # not trusted yet
    stream(clock, wall, rate=3.0, n=3, vehicle_t0=5.0 + 3.0 * 0.01 * n)
    assert clock.rate == pytest.approx(3.0, rel=1e-9)


def test_a_late_older_stamp_does_not_move_the_clock_back():
    wall = Wall()
    clock = VehicleClockEstimate(wall)
    last = stream(clock, wall, rate=1.0, n=30)
    now = clock.now()
    clock.observe(last - 0.2)  # reordered, older: the anchor stays the newest
    assert clock.now() >= now


def test_a_reboot_starts_the_clock_over():
    wall = Wall()
    clock = VehicleClockEstimate(wall)
    stream(clock, wall, rate=2.0, n=40, vehicle_t0=50.0)
    assert clock.now() > 50.0
    clock.observe(0.5)  # more than 1 s back: the vehicle booted again
    assert clock.now() == pytest.approx(0.5)
    wall.t += 0.01
    stream(clock, wall, rate=1.0, n=30, vehicle_t0=0.51)
    assert clock.rate == pytest.approx(1.0, rel=1e-6)
