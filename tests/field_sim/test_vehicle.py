"""Kinematic vehicle: timed waypoints, speed limit, sampling instants, budget, errors."""

from __future__ import annotations

import math

import numpy as np
import pytest

from stipp_contract.errors import InvalidInputError, OutOfDomainError
from stipp_field_sim.ocean import OceanField
from stipp_field_sim.sensor import PointSensor
from stipp_field_sim.vehicle import Budget, Vehicle


def linear_field() -> OceanField:
    """Linear field 0.01 x + 0.02 y + 0.1 t on [0, 1000]^2 x [0, 100]; land at cells 5..6."""
    x = np.linspace(0.0, 1000.0, 11)
    y = np.linspace(0.0, 1000.0, 11)
    t = np.array([0.0, 50.0, 100.0])
    frames = np.array(0.01 * x[None, None, :] + 0.02 * y[None, :, None] + 0.1 * t[:, None, None])
    frames[:, 5:7, 5:7] = np.nan
    return OceanField(frames, x, y, t, standardise=False, name="linear")


FIELD = linear_field()


def sensor() -> PointSensor:
    return PointSensor(FIELD, 0.0, np.random.default_rng(0))


def vehicle(x: float = 0.0, y: float = 0.0, t: float = 0.0, budget: Budget | None = None,
            interval: float = 5.0) -> Vehicle:
    return Vehicle(x, y, t, max_speed=20.0, sampling_interval=interval,
                   budget=budget or Budget(), field=FIELD)


def test_on_schedule_leg_arrives_at_planned_time() -> None:
    v = vehicle()
    v.set_waypoints(np.array([[50.0, 0.0, 5.0]]))  # 10 units / time unit, below max
    s = v.run_until(2.5, sensor())
    assert s == [] and v.x == pytest.approx(25.0) and v.t == 2.5
    s = v.run_until(5.0, sensor())
    assert [(q.x, q.y, q.t) for q in s] == [(50.0, 0.0, 5.0)]
    assert s[0].value == pytest.approx(0.5 + 0.5)
    assert v.path_length == pytest.approx(50.0) and v.waypoints.shape == (0, 3)


def test_infeasible_schedule_runs_at_max_speed_and_arrives_late() -> None:
    v = vehicle()
    v.set_waypoints(np.array([[300.0, 0.0, 5.0], [300.0, 100.0, 30.0]]))
    s = v.run_until(30.0, sensor())
    # 300 units at 20/unit: arrives at t = 15, then 100 units in the remaining 15 time units.
    expected = [(5.0, 100.0, 0.0), (10.0, 200.0, 0.0), (15.0, 300.0, 0.0),
                (20.0, 300.0, 100 / 3), (25.0, 300.0, 200 / 3), (30.0, 300.0, 100.0)]
    np.testing.assert_allclose([(q.t, q.x, q.y) for q in s], expected, rtol=1e-12, atol=1e-9)
    assert v.path_length == pytest.approx(400.0)


def test_waits_at_a_waypoint_until_its_time() -> None:
    v = vehicle(100.0, 100.0)
    v.set_waypoints(np.array([[100.0, 100.0, 12.0], [100.0, 200.0, 17.0]]))
    s = v.run_until(17.0, sensor())
    assert [(q.t, q.x, q.y) for q in s] == [(5.0, 100.0, 100.0), (10.0, 100.0, 100.0),
                                            (15.0, 100.0, 160.0)]
    assert (v.x, v.y, v.t) == (100.0, 200.0, 17.0)


def test_holds_position_with_an_empty_queue_and_keeps_sampling() -> None:
    v = vehicle(200.0, 300.0)
    s = v.run_until(12.0, sensor())
    assert [(q.t, q.x, q.y) for q in s] == [(5.0, 200.0, 300.0), (10.0, 200.0, 300.0)]
    assert v.path_length == 0.0 and v.t == 12.0


def test_sampling_instants_are_on_the_t0_lattice_however_run_is_chunked() -> None:
    wp = np.array([[400.0, 0.0, 20.0], [400.0, 300.0, 40.0]])
    a = vehicle(t=1.0, interval=5.0)
    a.set_waypoints(wp)
    whole = a.run_until(31.0, sensor())
    b = vehicle(t=1.0, interval=5.0)
    b.set_waypoints(wp)
    parts = b.run_until(6.0, sensor()) + b.run_until(6.0, sensor()) + b.run_until(13.7, sensor())
    parts += b.run_until(31.0, sensor())
    assert [q.t for q in whole] == [6.0, 11.0, 16.0, 21.0, 26.0, 31.0]
    np.testing.assert_allclose([(q.t, q.x, q.y) for q in parts],
                               [(q.t, q.x, q.y) for q in whole], rtol=1e-12)
    assert b.next_sample_time == 36.0


def test_paper_setting_gives_21_samples_and_respects_the_speed() -> None:
    """Sec. IV-A: 100 map units per 5 time units, sampling every 5, t_max = 100 -> M = 21."""
    v = vehicle(50.0, 50.0, budget=Budget(t_max=100.0))
    lawnmower = [(50 + 900 * (k % 2), 50 + 100 * (k // 2), 0.0) for k in range(8)]
    wp = np.array([[x, y, 0.0] for x, y, _ in lawnmower])
    wp[:, 2] = np.linspace(0, 100, 8)  # infeasibly early times: the vehicle runs at max speed
    v.set_waypoints(np.array([[50.0, 50.0, 0.0]]))
    first = v.measure_here(sensor())
    v.set_waypoints(wp[wp[:, 1] < 450])
    samples = [first] + v.run_until(50.0, sensor()) + v.run_until(200.0, sensor())
    assert len(samples) == 21 and v.samples == samples
    assert [q.t for q in samples] == [5.0 * k for k in range(21)]
    pts = np.array([[q.x, q.y] for q in samples])
    steps = np.hypot(*np.diff(pts, axis=0).T)
    assert steps.max() <= 100.0 + 1e-9
    assert v.path_length == pytest.approx(2000.0)  # always at max speed: 20 * 100
    assert v.budget_exhausted and v.t == 100.0
    assert v.run_until(150.0, sensor()) == []


def test_distance_budget_stops_the_vehicle_mid_leg() -> None:
    v = vehicle(budget=Budget(max_distance=150.0))
    v.set_waypoints(np.array([[900.0, 0.0, 0.0]]))
    s = v.run_until(50.0, sensor())
    assert [q.t for q in s] == [5.0]
    assert (v.x, v.y, v.t) == (pytest.approx(150.0), 0.0, pytest.approx(7.5))
    assert v.budget_exhausted and v.remaining_distance == 0.0
    assert v.path_length == 150.0
    assert v.run_until(60.0, sensor()) == [] and v.t == pytest.approx(7.5)


def test_distance_budget_used_exactly_at_a_sampling_instant_still_samples() -> None:
    v = vehicle(budget=Budget(max_distance=200.0))
    v.set_waypoints(np.array([[200.0, 0.0, 10.0], [200.0, 300.0, 20.0]]))
    s = v.run_until(30.0, sensor())
    assert [q.t for q in s] == [5.0, 10.0] and v.budget_exhausted and v.t == 10.0


def test_remaining_distance_and_budget_accounting() -> None:
    b = Budget(max_distance=500.0, t_max=40.0)
    assert b.remaining_distance(120.0) == 380.0 and not b.exhausted(120.0, 39.0)
    assert b.exhausted(500.0, 0.0) and b.exhausted(0.0, 40.0)
    v = vehicle(budget=b)
    v.set_waypoints(np.array([[0.0, 120.0, 6.0]]))
    v.run_until(10.0, sensor())
    assert v.remaining_distance == pytest.approx(380.0) and not v.budget_exhausted
    assert math.isinf(vehicle().remaining_distance)


def test_set_waypoints_replaces_the_queue() -> None:
    v = vehicle()
    v.set_waypoints(np.array([[500.0, 0.0, 50.0]]))
    v.run_until(5.0, sensor())
    v.set_waypoints(np.array([[v.x, 100.0, 10.0]]))
    v.run_until(10.0, sensor())
    assert (v.x, v.y) == (pytest.approx(50.0), pytest.approx(100.0))
    v.set_waypoints(np.empty((0, 3)))
    assert v.waypoints.shape == (0, 3)


@pytest.mark.parametrize(
    "wp,error,message",
    [
        ([[10.0, 0.0, 5.0], [np.nan, 0.0, 6.0]], InvalidInputError,
         r"waypoints must be finite; row 1"),
        ([[10.0, 0.0, 5.0], [20.0, 0.0, 7.0], [30.0, 0.0, 6.0]], InvalidInputError,
         r"non-decreasing; row 2 \(t=6\) is before row 1 \(t=7\)"),
        ([[10.0, 0.0, 1.0]], InvalidInputError, "must not be before the vehicle's time 2"),
        ([[10.0, 0.0]], InvalidInputError, r"shape \(k, 3\) \(x, y, t\), got \(1, 2\)"),
        ([[10.0, 0.0, 5.0], [1200.0, 0.0, 9.0]], OutOfDomainError,
         r"waypoint row 1 \(1200, 0\) is outside the domain"),
        ([[550.0, 550.0, 50.0]], OutOfDomainError, "waypoint row 0 .* or on land"),
        ([[900.0, 900.0, 90.0]], OutOfDomainError, "leg to waypoint row 0 .* crosses land"),
    ],
)
def test_set_waypoints_errors(wp: list, error: type, message: str) -> None:
    v = vehicle(t=0.0)
    v.run_until(2.0, sensor())
    with pytest.raises(error, match=message):
        v.set_waypoints(np.array(wp))


def test_constructor_and_run_errors() -> None:
    with pytest.raises(InvalidInputError, match="max_speed must be > 0, got 0"):
        Vehicle(0, 0, 0, 0.0, 5.0, Budget())
    with pytest.raises(InvalidInputError, match="sampling_interval must be a finite number"):
        Vehicle(0, 0, 0, 20.0, math.nan, Budget())
    with pytest.raises(InvalidInputError, match="budget must be a Budget"):
        Vehicle(0, 0, 0, 20.0, 5.0, 100.0)  # type: ignore[arg-type]
    with pytest.raises(OutOfDomainError, match=r"start position \(550.0, 560.0\) .* on land"):
        Vehicle(550.0, 560.0, 0, 20.0, 5.0, Budget(), field=FIELD)
    with pytest.raises(InvalidInputError, match="start time t=120 is after budget.t_max=100"):
        Vehicle(0, 0, 120, 20.0, 5.0, Budget())
    with pytest.raises(InvalidInputError, match="max_distance must be >= 0"):
        Budget(max_distance=-1.0)
    v = vehicle()
    v.run_until(10.0, sensor())
    with pytest.raises(InvalidInputError, match="time only runs forward"):
        v.run_until(5.0, sensor())
    with pytest.raises(InvalidInputError, match="t_end must be finite"):
        v.run_until(math.inf, sensor())


def test_without_field_there_is_no_domain_check() -> None:
    v = Vehicle(0.0, 0.0, 0.0, 20.0, 5.0, Budget())
    v.set_waypoints(np.array([[-100.0, 0.0, 5.0]]))
    assert v.x == 0.0 and v.waypoints.shape == (1, 3)
