"""Trajectories: the abstract base, the sample type and the waypoint machinery.

A :class:`Trajectory` is a function of time ``t`` [s] that gives a desired position, velocity
and acceleration (a :class:`TrajectorySample`) to stream into a task. It starts at
``start_time`` and ends at ``end_time``; before the start it holds its first position and
after the end its last one, with zero velocity and acceleration.

A :class:`WaypointTrajectory` passes through given waypoints at given times. Between two
waypoints ``i`` and ``i + 1`` (times ``t_i < t_{i+1}``, duration ``T_i = t_{i+1} - t_i``) it
moves along the straight line (Euclidean waypoints) or the geodesic (poses) between them,
with a time scaling ``s(τ)``, ``τ = (t - t_i) / T_i ∈ [0, 1]``, ``s(0) = 0``, ``s(1) = 1``,
that each subclass chooses. The chain rule gives the derivatives in SI units::

    ds/dt = s'(τ) / T_i        d²s/dt² = s''(τ) / T_i²

**Euclidean waypoints** ``p_i ∈ R^d`` (joint angles [rad], positions [m]...)::

    p(t) = p_i + s Δp_i,    v(t) = (ds/dt) Δp_i,    a(t) = (d²s/dt²) Δp_i,    Δp_i = p_{i+1} - p_i

**Pose waypoints** ``(R_i, p_i)`` (``pinocchio.SE3``): the origin moves as above, per axis;
the orientation turns about a fixed axis at the rate set by the same ``s`` (slerp)::

    R(t) = R_i exp(s [φ_i]×),                        φ_i = log(R_i^T R_{i+1})  (body axes)
    ω(t) = (ds/dt) R_i φ_i,   ω̇(t) = (d²s/dt²) R_i φ_i                          (world axes)

The velocity and acceleration of a pose sample are 6-vectors ``[linear; angular]`` in
world-aligned axes at the frame origin (Pinocchio's ``LOCAL_WORLD_ALIGNED``): linear is
``dp/dt`` [m/s] and ``d²p/dt²`` [m/s²] of the origin in world coordinates, angular is the
angular velocity [rad/s] and its time derivative [rad/s²] in world coordinates.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from ocra_utils import InvalidValueError, ShapeError, as_matrix, as_vector

__all__ = [
    "DEFAULT_MAX_VELOCITY",
    "DEFAULT_MIN_DURATION",
    "Trajectory",
    "TrajectorySample",
    "WaypointTrajectory",
]

DEFAULT_MAX_VELOCITY = 0.05
"""Mean speed of a segment when no timing is given (OCRA's ``MAX_VEL``), units/s."""

DEFAULT_MIN_DURATION = 0.1
"""Shortest segment [s] that ``max_velocity`` timing produces (two equal waypoints...)."""

Waypoints = npt.ArrayLike | pin.SE3 | Sequence[pin.SE3]


@dataclass(frozen=True)
class TrajectorySample:
    """The desired state at one instant.

    Attributes:
        position: a ``(d,)`` array for Euclidean waypoints, a ``pinocchio.SE3`` for poses.
        velocity: ``(d,)``, or ``(6,)`` ``[linear; angular]`` in world-aligned axes for poses.
        acceleration: same shape and axes as ``velocity``.
    """

    position: np.ndarray | pin.SE3
    velocity: np.ndarray
    acceleration: np.ndarray


class Trajectory(ABC):
    """A desired motion over ``[start_time, end_time]`` (seconds).

    The contract: :meth:`sample` is defined for every finite ``t``; before ``start_time`` it
    returns the initial position and after ``end_time`` the final one, both with zero
    velocity and acceleration.
    """

    @property
    @abstractmethod
    def start_time(self) -> float:
        """Time [s] at which the motion starts."""

    @property
    @abstractmethod
    def end_time(self) -> float:
        """Time [s] at which the motion ends."""

    @property
    def duration(self) -> float:
        """``end_time - start_time`` [s]."""
        return self.end_time - self.start_time

    def is_finished(self, t: float) -> bool:
        """Whether ``t`` [s] is at or after the end of the motion."""
        return _check_time(t) >= self.end_time

    @abstractmethod
    def sample(self, t: float) -> TrajectorySample:
        """The desired position, velocity and acceleration at time ``t`` [s]."""


def _check_time(t: float) -> float:
    try:
        value = float(t)
    except (TypeError, ValueError) as exc:
        raise InvalidValueError(f"t: expected a time in seconds, got {t!r}") from exc
    if not math.isfinite(value):
        raise InvalidValueError(f"t: expected a finite time in seconds, got {value}")
    return value


def _positive(value: float, name: str, unit: str) -> float:
    try:
        x = float(value)
    except (TypeError, ValueError) as exc:
        raise InvalidValueError(
            f"{name}: expected a positive number [{unit}], got {value!r}"
        ) from exc
    if not (math.isfinite(x) and x > 0.0):
        raise InvalidValueError(f"{name}: expected a positive finite number [{unit}], got {x}")
    return x


def _as_pose_list(waypoints: object, start: object) -> list[pin.SE3] | None:
    """The waypoints as a list of ``SE3`` copies (``start`` first), or ``None`` if they are
    not poses."""
    if isinstance(waypoints, pin.SE3):
        items: list[object] = [waypoints]
    elif isinstance(waypoints, (list, tuple)) and any(isinstance(w, pin.SE3) for w in waypoints):
        items = list(waypoints)
    else:
        if isinstance(start, pin.SE3):
            raise ShapeError(
                "start: a pinocchio.SE3 start needs pinocchio.SE3 waypoints, got waypoints of "
                f"type {type(waypoints).__name__}"
            )
        return None
    for k, w in enumerate(items):
        if not isinstance(w, pin.SE3):
            raise ShapeError(
                f"waypoints[{k}]: expected every waypoint to be a pinocchio.SE3 (as the others), "
                f"got {type(w).__name__}"
            )
    if start is not None:
        if not isinstance(start, pin.SE3):
            raise ShapeError(
                f"start: expected a pinocchio.SE3 like the waypoints, got {type(start).__name__}"
            )
        items.insert(0, start)
    poses = [pin.SE3(w) for w in items]  # type: ignore[arg-type]
    for k, M in enumerate(poses):
        if not (np.all(np.isfinite(M.rotation)) and np.all(np.isfinite(M.translation))):
            raise InvalidValueError(f"waypoints[{k}]: expected a finite pose, got NaN/inf")
    return poses


def _as_point_array(waypoints: object, start: object) -> np.ndarray:
    """The Euclidean waypoints as an ``(N, d)`` array (``start`` first)."""
    try:
        arr = np.asarray(waypoints, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ShapeError(
            "waypoints: expected an (N, d) array of points or a list of pinocchio.SE3, "
            f"got {type(waypoints).__name__}"
        ) from exc
    if arr.ndim == 1 and start is not None:
        arr = arr[None, :]
    if arr.ndim != 2 or arr.shape[1] == 0:
        raise ShapeError(
            "waypoints: expected an (N, d) array of points (or one (d,) point with start=), "
            f"got shape {arr.shape}"
        )
    points = as_matrix(arr, (None, None), "waypoints")
    if start is not None:
        first = as_vector(start, points.shape[1], "start")
        points = np.vstack([first, points])
    return points.copy()


class WaypointTrajectory(Trajectory):
    """A trajectory through waypoints, one time-scaled segment between each pair.

    Subclasses only choose the time scaling :meth:`time_scaling`.

    Args:
        waypoints: an ``(N, d)`` array of points (one per row), or a list of
            ``pinocchio.SE3`` poses. With ``start``, a single ``(d,)`` point or pose will do.
        start: a waypoint put before the others (typically the current state).
        times: the time [s] of every waypoint (``start`` included), strictly increasing.
        durations: the duration [s] of every segment (``N - 1`` positive numbers); the
            motion starts at ``t0``.
        max_velocity: the mean speed of each segment, in waypoint units per second (m/s for
            poses): a segment lasts ``max(|Δp_i| / max_velocity, min_duration)`` as in OCRA.
            The peak speed is higher (1.875 times for minimum jerk). The default timing, when
            none of ``times``, ``durations``, ``max_velocity``, ``max_angular_velocity`` is
            given, is ``max_velocity = DEFAULT_MAX_VELOCITY`` (0.05, OCRA's).
        max_angular_velocity: for poses, the mean angular speed [rad/s] of each segment: the
            segment lasts at least ``|φ_i| / max_angular_velocity``. Combines with
            ``max_velocity``.
        min_duration: the shortest segment [s] ``max_velocity`` timing may produce.
        t0: the start time [s] with ``durations`` or ``max_velocity`` timing (default 0).

    Raises:
        ShapeError: waypoints, ``start``, ``times`` or ``durations`` of the wrong shape or
            type, fewer than two waypoints.
        InvalidValueError: non-finite waypoints, times not strictly increasing, a
            non-positive duration or speed, conflicting timing arguments.
    """

    def __init__(
        self,
        waypoints: Waypoints,
        *,
        start: npt.ArrayLike | pin.SE3 | None = None,
        times: npt.ArrayLike | None = None,
        durations: npt.ArrayLike | None = None,
        max_velocity: float | None = None,
        max_angular_velocity: float | None = None,
        min_duration: float = DEFAULT_MIN_DURATION,
        t0: float | None = None,
    ) -> None:
        poses = _as_pose_list(waypoints, start)
        self._is_se3 = poses is not None
        if poses is not None:
            self._poses = poses
            self._points = np.array([M.translation for M in poses])
            self._rotations = np.array([M.rotation for M in poses])
            self._phi = np.array(
                [
                    pin.log3(self._rotations[k].T @ self._rotations[k + 1])
                    for k in range(len(poses) - 1)
                ]
            ).reshape(-1, 3)
            # world-axes angular direction R_i φ_i of each segment
            self._omega = np.einsum("kij,kj->ki", self._rotations[:-1], self._phi)
        else:
            if max_angular_velocity is not None:
                raise InvalidValueError(
                    "max_angular_velocity: only meaningful for pinocchio.SE3 waypoints; use "
                    "max_velocity for Euclidean waypoints"
                )
            self._points = _as_point_array(waypoints, start)
        n = self._points.shape[0]
        if n < 2:
            raise ShapeError(f"waypoints: expected at least 2 waypoints (or 1 and start=), got {n}")
        self._deltas = np.diff(self._points, axis=0)
        self._times = self._timing(
            times, durations, max_velocity, max_angular_velocity, min_duration, t0
        )
        self._durations = np.diff(self._times)

    # ------------------------------------------------------------------ timing

    def _timing(
        self,
        times: npt.ArrayLike | None,
        durations: npt.ArrayLike | None,
        max_velocity: float | None,
        max_angular_velocity: float | None,
        min_duration: float,
        t0: float | None,
    ) -> np.ndarray:
        n = self._points.shape[0]
        speed_given = max_velocity is not None or max_angular_velocity is not None
        given = [name for name, v in (("times", times), ("durations", durations)) if v is not None]
        if speed_given:
            given.append("max_velocity")
        if len(given) > 1:
            raise InvalidValueError(
                f"timing: expected one of times, durations or max_velocity, got {given}"
            )
        if times is not None:
            if t0 is not None:
                raise InvalidValueError("t0: not used with times=; the first time is the start")
            stamps = as_vector(times, n, "times (one per waypoint, start included)")
            steps = np.diff(stamps)
            if np.any(steps <= 0.0):
                bad = int(np.flatnonzero(steps <= 0.0)[0])
                raise InvalidValueError(
                    f"times: expected strictly increasing times, got times[{bad}] = "
                    f"{stamps[bad]} then times[{bad + 1}] = {stamps[bad + 1]}"
                )
            return stamps.copy()
        start = 0.0 if t0 is None else _check_time(t0)
        if durations is not None:
            steps = as_vector(durations, n - 1, "durations (one per segment)")
            if np.any(steps <= 0.0):
                raise InvalidValueError(
                    f"durations: expected positive segment durations [s], got {steps.tolist()}"
                )
        else:
            min_dur = _positive(min_duration, "min_duration", "s")
            steps = np.full(n - 1, min_dur)
            if max_velocity is not None or not speed_given:
                vmax = _positive(
                    DEFAULT_MAX_VELOCITY if max_velocity is None else max_velocity,
                    "max_velocity",
                    "units/s",
                )
                steps = np.maximum(steps, np.linalg.norm(self._deltas, axis=1) / vmax)
            if max_angular_velocity is not None:
                wmax = _positive(max_angular_velocity, "max_angular_velocity", "rad/s")
                steps = np.maximum(steps, np.linalg.norm(self._phi, axis=1) / wmax)
        return start + np.concatenate([[0.0], np.cumsum(steps)])

    # ------------------------------------------------------------------ properties

    @property
    def start_time(self) -> float:
        return float(self._times[0])

    @property
    def end_time(self) -> float:
        return float(self._times[-1])

    @property
    def times(self) -> np.ndarray:
        """Time [s] of each waypoint, ``(N,)``."""
        return self._times.copy()

    @property
    def durations(self) -> np.ndarray:
        """Duration [s] of each segment, ``(N - 1,)``."""
        return self._durations.copy()

    @property
    def is_se3(self) -> bool:
        """Whether the waypoints are poses (samples hold a ``pinocchio.SE3``)."""
        return self._is_se3

    @property
    def waypoints(self) -> np.ndarray | list[pin.SE3]:
        """Copies of the waypoints (``start`` included): ``(N, d)`` array or SE3 list."""
        if self._is_se3:
            return [pin.SE3(M) for M in self._poses]
        return self._points.copy()

    # ------------------------------------------------------------------ sampling

    @abstractmethod
    def time_scaling(self, tau: float) -> tuple[float, float, float]:
        """``(s, ds/dτ, d²s/dτ²)`` at ``τ ∈ [0, 1]``, with ``s(0) = 0`` and ``s(1) = 1``."""

    def _rest(self, k: int) -> TrajectorySample:
        size = 6 if self._is_se3 else self._points.shape[1]
        position = pin.SE3(self._poses[k]) if self._is_se3 else self._points[k].copy()
        return TrajectorySample(position, np.zeros(size), np.zeros(size))

    def sample(self, t: float) -> TrajectorySample:
        """The desired state at ``t`` [s] (see the module docstring for the equations).

        At a waypoint's time the sample is exactly that waypoint. Before ``start_time`` and
        from ``end_time`` on, it is the first/last waypoint with zero velocity and
        acceleration.
        """
        t = _check_time(t)
        times = self._times
        if t < times[0]:
            return self._rest(0)
        if t >= times[-1]:
            return self._rest(len(times) - 1)
        i = min(int(np.searchsorted(times, t, side="right")) - 1, len(times) - 2)
        T = self._durations[i]
        s, ds, dds = self.time_scaling((t - times[i]) / T)
        sd = ds / T
        sdd = dds / (T * T)
        dp = self._deltas[i]
        position = self._points[i] + s * dp
        if not self._is_se3:
            return TrajectorySample(position, sd * dp, sdd * dp)
        rotation = self._rotations[i] @ pin.exp3(s * self._phi[i])
        omega = self._omega[i]
        velocity = np.concatenate([sd * dp, sd * omega])
        acceleration = np.concatenate([sdd * dp, sdd * omega])
        return TrajectorySample(pin.SE3(rotation, position), velocity, acceleration)

    def __repr__(self) -> str:
        kind = "SE3" if self._is_se3 else f"R^{self._points.shape[1]}"
        return (
            f"{type(self).__name__}({self._points.shape[0]} {kind} waypoints, "
            f"t=[{self.start_time:g}, {self.end_time:g}] s)"
        )
