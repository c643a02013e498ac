"""Electrical energy of an episode: what a designer pays for (the metrics of issue 24, item 3).

Pure numpy / ``math``, no MuJoCo: :mod:`roachevo.sim.metrics` calls it from both of its
implementations. Per physics substep ``k = 1..nT`` of length ``dt`` and hip ``i`` (the
notation of :mod:`roachevo.sim.metrics`: ``F_{i,k}`` the actuator torque at the hip [N m],
``theta_{i,k}`` its angle [rad]), and per control step ``t`` the voltage ``v_{i,t}`` [V] of
the motor driving hip ``i`` (0 on a hip no motor drives)::

    servo     P_k dt = sum_i max(F_{i,k} (theta_{i,k} - theta_{i,k-1}), 0)             (E1) [J]
    dc_motor  P_k dt = sum_i max(v_{i,t(k)} F_{i,k} / (N K eta), 0) dt                  (E2) [J]
    electrical_energy = sum_k P_k dt + P_standby T dt_c                                 (E3) [J]
    electrical_cot    = electrical_energy / (m g d_eff)                                      [-]
    electrical_per_metre = electrical_energy / d_eff                                   [J/m]
    speed             = d / (T dt_c)                                                      [m/s]

(E1) is an ideal, lossless motor: it pays for the positive mechanical work of each hip and gets
nothing back for negative work. (E2) is ``max(v i, 0)`` of each DC motor, ``v`` the PWM duty
times the supply voltage and ``i`` the real winding current: MuJoCo's ``dcmotor`` with
resistance ``R / eta`` gives the output torque ``F = N K i_mj`` with ``i_mj = eta i``, so ``i =
F / (N K eta)`` (see :mod:`roachevo.sim.drivetrain`); a regenerating motor (``v i < 0``) is not
credited. ``T dt_c`` is the episode's duration (``T`` control steps of ``dt_c``), ``P_standby``
the electronics' constant draw [W], ``d`` and ``d_eff`` Eq. 3.2's distance and its floor, ``m``
the robot's whole mass (payload and the design's tips included). Normalising by ``m`` credits a
design for its own mass: an optimiser lowers ``electrical_cot`` by making the tips heavier
(measured in docs/openroach.md), so ``electrical_per_metre``, the battery energy one metre costs
at the episode's payload, is the figure to optimise. Sums run over the joints left to right,
then the substeps in time order, then the control steps in time order, in both implementations
(bitwise equal results).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

DEFAULT_CONTROL_TIMESTEP: float = 0.003
"""The report's control step [s] (800 steps of 3 ms): the episode duration's default unit."""


@dataclass(frozen=True)
class PowerModel:
    """How the hips' recorded torques become electrical energy (module docstring).

    ``drivetrain`` ``"servo"`` (E1) or ``"dc_motor"`` (E2); ``scale`` [J per summed term]: 1
    for the servo (its terms are joules), ``dt / (N K eta)`` for DC motors (their terms are
    volts times newton metres); ``standby_power`` [W]; ``control_timestep`` [s]. The default is
    the servo, with no standby power, on the report's 3 ms control step.
    """

    drivetrain: str = "servo"
    scale: float = 1.0
    standby_power: float = 0.0
    control_timestep: float = DEFAULT_CONTROL_TIMESTEP

    def __post_init__(self) -> None:
        if self.drivetrain not in ("servo", "dc_motor"):
            raise ValueError(f"drivetrain must be servo or dc_motor, got {self.drivetrain!r}")
        if not (self.scale > 0.0 and self.control_timestep > 0.0 and self.standby_power >= 0.0):
            raise ValueError("scale and control_timestep must be > 0, standby_power >= 0")

    @property
    def needs_voltages(self) -> bool:
        """Whether the per-step hip voltages are an input (``dc_motor``)."""
        return self.drivetrain == "dc_motor"

    def totals(self, motor_terms: float, n_steps: int, distance: float) -> tuple[float, float]:
        """(electrical energy [J] (E3), speed [m/s]) of ``n_steps`` control steps whose summed
        (E1)/(E2) terms are ``motor_terms``, having gone ``distance`` [m] along the path."""
        duration = n_steps * self.control_timestep
        energy = self.scale * motor_terms + self.standby_power * duration
        return energy, distance / duration


SERVO_POWER = PowerModel()


def step_terms(
    power: PowerModel,
    dtheta: npt.NDArray[np.float64],
    torque: npt.NDArray[np.float64],
    volts: npt.NDArray[np.float64] | None,
    n_sub: int,
) -> npt.NDArray[np.float64]:
    """(T,) the summed (E1)/(E2) terms of each control step, vectorised: ``dtheta`` and
    ``torque`` (n T, 6) per substep and hip, ``volts`` (T, 6) per control step and hip (dc
    motors only). Joints left to right, then substeps in order, as :func:`substep_terms`."""
    if power.needs_voltages:
        if volts is None or volts.shape != (torque.shape[0] // n_sub, torque.shape[1]):
            raise ValueError(f"hip_voltages must have shape (T, 6) for the {power.drivetrain}")
        term = np.repeat(volts, n_sub, axis=0) * torque
    else:
        term = torque * dtheta
    positive = np.maximum(term, 0.0)
    sub = positive[:, 0].copy()
    for j in range(1, positive.shape[1]):
        sub += positive[:, j]
    per_step = sub.reshape(-1, n_sub)
    steps = per_step[:, 0].copy()
    for k in range(1, n_sub):
        steps += per_step[:, k]
    return steps


def substep_terms(
    power: PowerModel,
    prev: Sequence[float],
    angles: Sequence[float],
    torques: Sequence[float],
    volts: Sequence[float] | None,
) -> float:
    """The summed (E1)/(E2) term of one substep, joints left to right (bitwise
    :func:`step_terms`'s): ``prev``/``angles`` the hip angles before/after [rad], ``torques``
    [N m], ``volts`` the hips' voltages [V] (dc motors)."""
    total = 0.0  # 0.0 + x == x: the first term as step_terms' first column
    if power.needs_voltages:
        if volts is None:
            raise ValueError(f"hip_voltages are needed for the {power.drivetrain}")
        for v, f in zip(volts, torques, strict=True):
            term = v * f
            total += term if term > 0.0 else 0.0
        return total
    for p, a, f in zip(prev, angles, torques, strict=True):
        term = f * (a - p)
        total += term if term > 0.0 else 0.0
    return total
