"""Tests of ocra_control.trajectories: waypoints, derivatives, duration scaling, bad input."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from ocra_control.trajectories import (
    DEFAULT_MAX_VELOCITY,
    LinearInterpolationTrajectory,
    MinimumJerkTrajectory,
    Trajectory,
    TrajectorySample,
)
from ocra_utils import InvalidValueError, ShapeError

KINDS = [MinimumJerkTrajectory, LinearInterpolationTrajectory]
H = 1e-6  # central-difference step [s]
RNG = np.random.default_rng(7)

POINTS = np.array([[0.0, 0.0, 0.0], [0.3, -0.1, 0.2], [0.5, 0.4, 0.1], [0.2, 0.2, 0.2]])
TIMES = np.array([0.5, 1.5, 2.0, 3.5])


def random_poses(n: int) -> list[pin.SE3]:
    poses = [pin.SE3.Random() for _ in range(n)]
    # one segment turning by almost pi, to exercise the log/exp near pi
    axis = np.array([0.0, 0.6, 0.8])
    poses[2] = pin.SE3(poses[1].rotation @ pin.exp3((math.pi - 1e-3) * axis), poses[2].translation)
    return poses


def interior_times(traj: Trajectory, count: int = 25) -> np.ndarray:
    """Times inside segments, away from the waypoints (where linear velocity jumps)."""
    ts = np.linspace(traj.start_time, traj.end_time, count + 2)[1:-1]
    knots = np.asarray(traj.times)
    keep = np.min(np.abs(ts[:, None] - knots[None, :]), axis=1) > 10 * H
    return ts[keep]


def fd_velocity(traj: Trajectory, t: float) -> np.ndarray:
    """Central differences of the position: d/dt p, and for poses the world angular velocity."""
    a, b = traj.sample(t - H).position, traj.sample(t + H).position
    if isinstance(a, pin.SE3):
        mid = traj.sample(t).position
        linear = (b.translation - a.translation) / (2 * H)
        angular = mid.rotation @ pin.log3(a.rotation.T @ b.rotation) / (2 * H)
        return np.concatenate([linear, angular])
    return (b - a) / (2 * H)


def fd_acceleration(traj: Trajectory, t: float) -> np.ndarray:
    return (traj.sample(t + H).velocity - traj.sample(t - H).velocity) / (2 * H)


# ---------------------------------------------------------------- waypoints and clamping


@pytest.mark.parametrize("kind", KINDS)
def test_passes_through_waypoints_at_their_times(kind):
    traj = kind(POINTS, times=TIMES)
    assert traj.start_time == 0.5
    assert traj.end_time == 3.5
    assert traj.duration == pytest.approx(3.0)
    for p, t in zip(POINTS, TIMES, strict=True):
        np.testing.assert_allclose(traj.sample(t).position, p, atol=1e-15)


@pytest.mark.parametrize("kind", KINDS)
def test_se3_passes_through_waypoints(kind):
    poses = random_poses(4)
    traj = kind(poses, times=TIMES)
    for M, t in zip(poses, TIMES, strict=True):
        out = traj.sample(t).position
        assert isinstance(out, pin.SE3)
        np.testing.assert_allclose(out.homogeneous, M.homogeneous, atol=1e-9)


@pytest.mark.parametrize("kind", KINDS)
def test_clamped_before_start_and_after_end(kind):
    traj = kind(POINTS, times=TIMES)
    for t, p in ((-10.0, POINTS[0]), (0.49, POINTS[0]), (3.5, POINTS[-1]), (99.0, POINTS[-1])):
        sample = traj.sample(t)
        assert isinstance(sample, TrajectorySample)
        np.testing.assert_array_equal(sample.position, p)
        np.testing.assert_array_equal(sample.velocity, np.zeros(3))
        np.testing.assert_array_equal(sample.acceleration, np.zeros(3))
    assert traj.is_finished(3.5)
    assert not traj.is_finished(3.4)
    poses = random_poses(3)
    traj = kind(poses, durations=[1.0, 1.0])
    end = traj.sample(5.0)
    np.testing.assert_allclose(end.position.homogeneous, poses[-1].homogeneous, atol=1e-15)
    np.testing.assert_array_equal(end.velocity, np.zeros(6))


def test_samples_do_not_alias_internal_state():
    traj = MinimumJerkTrajectory(POINTS, times=TIMES)
    traj.sample(0.0).position[:] = 42.0
    traj.sample(4.0).position[:] = 42.0
    traj.waypoints[:] = 42.0
    np.testing.assert_array_equal(traj.sample(0.0).position, POINTS[0])
    np.testing.assert_array_equal(traj.sample(4.0).position, POINTS[-1])


# ---------------------------------------------------------------- derivatives


@pytest.mark.parametrize("kind", KINDS)
def test_euclidean_derivatives_match_finite_differences(kind):
    traj = kind(POINTS, times=TIMES)
    for t in interior_times(traj):
        s = traj.sample(t)
        np.testing.assert_allclose(s.velocity, fd_velocity(traj, t), atol=1e-5)
        np.testing.assert_allclose(s.acceleration, fd_acceleration(traj, t), atol=1e-5)


@pytest.mark.parametrize("kind", KINDS)
def test_se3_derivatives_match_finite_differences(kind):
    traj = kind(random_poses(4), durations=[1.0, 0.7, 2.0], t0=0.2)
    for t in interior_times(traj):
        s = traj.sample(t)
        assert s.velocity.shape == (6,)
        assert s.acceleration.shape == (6,)
        np.testing.assert_allclose(s.velocity, fd_velocity(traj, t), atol=1e-5)
        np.testing.assert_allclose(s.acceleration, fd_acceleration(traj, t), atol=1e-5)


def test_se3_velocity_is_local_world_aligned():
    """A pure rotation about a world axis, the frame origin away from the world origin: the
    angular velocity is along that world axis and the origin does not move."""
    R0 = pin.exp3(np.array([0.4, -0.2, 0.9]))
    p = np.array([1.0, 2.0, 3.0])
    M0 = pin.SE3(R0, p)
    M1 = pin.SE3(pin.exp3(np.array([0.0, 0.0, 1.2])) @ R0, p)  # turn 1.2 rad about world z
    traj = LinearInterpolationTrajectory([M0, M1], durations=[2.0])
    s = traj.sample(0.7)
    np.testing.assert_allclose(s.velocity, [0, 0, 0, 0, 0, 0.6], atol=1e-14)
    np.testing.assert_allclose(s.position.translation, p, atol=1e-15)


def test_min_jerk_rests_at_every_waypoint():
    traj = MinimumJerkTrajectory(POINTS, times=TIMES)
    for t in TIMES:
        for tt in (t - 1e-12, t, t + 1e-12):
            s = traj.sample(tt)
            np.testing.assert_allclose(s.velocity, 0.0, atol=1e-9)
            np.testing.assert_allclose(s.acceleration, 0.0, atol=1e-9)
    poses = random_poses(3)
    traj = MinimumJerkTrajectory(poses, durations=[1.0, 1.0])
    np.testing.assert_allclose(traj.sample(1.0).velocity, 0.0, atol=1e-15)
    np.testing.assert_allclose(traj.sample(1.0).acceleration, 0.0, atol=1e-15)


def test_linear_has_constant_velocity_and_zero_acceleration():
    traj = LinearInterpolationTrajectory(POINTS, times=TIMES)
    for i in range(3):
        expected = (POINTS[i + 1] - POINTS[i]) / (TIMES[i + 1] - TIMES[i])
        for tau in (0.0, 0.3, 0.9):
            s = traj.sample(TIMES[i] + tau * (TIMES[i + 1] - TIMES[i]))
            np.testing.assert_allclose(s.velocity, expected, atol=1e-12)
            np.testing.assert_array_equal(s.acceleration, 0.0)


# ---------------------------------------------------------------- time scaling


def test_duration_scales_min_jerk_velocity_and_acceleration():
    a, b = np.zeros(2), np.array([0.3, 0.4])  # distance 0.5
    fast = MinimumJerkTrajectory([a, b], durations=[1.0])
    slow = MinimumJerkTrajectory([a, b], durations=[2.0])
    ts = np.linspace(0.0, 1.0, 201)
    peak_fast = max(np.linalg.norm(fast.sample(t).velocity) for t in ts)
    peak_slow = max(np.linalg.norm(slow.sample(2 * t).velocity) for t in ts)
    assert peak_slow == pytest.approx(peak_fast / 2, rel=1e-12)
    assert peak_fast == pytest.approx(1.875 * 0.5 / 1.0, rel=1e-12)  # at the middle
    acc_fast = max(np.linalg.norm(fast.sample(t).acceleration) for t in ts)
    acc_slow = max(np.linalg.norm(slow.sample(2 * t).acceleration) for t in ts)
    assert acc_slow == pytest.approx(acc_fast / 4, rel=1e-12)
    assert acc_fast == pytest.approx(10 / math.sqrt(3) * 0.5, rel=1e-3)


def test_duration_scales_linear_velocity():
    fast = LinearInterpolationTrajectory([[0.0], [1.0]], durations=[1.0])
    slow = LinearInterpolationTrajectory([[0.0], [1.0]], durations=[2.0])
    assert fast.sample(0.5).velocity[0] == pytest.approx(1.0)
    assert slow.sample(0.5).velocity[0] == pytest.approx(0.5)


def test_durations_and_t0_give_times():
    traj = MinimumJerkTrajectory(POINTS, durations=[1.0, 0.5, 1.5], t0=2.0)
    np.testing.assert_allclose(traj.times, [2.0, 3.0, 3.5, 5.0])
    np.testing.assert_allclose(traj.durations, [1.0, 0.5, 1.5])


def test_max_velocity_timing_like_ocra():
    traj = MinimumJerkTrajectory([[0.0, 0.0], [0.3, 0.4], [0.3, 0.4]], max_velocity=0.25)
    # 0.5 / 0.25 = 2 s, then two equal waypoints: the minimum duration
    np.testing.assert_allclose(traj.durations, [2.0, 0.1])
    default = LinearInterpolationTrajectory([[0.0], [0.1]])
    assert default.duration == pytest.approx(0.1 / DEFAULT_MAX_VELOCITY)
    M0 = pin.SE3.Identity()
    M1 = pin.SE3(pin.exp3(np.array([0.0, 0.0, 1.0])), np.array([0.1, 0.0, 0.0]))
    both = MinimumJerkTrajectory([M1], start=M0, max_velocity=0.2, max_angular_velocity=0.5)
    assert both.duration == pytest.approx(2.0)  # the rotation (1 rad at 0.5 rad/s) dominates
    lin = MinimumJerkTrajectory([M1], start=M0, max_velocity=0.2)
    assert lin.duration == pytest.approx(0.5)


def test_single_waypoint_with_start():
    traj = MinimumJerkTrajectory([1.0, 2.0], start=[0.0, 0.0], durations=[1.0])
    np.testing.assert_allclose(traj.waypoints, [[0.0, 0.0], [1.0, 2.0]])
    np.testing.assert_allclose(traj.sample(0.5).position, [0.5, 1.0])
    M = pin.SE3.Random()
    traj = LinearInterpolationTrajectory(M, start=pin.SE3.Identity(), durations=[1.0])
    assert traj.is_se3
    assert len(traj.waypoints) == 2
    np.testing.assert_allclose(traj.sample(1.0).position.homogeneous, M.homogeneous)


def test_se3_waypoints_are_copied():
    M = pin.SE3.Identity()
    traj = MinimumJerkTrajectory([M, pin.SE3.Random()], durations=[1.0])
    M.translation = np.array([5.0, 5.0, 5.0])
    np.testing.assert_array_equal(traj.sample(0.0).position.translation, np.zeros(3))


# ---------------------------------------------------------------- bad input


@pytest.mark.parametrize(
    ("kwargs", "error", "match"),
    [
        ({"waypoints": [[0.0, 1.0]]}, ShapeError, "at least 2 waypoints"),
        ({"waypoints": [0.0, 1.0]}, ShapeError, r"\(N, d\)"),
        ({"waypoints": np.zeros((2, 2, 2))}, ShapeError, r"\(N, d\)"),
        ({"waypoints": [[0.0, 1.0], [np.nan, 0.0]]}, InvalidValueError, "finite"),
        ({"waypoints": [1.0, 2.0], "start": [0.0]}, ShapeError, r"start: expected shape \(2,\)"),
        ({"waypoints": POINTS, "times": [0, 1, 2]}, ShapeError, r"times.*\(4,\)"),
        ({"waypoints": POINTS, "times": [0, 1, 1, 2]}, InvalidValueError, "strictly increasing"),
        ({"waypoints": POINTS, "durations": [1, 1]}, ShapeError, r"durations.*\(3,\)"),
        ({"waypoints": POINTS, "durations": [1, 0, 1]}, InvalidValueError, "positive"),
        ({"waypoints": POINTS, "max_velocity": -1.0}, InvalidValueError, "max_velocity"),
        (
            {"waypoints": POINTS, "max_velocity": 1.0, "min_duration": 0.0},
            InvalidValueError,
            "min_duration",
        ),
        (
            {"waypoints": POINTS, "times": TIMES, "durations": [1, 1, 1]},
            InvalidValueError,
            "one of times, durations or max_velocity",
        ),
        ({"waypoints": POINTS, "times": TIMES, "t0": 1.0}, InvalidValueError, "t0"),
        ({"waypoints": POINTS, "max_angular_velocity": 1.0}, InvalidValueError, "SE3"),
        ({"waypoints": [pin.SE3.Identity(), [0, 0, 0]]}, ShapeError, r"waypoints\[1\]"),
        ({"waypoints": [pin.SE3.Identity()]}, ShapeError, "at least 2"),
        ({"waypoints": pin.SE3.Identity(), "start": [0, 0, 0]}, ShapeError, "start"),
        ({"waypoints": [[0.0, 0.0, 0.0]], "start": pin.SE3.Identity()}, ShapeError, "start"),
        ({"waypoints": "abc"}, ShapeError, "waypoints"),
    ],
)
@pytest.mark.parametrize("kind", KINDS)
def test_bad_inputs_raise_typed_errors(kind, kwargs, error, match):
    with pytest.raises(error, match=match):
        kind(**kwargs)


def test_bad_sample_time():
    traj = MinimumJerkTrajectory(POINTS, times=TIMES)
    with pytest.raises(InvalidValueError, match="finite"):
        traj.sample(float("nan"))
    with pytest.raises(InvalidValueError, match="time"):
        traj.sample("soon")


def test_repr():
    assert "4 R^3 waypoints" in repr(MinimumJerkTrajectory(POINTS, times=TIMES))
