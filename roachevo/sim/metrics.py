"""Episode metrics of the report, section 3.2 (Eqs. 3.1-3.3), plus extras: speed and the
electrical energy a designer pays for (Eqs. E1-E3 of :mod:`roachevo.sim.energy`).

Everything is in the PATH frame: the caller has already projected the measured point onto
the path: the whole robot's centre of mass (CoM), legs and tips included (``metrics.position:
com``, the report's definition), or the torso's origin (``torso``, roachevo 0.1). Per control
step ``t = 0..T`` (``t = 0`` is the initial state, before the first action) the caller has

* ``s_t``: arc length of the point's projection along the path [m];
* ``y_t``: signed lateral offset of the point from the path [m], positive to the left;
* ``z_t``: the point's height above the terrain directly under it [m];
* the point's world position ``(x, y, z)`` [m], kept only as the trajectory for plots;

and per physics substep ``k = 0..nT`` (``n`` substeps per control step; ``k = n t`` is the
state after control step ``t``)

* ``theta_{i,k}``: unwrapped angle of hip ``i = 1..6`` after substep ``k`` [rad] (hips
  rotate continuously);
* ``F_{i,k}``: actuator torque of hip ``i`` applied during substep ``k = 1..nT`` [N m].

Metrics (lower is better for every metric in :data:`METRIC_NAMES`)::

    deviation            = sum_t |y_t - y_{t-1}| + |z_t - z_{t-1}|                (3.1) [m]
    distance          d  = s_T - s_0                                                    [m]
    d_eff                = max(d, d_min)                                                [m]
    energy            E  = sum_k sum_i |F_{i,k}| * |theta_{i,k} - theta_{i,k-1}|         [J]
                           (k over the n T physics substeps, the work actually done)
    cost_of_transport    = E / (m * g * d_eff)                                     (3.2) [-]
    normalized_deviation = deviation / d_eff                                       (3.3) [-]
    cross_track_error    = mean_{t=1..T} |y_t|                                          [m]
    progress             = -d                                                           [m]
    speed                = d / (T dt_c)                                               [m/s]
    electrical_energy    = (E1) servo / (E2) dc_motor terms + P_standby T dt_c     (E3) [J]
    electrical_cot       = electrical_energy / (m * g * d_eff)                          [-]
    electrical_per_metre = electrical_energy / d_eff                               [J/m]

(``dt_c`` the control step [s]; the drivetrain's :class:`~roachevo.sim.energy.PowerModel`
says which electrical formula, its scale and the standby power; the default is the servo's
lossless (E1) on the report's 3 ms control step. Eq. 3.2 stays literal: ``F`` is the
actuator torque at each hip, ``mjData.qfrc_actuator``, whatever the drivetrain.)

``d_min`` (default 0.01 m) keeps Eqs. 3.2 and 3.3 finite for a robot that stays put or goes
backwards: it is charged as if it had gone only d_min forward, so any energy spent or any
wobble gives a large, finite cost, never a negative one or a division by zero. A robot that
neither moves its hips nor its body scores 0 on both (see docs/metrics.md, "Caveat").

Two implementations give bitwise-identical results on the same data: :func:`compute_metrics`
(whole arrays, vectorised) and :class:`MetricAccumulator` (one control step at a time).
Both sum the six joints of a substep left to right (joint 1 first), then the substeps of a
control step in time order, and then accumulate the per-control-step increments
sequentially in time order (``np.cumsum`` in :func:`compute_metrics`, ``+=`` in the
accumulator); both finish through the same :func:`_finalize`.

Non-finite inputs raise :class:`NonFiniteMetricError` (a ``ValueError``) naming the
quantity, so a caller can mark the evaluation failed instead of reporting a score.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, fields
from typing import Any, NamedTuple

import numpy as np
import numpy.typing as npt

from roachevo.sim.energy import SERVO_POWER, PowerModel, step_terms, substep_terms

METRICS_VERSION: int = 2
"""Version of what the metrics measure, stored in every run's manifest. 1 (roachevo 0.1): the
torso's origin in Eq. 3.1 and the last physics substep's torque times the whole control step's
hip turn in Eq. 3.2. 2: the whole robot's centre of mass (``metrics.position: com``) and
``|F| |d theta|`` accumulated per physics substep. Runs of another version are never resumed."""

GRAVITY: float = 9.81
"""Gravitational acceleration g used in Eq. 3.2 [m/s^2]."""

DEFAULT_D_MIN: float = 0.01
"""Default floor d_min on the travelled distance in Eqs. 3.2 and 3.3 [m]."""

N_HIPS: int = 6
"""Number of hip joints of the hexapod (the inner sum of Eq. 3.2)."""

METRIC_NAMES: tuple[str, ...] = (
    "deviation",
    "normalized_deviation",
    "cost_of_transport",
    "cross_track_error",
    "progress",
    "electrical_energy",
    "electrical_cot",
    "electrical_per_metre",
)
"""Metrics an :func:`objective` may weight; lower is better for each (``speed`` is higher-better
and reported only: ``progress``, ``-d``, ranks the same at a fixed episode length)."""

# Unit of every scalar of EpisodeMetrics.as_dict(), for tables and exported files.
METRIC_UNITS: dict[str, str] = {
    "deviation": "m",
    "normalized_deviation": "-",
    "cost_of_transport": "-",
    "cross_track_error": "m",
    "progress": "m",
    "distance": "m",
    "energy": "J",
    "speed": "m/s",
    "electrical_energy": "J",
    "electrical_cot": "-",
    "electrical_per_metre": "J/m",
}

THESIS_OBJECTIVE_TERMS: tuple[tuple[str, float], ...] = (
    ("cost_of_transport", 0.025),
    ("deviation", 1.0),
)
"""The report's objective, 0.025 * Eq. 3.2 + 1.0 * Eq. 3.1 (section 3.4, Algorithm 2)."""

FloatArray = npt.NDArray[np.float64]
Vector = Sequence[float] | npt.NDArray[np.floating]


class NonFiniteMetricError(ValueError):
    """A metric input or result is NaN or infinite; ``quantity`` names which one."""

    def __init__(self, quantity: str, detail: str = "") -> None:
        self.quantity = quantity
        message = f"non-finite value (NaN or inf) in {quantity}"
        super().__init__(f"{message}: {detail}" if detail else message)


class StepIncrement(NamedTuple):
    """What one control step adds to the episode totals."""

    deviation: float
    """|y_t - y_{t-1}| + |z_t - z_{t-1}|, this step's term of Eq. 3.1 [m]."""
    energy: float
    """sum over this step's physics substeps k of sum_i |F_{i,k}| * |theta_{i,k} -
    theta_{i,k-1}|, this step's term of Eq. 3.2's numerator [J]."""


_new_tuple = tuple.__new__


@dataclass(frozen=True)
class EpisodeMetrics:
    """Metrics of one episode (see the module docstring for the formulas).

    ``trajectory`` is the world trajectory of the measured point (the robot's CoM, or the
    torso's origin), stored as a read-only float64 copy; it takes no part in ``==`` or
    ``hash``: two episodes compare equal when their scalar metrics are equal.
    """

    deviation: float  # Eq. 3.1 [m]
    cost_of_transport: float  # Eq. 3.2 [-]
    normalized_deviation: float  # Eq. 3.3 [-]
    cross_track_error: float  # mean |y_t| [m]
    progress: float  # -d [m]
    distance: float  # d = s_T - s_0 [m]
    energy: float  # numerator of Eq. 3.2 [J]
    speed: float  # d / episode duration [m/s]
    electrical_energy: float  # Eq. E3 [J]
    electrical_cot: float  # electrical_energy / (m g d_eff) [-]
    electrical_per_metre: float  # electrical_energy / d_eff [J/m]
    trajectory: FloatArray = field(compare=False, repr=False)  # (T+1, 3) x, y, z [m]

    def __post_init__(self) -> None:
        traj = np.array(self.trajectory, dtype=np.float64)
        if traj.ndim != 2 or traj.shape[1] != 3:
            raise ValueError(f"trajectory must have shape (T+1, 3), got {traj.shape}")
        traj.setflags(write=False)
        object.__setattr__(self, "trajectory", traj)

    def as_dict(self) -> dict[str, float]:
        """The ten scalar metrics by name, in field order (everything but the trajectory)."""
        return {f.name: getattr(self, f.name) for f in fields(self) if f.compare}


def _check_params(total_mass: float, d_min: float) -> tuple[float, float]:
    """Validate the robot mass m [kg] and the distance floor d_min [m]."""
    total_mass, d_min = float(total_mass), float(d_min)
    if not math.isfinite(total_mass):
        raise NonFiniteMetricError("total_mass")
    if not math.isfinite(d_min):
        raise NonFiniteMetricError("d_min")
    if total_mass <= 0.0:
        raise ValueError(f"total_mass must be > 0 kg, got {total_mass}")
    if d_min <= 0.0:
        raise ValueError(f"d_min must be > 0 m, got {d_min}")
    if total_mass * GRAVITY * d_min == 0.0:
        raise ValueError("total_mass * g * d_min underflows to 0")
    return total_mass, d_min


def _scalars(
    deviation: float,
    energy: float,
    abs_lateral_sum: float,
    n_steps: int,
    distance: float,
    total_mass: float,
    d_min: float,
    motor_terms: float = 0.0,
    power: PowerModel = SERVO_POWER,
) -> dict[str, float]:
    """Episode totals -> the scalar metrics (shared by both implementations)."""
    if n_steps < 1:
        raise ValueError("an episode needs at least one control step (T >= 1)")
    d_eff = max(distance, d_min)
    electrical, speed = power.totals(motor_terms, n_steps, distance)  # Eq. E3, speed
    return {
        "deviation": deviation,
        "cost_of_transport": energy / (total_mass * GRAVITY * d_eff),
        "normalized_deviation": deviation / d_eff,
        "cross_track_error": abs_lateral_sum / n_steps,
        "progress": -distance,
        "distance": distance,
        "energy": energy,
        "speed": speed,
        "electrical_energy": electrical,
        "electrical_cot": electrical / (total_mass * GRAVITY * d_eff),
        "electrical_per_metre": electrical / d_eff,
    }


def _finalize(
    totals: dict[str, float],
    trajectory: FloatArray | Sequence[tuple[float, float, float]],
) -> EpisodeMetrics:
    """Turn the scalar metrics and the trajectory into :class:`EpisodeMetrics`."""
    metrics = EpisodeMetrics(**totals, trajectory=np.asarray(trajectory, dtype=np.float64))
    for name in ("deviation", "energy", "distance", "speed", *METRIC_NAMES):  # causes first
        if not math.isfinite(getattr(metrics, name)):  # finite inputs, overflowing sums
            raise NonFiniteMetricError(name, "overflow in the episode totals")
    return metrics


def _as_array(name: str, value: npt.ArrayLike, shape: tuple[int, ...]) -> FloatArray:
    """``value`` as float64 of exactly ``shape``; ValueError / NonFiniteMetricError if not."""
    arr = np.asarray(value, dtype=np.float64)
    if arr.shape != shape:
        raise ValueError(f"{name} must have shape {shape}, got {arr.shape}")
    if not np.isfinite(arr).all():
        bad = np.argwhere(~np.isfinite(arr))[0]
        raise NonFiniteMetricError(name, f"first at index {tuple(int(i) for i in bad)}")
    return arr


def compute_metrics(
    s: npt.ArrayLike,
    lateral: npt.ArrayLike,
    height: npt.ArrayLike,
    com: npt.ArrayLike,
    hip_angles: npt.ArrayLike,
    hip_torques: npt.ArrayLike,
    total_mass: float,
    d_min: float = DEFAULT_D_MIN,
    hip_voltages: npt.ArrayLike | None = None,
    power: PowerModel = SERVO_POWER,
) -> EpisodeMetrics:
    """Metrics of a whole episode of ``T`` control steps (Eqs. 3.1-3.3, E1-E3), vectorised.

    Args:
        s: (T+1,) arc length along the path [m].
        lateral: (T+1,) signed lateral offset y from the path, positive left [m].
        height: (T+1,) height z of the measured point above the terrain under it [m].
        com: (T+1, 3) world position of the measured point (CoM or torso origin) [m];
            returned as the trajectory.
        hip_angles: (n T + 1, 6) unwrapped hip angles theta [rad] after each of the n
            physics substeps per control step (row 0: initial state; row n t: after step t).
            n is inferred from the row count; n = 1 gives one row per control step.
        hip_torques: (n T, 6) hip torques F applied during substeps 1..nT [N m].
        total_mass: robot mass m [kg], > 0.
        d_min: floor on the distance in Eqs. 3.2 and 3.3 [m], > 0.
        hip_voltages: (T, 6) voltage of the motor driving each hip during each control step
            [V] (0 where none does); needed by, and only by, a ``dc_motor`` ``power``.
        power: the drivetrain's electrical model (default: the servo's, Eq. E1).

    Eq. 3.2's numerator is ``E = sum_k sum_i |F_{i,k}| |theta_{i,k} - theta_{i,k-1}|``, k over
    the substeps: the six joints of a substep are added left to right, the n substeps of a
    control step in time order, and the per-step increments with ``np.cumsum`` (sequential,
    time order), so the result is bitwise equal to :class:`MetricAccumulator`'s. T = 800
    takes ~55 us (n = 1), ~75 us (n = 3).

    Raises:
        ValueError: on a wrong shape, T < 1, total_mass <= 0 or d_min <= 0.
        NonFiniteMetricError: on NaN / inf in any input, naming it.
    """
    total_mass, d_min = _check_params(total_mass, d_min)
    s_arr = np.asarray(s, dtype=np.float64)
    if s_arr.ndim != 1 or s_arr.shape[0] < 2:
        raise ValueError(f"s must have shape (T+1,) with T >= 1, got {s_arr.shape}")
    n = s_arr.shape[0]
    s_arr = _as_array("s", s_arr, (n,))
    y = _as_array("lateral", lateral, (n,))
    z = _as_array("height", height, (n,))
    traj = _as_array("com", com, (n, 3))
    n_sub = _substeps(np.shape(hip_angles), n - 1)
    theta = _as_array("hip_angles", hip_angles, ((n - 1) * n_sub + 1, N_HIPS))
    torque = _as_array("hip_torques", hip_torques, ((n - 1) * n_sub, N_HIPS))
    volts = None
    if hip_voltages is not None and power.needs_voltages:
        volts = _as_array("hip_voltages", hip_voltages, (n - 1, N_HIPS))

    with np.errstate(over="ignore", invalid="ignore"):  # overflow: _finalize raises
        step_dev = np.abs(np.diff(y)) + np.abs(np.diff(z))
        dtheta = np.diff(theta, axis=0)
        work = np.abs(torque) * np.abs(dtheta)  # (nT, 6) per substep, joint
        sub_energy = work[:, 0].copy()
        for j in range(1, N_HIPS):  # joint order, as in MetricAccumulator.step
            sub_energy += work[:, j]
        per_step = sub_energy.reshape(n - 1, n_sub)
        step_energy = per_step[:, 0].copy()
        for k in range(1, n_sub):  # substep order, as in MetricAccumulator.step
            step_energy += per_step[:, k]
        deviation = float(np.cumsum(step_dev)[-1])
        energy = float(np.cumsum(step_energy)[-1])
        motor_terms = float(np.cumsum(step_terms(power, dtheta, torque, volts, n_sub))[-1])
        abs_lateral_sum = float(np.cumsum(np.abs(y[1:]))[-1])
        distance = float(s_arr[-1] - s_arr[0])
    totals = _scalars(
        deviation, energy, abs_lateral_sum, n - 1, distance, total_mass, d_min, motor_terms, power
    )
    return _finalize(totals, traj)


def _substeps(shape: tuple[int, ...], n_steps: int) -> int:
    """Physics substeps per control step n implied by a (n T + 1, 6) ``hip_angles`` shape."""
    rows = shape[0] if len(shape) == 2 and shape[1] == N_HIPS else 0
    if rows < n_steps + 1 or (rows - 1) % n_steps:
        raise ValueError(
            f"hip_angles must have shape (n T + 1, {N_HIPS}) for T = {n_steps} control steps "
            f"of n >= 1 substeps, e.g. ({n_steps + 1}, {N_HIPS}); got {shape}"
        )
    return (rows - 1) // n_steps


def _check_finite(named: Sequence[tuple[str, Sequence[float]]]) -> None:
    """Raise :class:`NonFiniteMetricError` naming the first quantity with a NaN / inf."""
    for name, values in named:
        if not all(math.isfinite(v) for v in values):
            raise NonFiniteMetricError(name)


def _named_state(
    s: float, y: float, z: float, com: Sequence[float], angles: Sequence[float]
) -> list[tuple[str, Sequence[float]]]:
    """A state's values by quantity name, for :func:`_check_finite`."""
    return [("s", (s,)), ("lateral", (y,)), ("height", (z,)), ("com", com), ("hip_angles", angles)]


_ROW = (list, tuple, np.ndarray)  # a row of 6 hip values inside one control step's rows


def _substep_work(
    prev: Sequence[float], angles: Sequence[float], torques: Sequence[float]
) -> float:
    """sum_i |F_i| |theta_i - theta_i,prev| of one substep, joints left to right as
    :func:`compute_metrics` adds its columns (bitwise equal)."""
    p0, p1, p2, p3, p4, p5 = prev
    a0, a1, a2, a3, a4, a5 = angles
    f0, f1, f2, f3, f4, f5 = torques
    w = abs(f0) * abs(a0 - p0) + abs(f1) * abs(a1 - p1) + abs(f2) * abs(a2 - p2)
    return w + abs(f3) * abs(a3 - p3) + abs(f4) * abs(a4 - p4) + abs(f5) * abs(a5 - p5)


class MetricAccumulator:
    """The metrics of :func:`compute_metrics`, accumulated one control step at a time.

    Call :meth:`reset` with the initial state (t = 0), :meth:`step` once per control step
    (t = 1..T) and :meth:`result` at the end. The result is bitwise equal to
    :func:`compute_metrics` on the same data.
    """

    __slots__ = (
        "_abs_lateral",
        "_d_min",
        "_deviation",
        "_electrical",
        "_energy",
        "_mass",
        "_n",
        "_power",
        "_prev_angles",
        "_s",
        "_s0",
        "_trajectory",
        "_y",
        "_z",
    )

    def __init__(
        self, total_mass: float, d_min: float = DEFAULT_D_MIN, power: PowerModel = SERVO_POWER
    ) -> None:
        """``total_mass`` m [kg] > 0; ``d_min`` floor on the distance [m] > 0; ``power`` the
        drivetrain's electrical model (as :func:`compute_metrics`'s)."""
        self._mass, self._d_min = _check_params(total_mass, d_min)
        self._power = power
        self._prev_angles: tuple[float, ...] | None = None
        self._s0 = self._s = self._y = self._z = 0.0
        self._deviation = self._energy = self._abs_lateral = self._electrical = 0.0
        self._n = 0
        self._trajectory: list[tuple[float, float, float]] = []

    def reset(
        self, s0: float, lateral0: float, height0: float, com0: Vector, hip_angles0: Vector
    ) -> None:
        """Start an episode at the initial state t = 0 (units as in :meth:`step`)."""
        com = tuple(float(v) for v in com0)
        angles = tuple(float(v) for v in hip_angles0)
        if len(com) != 3:
            raise ValueError(f"com0 must have 3 values, got {len(com)}")
        if len(angles) != N_HIPS:
            raise ValueError(f"hip_angles0 must have {N_HIPS} values, got {len(angles)}")
        s0, lateral0, height0 = float(s0), float(lateral0), float(height0)
        _check_finite(_named_state(s0, lateral0, height0, com, angles))
        self._s0 = self._s = s0
        self._y, self._z = lateral0, height0
        self._prev_angles = angles
        self._deviation = self._energy = self._abs_lateral = self._electrical = 0.0
        self._n = 0
        self._trajectory = [(com[0], com[1], com[2])]

    def step(
        self,
        s: float,
        lateral: float,
        height: float,
        com: Vector,
        hip_angles: Vector | Sequence[Vector] | npt.NDArray[np.floating],
        hip_torques: Vector | Sequence[Vector] | npt.NDArray[np.floating],
        hip_voltages: Vector | None = None,
    ) -> StepIncrement:
        """Add control step t: state after it, torques and voltages applied during it.

        ``s`` [m], ``lateral`` y [m], ``height`` z [m], ``com`` 3 world coordinates [m];
        ``hip_angles`` the 6 unwrapped hip angles [rad] after each of the step's n physics
        substeps and ``hip_torques`` the 6 torques [N m] applied during each: n rows of 6
        (the last angle row is the state after step t), or 6 plain values for n = 1. The
        energy increment is ``sum_k sum_i |F_{i,k}| |theta_{i,k} - theta_{i,k-1}|`` over the
        substeps k (joints left to right, then substeps in order, as :func:`compute_metrics`).
        ``hip_voltages``: the 6 hips' motor voltages during the step [V] (a ``dc_motor`` power
        model's input, Eq. E2). Returns this step's terms of Eq. 3.1 [m] and of Eq. 3.2's
        numerator [J] (the electrical terms accumulate alongside). Plain-float
        arithmetic, numpy arrays turned into lists first: one call takes ~1.2 us (n = 1) /
        ~2.5 us (n = 3) with list inputs (timeit, CPython 3.11, numpy 2.4, AMD EPYC).
        """
        prev = self._prev_angles
        if prev is None:
            raise RuntimeError("MetricAccumulator.step() called before reset()")
        # Any: 6 values or rows of 6, told apart below; a wrong shape raises ValueError.
        angles_in: Any = hip_angles.tolist() if isinstance(hip_angles, np.ndarray) else hip_angles
        torques_in: Any = (
            hip_torques.tolist() if isinstance(hip_torques, np.ndarray) else hip_torques
        )
        if isinstance(com, np.ndarray):
            com = com.tolist()
        volts = self._voltages(hip_voltages)
        power = self._power
        try:
            cx, cy, cz = com
            last: Sequence[float]
            if isinstance(angles_in[0], _ROW) or isinstance(torques_in[0], _ROW):
                angle_rows, torque_rows = angles_in, torques_in
                de = el = 0.0  # 0.0 + w == w exactly, as compute_metrics' first column
                last = prev
                for angles, torques in zip(angle_rows, torque_rows, strict=True):
                    de += _substep_work(last, angles, torques)  # substeps in time order
                    el += substep_terms(power, last, angles, torques, volts)
                    last = angles
                if not angle_rows:
                    raise ValueError("no substeps")
            else:  # 6 plain values each: one substep (the loop would cost ~0.6 us)
                angle_rows, torque_rows = (angles_in,), (torques_in,)
                de, last = _substep_work(prev, angles_in, torques_in), angles_in
                el = substep_terms(power, prev, angles_in, torques_in, volts)
            a0, a1, a2, a3, a4, a5 = last
        except (ValueError, IndexError, TypeError) as exc:
            raise ValueError(
                f"step() needs {N_HIPS} hip_angles, {N_HIPS} hip_torques (or as many rows of "
                f"{N_HIPS} of each, one per physics substep) and 3 com values"
            ) from exc
        s, y, z = float(s), float(lateral), float(height)
        ddev = abs(y - self._y) + abs(z - self._z)
        if not math.isfinite(ddev + de + s + cx + cy + cz + el):  # one check on the fast path
            named = _named_state(s, y, z, (cx, cy, cz), [a for r in angle_rows for a in r])
            named += [("hip_torques", [f for r in torque_rows for f in r])]
            named += [("deviation increment", (ddev,)), ("energy increment", (de,))]
            _check_finite(named)  # passes if only this check's own sum overflowed
        self._deviation += ddev
        self._energy += de
        self._electrical += el
        self._abs_lateral += abs(y)
        self._n += 1
        self._s, self._y, self._z = s, y, z
        self._prev_angles = (a0, a1, a2, a3, a4, a5)
        self._trajectory.append((cx, cy, cz))
        return _new_tuple(StepIncrement, (ddev, de))  # skips NamedTuple.__new__: ~0.1 us

    def _voltages(self, hip_voltages: Vector | None) -> list[float] | None:
        """The step's 6 hip voltages as floats (checked finite), or None for a servo model."""
        if not self._power.needs_voltages:
            return None
        volts = [float(v) for v in hip_voltages] if hip_voltages is not None else []
        if len(volts) != N_HIPS:
            raise ValueError(f"a dc_motor power model needs {N_HIPS} hip_voltages per step")
        _check_finite([("hip_voltages", volts)])
        return volts

    @property
    def n_steps(self) -> int:
        """Control steps taken since :meth:`reset`."""
        return self._n

    def result(self) -> EpisodeMetrics:
        """Metrics of the episode so far (needs :meth:`reset` and at least one step)."""
        return _finalize(self.scalars(), self._trajectory)

    def scalars(self) -> dict[str, float]:
        """The scalar metrics so far, without building the trajectory array (cheap enough to
        call every step, e.g. for a per-step reward)."""
        if self._prev_angles is None:
            raise RuntimeError("MetricAccumulator.result() called before reset()")
        return _scalars(
            deviation=self._deviation,
            energy=self._energy,
            abs_lateral_sum=self._abs_lateral,
            n_steps=self._n,
            distance=self._s - self._s0,
            total_mass=self._mass,
            d_min=self._d_min,
            motor_terms=self._electrical,
            power=self._power,
        )


def objective(
    metrics: EpisodeMetrics | Mapping[str, float], terms: Sequence[tuple[str, float]]
) -> float:
    """Weighted sum ``sum_k w_k * metric_k`` of metrics named in :data:`METRIC_NAMES`.

    The report's objective is ``THESIS_OBJECTIVE_TERMS``: 0.025 * cost_of_transport
    (Eq. 3.2) + 1.0 * deviation (Eq. 3.1). Lower is better.

    Raises:
        ValueError: no terms, a name not in METRIC_NAMES, a name given twice, a metric
            missing from a mapping, or a non-finite weight.
        NonFiniteMetricError: a weighted metric is NaN / inf.
    """
    values = metrics.as_dict() if isinstance(metrics, EpisodeMetrics) else metrics
    if not terms:
        raise ValueError("objective needs at least one (metric_name, weight) term")
    total = 0.0
    seen: set[str] = set()
    for name, weight in terms:
        if name not in METRIC_NAMES:
            raise ValueError(f"unknown metric {name!r}; expected one of {METRIC_NAMES}")
        if name in seen:
            raise ValueError(f"metric {name!r} appears more than once in the objective")
        seen.add(name)
        if not math.isfinite(weight):
            raise ValueError(f"weight of {name!r} must be finite, got {weight}")
        if name not in values:
            raise ValueError(f"metric {name!r} missing from the metrics given")
        value = float(values[name])
        if not math.isfinite(value):
            raise NonFiniteMetricError(name)
        total += float(weight) * value
    return total
