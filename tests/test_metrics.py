"""Tests of roachevo.sim.metrics: hand-computed episodes, accumulator == vectorised, errors."""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from roachevo.sim.metrics import (
    DEFAULT_D_MIN,
    GRAVITY,
    METRIC_NAMES,
    N_HIPS,
    THESIS_OBJECTIVE_TERMS,
    EpisodeMetrics,
    MetricAccumulator,
    NonFiniteMetricError,
    StepIncrement,
    compute_metrics,
    objective,
)

Arr = npt.NDArray[np.float64]
Episode = tuple[Arr, Arr, Arr, Arr, Arr, Arr]
MASS = 2.0  # kg


def episode(
    s: npt.ArrayLike,
    lateral: npt.ArrayLike | None = None,
    height: npt.ArrayLike | None = None,
    hip_angles: Arr | None = None,
    hip_torques: Arr | None = None,
) -> Episode:
    """Full input arrays from the parts a test cares about (the rest: still legs, z = 5 cm)."""
    s_arr = np.asarray(s, dtype=float)
    n = s_arr.shape[0]
    y = np.zeros(n) if lateral is None else np.asarray(lateral, dtype=float)
    z = np.full(n, 0.05) if height is None else np.asarray(height, dtype=float)
    com = np.stack([s_arr, y, z], axis=1)
    theta = np.zeros((n, N_HIPS)) if hip_angles is None else hip_angles
    torque = np.ones((n - 1, N_HIPS)) if hip_torques is None else hip_torques
    return s_arr, y, z, com, theta, torque


def accumulate(ep: Episode, mass: float = MASS, d_min: float = DEFAULT_D_MIN) -> EpisodeMetrics:
    """Feed an episode to a MetricAccumulator step by step (numpy rows, as dm-control would):
    with one substep per control step a flat row of 6, with n substeps an (n, 6) block."""
    s, y, z, com, theta, torque = ep
    acc = MetricAccumulator(mass, d_min)
    acc.reset(s[0], y[0], z[0], com[0], theta[0])
    n = (theta.shape[0] - 1) // (s.shape[0] - 1)
    for t in range(1, s.shape[0]):
        if n == 1:
            acc.step(s[t], y[t], z[t], com[t], theta[t], torque[t - 1])
        else:
            rows = slice(n * (t - 1), n * t)
            acc.step(s[t], y[t], z[t], com[t], theta[rows.start + 1 : rows.stop + 1], torque[rows])
    return acc.result()


def both(ep: Episode, mass: float = MASS, d_min: float = DEFAULT_D_MIN) -> EpisodeMetrics:
    """compute_metrics on the episode, after checking the accumulator gives the same."""
    vec = compute_metrics(*ep, total_mass=mass, d_min=d_min)
    assert accumulate(ep, mass, d_min) == vec
    return vec


# --- hand-computed episodes ------------------------------------------------------------


def test_straight_along_path_at_constant_height() -> None:
    t_steps = 800
    s = np.arange(t_steps + 1) * 0.001  # 1 mm per step, 0.8 m in all
    theta = np.outer(np.arange(t_steps + 1) * 0.25, np.ones(N_HIPS))  # every hip 0.25 rad/step
    torque = np.full((t_steps, N_HIPS), 0.5)
    m = both(episode(s, hip_angles=theta, hip_torques=torque))
    assert m.deviation == 0.0
    assert m.normalized_deviation == 0.0
    assert m.cross_track_error == 0.0
    assert m.distance == pytest.approx(0.8, rel=1e-12)
    assert m.progress == -m.distance
    energy = t_steps * N_HIPS * 0.5 * 0.25  # 600 J, exact in binary
    assert m.energy == energy
    assert m.cost_of_transport == pytest.approx(energy / (MASS * GRAVITY * 0.8), rel=1e-12)
    assert m.trajectory.shape == (t_steps + 1, 3)


def test_zig_zag_lateral_deviation_and_cross_track() -> None:
    y = [0.0, 0.01, -0.01, 0.01, -0.01]  # |dy| = 0.01, 0.02, 0.02, 0.02
    m = both(episode(s=[0.0, 0.1, 0.2, 0.3, 0.4], lateral=y))
    assert m.deviation == pytest.approx(0.07, rel=1e-12)
    assert m.normalized_deviation == pytest.approx(0.07 / 0.4, rel=1e-12)
    assert m.cross_track_error == pytest.approx(0.01, rel=1e-12)  # mean |y_t|, t = 1..4


def test_cross_track_is_signed_offset_magnitude_not_its_change() -> None:
    m = both(episode(s=[0.0, 0.1, 0.2], lateral=[0.03, 0.03, 0.03]))
    assert m.deviation == 0.0  # Eq. 3.1 only sees changes of y
    assert m.cross_track_error == pytest.approx(0.03, rel=1e-12)


def test_height_bump_counts_in_deviation() -> None:
    z = [0.05, 0.05, 0.07, 0.05, 0.05]  # up 2 cm and down again
    m = both(episode(s=[0.0, 0.1, 0.2, 0.3, 0.4], height=z))
    assert m.deviation == pytest.approx(0.04, rel=1e-12)
    assert m.cross_track_error == 0.0


def test_cost_of_transport_two_joints_moving() -> None:
    theta = np.zeros((3, N_HIPS))
    torque = np.full((2, N_HIPS), 3.0)  # torque on still joints does no work
    theta[:, 0] = [0.0, 0.5, 1.5]
    torque[:, 0] = [2.0, -1.0]  # 2 * 0.5 + |-1| * 1.0 = 2 J
    theta[:, 3] = [0.0, -0.25, -0.25]
    torque[:, 3] = [-4.0, 100.0]  # 4 * 0.25 + 100 * 0 = 1 J
    m = both(episode(s=[0.0, 0.2, 0.5], hip_angles=theta, hip_torques=torque))
    assert m.energy == 3.0
    assert m.distance == 0.5
    assert m.cost_of_transport == pytest.approx(3.0 / (MASS * GRAVITY * 0.5), rel=1e-15)


def test_unwrapped_angles_count_full_rotations() -> None:
    theta = np.zeros((3, N_HIPS))
    theta[:, 2] = [100.0, 100.0 + 2 * math.pi, 100.0 + 4 * math.pi]  # two whole turns
    torque = np.zeros((2, N_HIPS))
    torque[:, 2] = 1.0
    m = both(episode(s=[0.0, 0.5, 1.0], hip_angles=theta, hip_torques=torque))
    assert m.energy == pytest.approx(4 * math.pi, rel=1e-12)


def test_energy_is_summed_per_physics_substep() -> None:
    """Eq. 3.2 per substep: |F_k| |dtheta_k| summed over the substeps, not the last substep's
    torque times the whole control step's turn (metrics version 1: 3 * 1.5 = 4.5 J here)."""
    theta = np.zeros((2 * 3 + 1, N_HIPS))  # T = 2 control steps of n = 3 substeps
    torque = np.zeros((6, N_HIPS))
    theta[:, 1] = [0.0, 0.5, 1.0, 1.5, 1.5, 1.5, 2.0]
    torque[:, 1] = [1.0, -2.0, 3.0, 7.0, 7.0, 0.5]  # 0.5 + 1 + 1.5 | 0 + 0 + 0.25 = 3.25 J
    m = both(episode(s=[0.0, 0.25, 0.5], hip_angles=theta, hip_torques=torque))
    assert m.energy == 3.25
    assert m.cost_of_transport == pytest.approx(3.25 / (MASS * GRAVITY * 0.5), rel=1e-15)
    acc = MetricAccumulator(MASS)
    acc.reset(0.0, 0.0, 0.05, [0.0, 0.0, 0.05], theta[0])
    first = acc.step(0.25, 0.0, 0.05, [0.25, 0.0, 0.05], theta[1:4], torque[0:3])
    second = acc.step(0.5, 0.0, 0.05, [0.5, 0.0, 0.05], theta[4:7].tolist(), torque[3:6].tolist())
    assert (first.energy, second.energy) == (3.0, 0.25)
    assert acc.result() == m


def test_one_substep_block_equals_a_flat_row() -> None:
    s, y, z, com, theta, torque = churning_legs([0.0, 0.1, 0.3], wobble=0.01)
    blocks, flat = MetricAccumulator(MASS), MetricAccumulator(MASS)
    for acc in (blocks, flat):
        acc.reset(s[0], y[0], z[0], com[0], theta[0])
    for t in (1, 2):
        assert blocks.step(s[t], y[t], z[t], com[t], theta[t : t + 1], torque[t - 1 : t]) == (
            flat.step(s[t], y[t], z[t], com[t], theta[t], torque[t - 1])
        )
    assert blocks.result() == flat.result() == compute_metrics(s, y, z, com, theta, torque, MASS)


# --- d_min: standing still, going backwards --------------------------------------------


def churning_legs(s: list[float], wobble: float = 0.0) -> Episode:
    """Hips turning 0.5 rad/step at 1 N m each while the body goes along ``s``."""
    n = len(s)
    theta = np.outer(np.arange(n) * 0.5, np.ones(N_HIPS))
    z = 0.05 + wobble * (np.arange(n) % 2)
    return episode(s, height=z, hip_angles=theta, hip_torques=np.ones((n - 1, N_HIPS)))


@pytest.mark.parametrize(
    "s", [[0.0, 0.0, 0.0, 0.0], [0.3, 0.2, 0.1, 0.0], [0.0, 0.004, 0.008, 0.009]]
)
def test_no_or_backward_progress_gets_large_finite_cost(s: list[float]) -> None:
    m = both(churning_legs(s, wobble=0.01))
    energy = 3 * N_HIPS * 0.5  # 9 J
    assert m.energy == energy
    assert m.distance == pytest.approx(s[-1] - s[0])
    assert m.progress == -m.distance
    # Charged as if it had gone d_min = 1 cm forward, whatever it really did (d <= d_min).
    assert m.cost_of_transport == pytest.approx(energy / (MASS * GRAVITY * DEFAULT_D_MIN))
    assert m.normalized_deviation == pytest.approx(0.03 / DEFAULT_D_MIN)
    assert math.isfinite(m.cost_of_transport) and m.cost_of_transport > 40.0
    forward = both(churning_legs([0.0, 0.1, 0.2, 0.3], wobble=0.01))
    assert forward.cost_of_transport < m.cost_of_transport / 25
    assert objective(forward, THESIS_OBJECTIVE_TERMS) < objective(m, THESIS_OBJECTIVE_TERMS)


def test_d_min_is_configurable() -> None:
    m = both(churning_legs([0.0, 0.0]), d_min=0.1)
    assert m.cost_of_transport == pytest.approx(N_HIPS * 0.5 / (MASS * GRAVITY * 0.1))


def test_idle_robot_scores_zero_known_limitation() -> None:
    """No hip motion means no energy, so d_min cannot make CoT large: see docs/metrics.md."""
    m = both(episode(s=[0.0, 0.0, 0.0]))
    assert m.cost_of_transport == 0.0 and m.deviation == 0.0
    assert objective(m, THESIS_OBJECTIVE_TERMS) == 0.0
    assert m.progress == 0.0  # weighting progress is what penalises idling


# --- accumulator == compute_metrics ----------------------------------------------------

finite = st.floats(-1e3, 1e3, allow_nan=False, allow_infinity=False, width=64)


@st.composite
def random_episodes(draw: st.DrawFn) -> Episode:
    n = draw(st.integers(2, 40))

    def arr(*shape: int) -> Arr:
        return draw(arrays(np.float64, shape, elements=finite))

    sub = draw(st.sampled_from([1, 1, 2, 3, 5]))  # physics substeps per control step
    if draw(st.booleans()):  # hypothesis' own values: edge cases (0, -0.0, +-1e3, repeats)
        k = (n - 1) * sub
        return arr(n), arr(n), arr(n), arr(n, 3), arr(k + 1, N_HIPS), arr(k, N_HIPS)
    # Generic floats from a seeded generator, where the rounding of a different summation
    # order would show; lengths up to a whole 800-step episode.
    n = draw(st.integers(2, 801))
    k = (n - 1) * sub
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    s = np.cumsum(rng.normal(1e-3, 1e-3, n))
    y, z = rng.normal(0.0, 0.02, n), 0.05 + rng.normal(0.0, 0.005, n)
    theta = np.cumsum(rng.normal(0.05, 0.1, (k + 1, N_HIPS)), axis=0)
    return s, y, z, rng.normal(size=(n, 3)), theta, rng.normal(0.0, 0.3, (k, N_HIPS))


@settings(max_examples=150, deadline=None)
@given(ep=random_episodes(), mass=st.floats(0.1, 10.0), d_min=st.floats(1e-3, 1.0))
def test_accumulator_bitwise_equals_compute_metrics(ep: Episode, mass: float, d_min: float) -> None:
    # Tolerance: none. Both sum the 6 joints of a substep left to right, the substeps of a
    # step in time order and the steps in time order (np.cumsum vs +=), so even the
    # floating-point rounding is the same.
    vec = compute_metrics(*ep, total_mass=mass, d_min=d_min)
    acc = accumulate(ep, mass, d_min)
    assert acc == vec
    assert acc.as_dict() == vec.as_dict()
    assert np.array_equal(acc.trajectory, vec.trajectory)


@settings(max_examples=50, deadline=None)
@given(ep=random_episodes())
def test_step_increments_and_plain_float_inputs(ep: Episode) -> None:
    s, y, z, com, theta, torque = ep
    n = (theta.shape[0] - 1) // (s.shape[0] - 1)  # substeps per control step
    acc = MetricAccumulator(MASS)
    acc.reset(float(s[0]), float(y[0]), float(z[0]), com[0].tolist(), theta[0].tolist())
    incs = []
    for t in range(1, s.shape[0]):
        angles, torques = theta[n * (t - 1) + 1 : n * t + 1], torque[n * (t - 1) : n * t]
        if n == 1:
            angles, torques = angles[0], torques[0]
        row = (s[t].item(), y[t].item(), z[t].item(), com[t].tolist(), angles.tolist())
        inc = acc.step(*row, torques.tolist())
        assert isinstance(inc, StepIncrement)
        incs.append(inc)
    assert acc.n_steps == s.shape[0] - 1
    dev = np.abs(np.diff(y)) + np.abs(np.diff(z))
    work = np.sum(np.abs(torque) * np.abs(np.diff(theta, axis=0)), axis=1)
    energy = work.reshape(s.shape[0] - 1, n).sum(axis=1)
    np.testing.assert_allclose([i.deviation for i in incs], dev, rtol=1e-12, atol=0)
    np.testing.assert_allclose([i.energy for i in incs], energy, rtol=1e-12, atol=1e-9)
    assert acc.result() == compute_metrics(*ep, total_mass=MASS)


def test_accumulator_reset_starts_a_fresh_episode() -> None:
    first, second = churning_legs([0.0, 1.0, 2.0], 0.5), churning_legs([5.0, 5.1, 5.3])
    acc = MetricAccumulator(MASS)
    for ep in (first, second):
        s, y, z, com, theta, torque = ep
        acc.reset(s[0], y[0], z[0], com[0], theta[0])
        for t in (1, 2):
            acc.step(s[t], y[t], z[t], com[t], theta[t], torque[t - 1])
    assert acc.result() == compute_metrics(*second, total_mass=MASS)


# --- objective -------------------------------------------------------------------------


def test_objective_thesis_default_weights() -> None:
    assert THESIS_OBJECTIVE_TERMS == (("cost_of_transport", 0.025), ("deviation", 1.0))
    values = {"cost_of_transport": 40.0, "deviation": 0.5, "progress": -3.0}
    assert objective(values, THESIS_OBJECTIVE_TERMS) == pytest.approx(0.025 * 40.0 + 0.5)
    m = both(churning_legs([0.0, 0.1, 0.3], wobble=0.01))
    expected = 0.025 * m.cost_of_transport + 1.0 * m.deviation
    assert objective(m, THESIS_OBJECTIVE_TERMS) == pytest.approx(expected, rel=1e-15)
    assert objective(m, [("progress", 2.0)]) == pytest.approx(-0.6)


@pytest.mark.parametrize("name", METRIC_NAMES)
def test_objective_accepts_every_metric_name(name: str) -> None:
    m = both(churning_legs([0.0, 0.1, 0.3], wobble=0.01))
    assert objective(m, [(name, 3.0)]) == pytest.approx(3.0 * m.as_dict()[name])


@pytest.mark.parametrize(
    ("terms", "match"),
    [
        ([("speed", 1.0)], "unknown metric 'speed'"),
        ([("energy", 1.0)], "unknown metric 'energy'"),  # reported, not an objective term
        ([], "at least one"),
        ([("deviation", 1.0), ("deviation", 2.0)], "more than once"),
        ([("deviation", math.nan)], "must be finite"),
        ([("cross_track_error", 1.0)], "missing"),
    ],
)
def test_objective_rejects_bad_terms(terms: list[tuple[str, float]], match: str) -> None:
    with pytest.raises(ValueError, match=match):
        objective({"deviation": 1.0, "cost_of_transport": 2.0}, terms)


def test_objective_non_finite_metric_value() -> None:
    with pytest.raises(NonFiniteMetricError, match="deviation"):
        objective({"deviation": math.inf}, [("deviation", 1.0)])


# --- non-finite inputs -----------------------------------------------------------------

INPUTS = ("s", "lateral", "height", "com", "hip_angles", "hip_torques")


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
@pytest.mark.parametrize("which", range(len(INPUTS)))
def test_non_finite_input_names_the_quantity(which: int, bad: float) -> None:
    parts = [a.copy() for a in churning_legs([0.0, 0.1, 0.2, 0.3])]
    parts[which].reshape(-1)[-1] = bad  # last value: the accumulator sees it in step()
    ep: Episode = tuple(parts)  # type: ignore[assignment]
    for compute in (lambda: compute_metrics(*ep, total_mass=MASS), lambda: accumulate(ep)):
        with pytest.raises(NonFiniteMetricError, match=INPUTS[which]) as info:
            compute()
        assert info.value.quantity == INPUTS[which]
        assert isinstance(info.value, ValueError)


@pytest.mark.parametrize(("which", "row"), [(4, 2), (5, 1)])
def test_non_finite_value_inside_a_control_step_names_the_quantity(which: int, row: int) -> None:
    """A NaN in a middle physics substep (not the state after the step) is found too."""
    theta = np.outer(np.arange(7) * 0.5, np.ones(N_HIPS))  # T = 2 control steps of 3 substeps
    parts = list(episode([0.0, 0.1, 0.2], hip_angles=theta, hip_torques=np.ones((6, N_HIPS))))
    parts[which][row, 3] = math.nan
    ep: Episode = tuple(parts)  # type: ignore[assignment]
    for compute in (lambda: compute_metrics(*ep, total_mass=MASS), lambda: accumulate(ep)):
        with pytest.raises(NonFiniteMetricError) as info:
            compute()
        assert info.value.quantity == INPUTS[which]


@pytest.mark.parametrize("which", range(len(INPUTS) - 1))  # reset() takes no torques
def test_non_finite_initial_state(which: int) -> None:
    state: list[object] = [0.0, 0.0, 0.05, [0.0, 0.0, 0.05], [0.0] * N_HIPS]
    if which >= 3:
        state[which] = [*state[which][:-1], math.nan]  # type: ignore[index]
    else:
        state[which] = math.nan
    with pytest.raises(NonFiniteMetricError) as info:
        MetricAccumulator(MASS).reset(*state)  # type: ignore[arg-type]
    assert info.value.quantity == INPUTS[which]


def test_overflowing_finite_inputs_raise() -> None:
    ep = churning_legs([0.0, 0.1, 0.2])
    ep = (*ep[:5], np.full((2, N_HIPS), 1e308))
    with pytest.raises(NonFiniteMetricError, match="energy"):
        compute_metrics(*ep, total_mass=MASS)
    with pytest.raises(NonFiniteMetricError, match="energy"):
        accumulate(ep)


@pytest.mark.parametrize("mass", [math.nan, math.inf])
def test_non_finite_mass(mass: float) -> None:
    with pytest.raises(NonFiniteMetricError, match="total_mass"):
        MetricAccumulator(mass)
    with pytest.raises(NonFiniteMetricError, match="total_mass"):
        compute_metrics(*churning_legs([0.0, 0.1]), total_mass=mass)


# --- shapes and parameters -------------------------------------------------------------


@pytest.mark.parametrize(
    ("which", "shape", "match"),
    [
        (0, (5, 1), r"s must have shape \(T\+1,\)"),
        (0, (1,), "T >= 1"),
        (1, (4,), r"lateral must have shape \(5,\)"),
        (2, (6,), r"height must have shape \(5,\)"),
        (3, (5, 2), r"com must have shape \(5, 3\)"),
        (4, (5, 4), r"hip_angles must have shape \(n T \+ 1, 6\) for T = 4 .* got \(5, 4\)"),
        (4, (4, 6), r"hip_angles must have shape \(n T \+ 1, 6\) .* e\.g\. \(5, 6\)"),
        (4, (11, 6), r"hip_angles must have shape \(n T \+ 1, 6\)"),  # 10 rows: not 4 n
        (4, (13, 6), r"hip_torques must have shape \(12, 6\)"),  # 3 substeps: 12 torques
        (5, (5, 6), r"hip_torques must have shape \(4, 6\)"),
    ],
)
def test_shape_errors(which: int, shape: tuple[int, ...], match: str) -> None:
    parts: list[Arr] = list(churning_legs([0.0, 0.1, 0.2, 0.3, 0.4]))
    parts[which] = np.zeros(shape)
    s, y, z, com, theta, torque = parts
    with pytest.raises(ValueError, match=match):
        compute_metrics(s, y, z, com, theta, torque, total_mass=MASS)


@pytest.mark.parametrize(("mass", "d_min"), [(0.0, 0.01), (-1.0, 0.01), (1.0, 0.0), (1.0, -0.1)])
def test_bad_parameters(mass: float, d_min: float) -> None:
    with pytest.raises(ValueError, match="must be > 0"):
        MetricAccumulator(mass, d_min)
    with pytest.raises(ValueError, match="must be > 0"):
        compute_metrics(*churning_legs([0.0, 0.1]), total_mass=mass, d_min=d_min)


def test_accumulator_misuse() -> None:
    acc = MetricAccumulator(MASS)
    with pytest.raises(RuntimeError, match="before reset"):
        acc.step(0.0, 0.0, 0.0, [0.0] * 3, [0.0] * N_HIPS, [0.0] * N_HIPS)
    with pytest.raises(RuntimeError, match="before reset"):
        acc.result()
    with pytest.raises(ValueError, match="6 values"):
        acc.reset(0.0, 0.0, 0.0, [0.0] * 3, [0.0] * 5)
    acc.reset(0.0, 0.0, 0.0, [0.0] * 3, [0.0] * N_HIPS)
    with pytest.raises(ValueError, match="at least one control step"):
        acc.result()
    with pytest.raises(ValueError, match="6 hip_angles"):
        acc.step(0.0, 0.0, 0.0, [0.0] * 3, [0.0] * 5, [0.0] * N_HIPS)
    with pytest.raises(ValueError, match="one per physics substep"):  # 2 angle rows, 3 torque
        acc.step(0.0, 0.0, 0.0, [0.0] * 3, np.zeros((2, N_HIPS)), np.zeros((3, N_HIPS)))
    with pytest.raises(ValueError, match="one per physics substep"):
        acc.step(0.0, 0.0, 0.0, [0.0] * 3, [], [])
    assert acc.n_steps == 0  # a rejected step changes nothing
    with pytest.raises(ValueError, match="3 com"):
        acc.step(0.0, 0.0, 0.0, np.zeros(4), np.zeros(N_HIPS), np.zeros(N_HIPS))


# --- EpisodeMetrics --------------------------------------------------------------------


def test_episode_metrics_dict_equality_and_trajectory() -> None:
    ep = churning_legs([0.0, 0.1, 0.3], wobble=0.01)
    m = both(ep)
    assert list(m.as_dict()) == [
        "deviation",
        "cost_of_transport",
        "normalized_deviation",
        "cross_track_error",
        "progress",
        "distance",
        "energy",
        "speed",
        "electrical_energy",
        "electrical_cot",
        "electrical_per_metre",
    ]
    assert set(METRIC_NAMES) <= set(m.as_dict())
    assert all(isinstance(v, float) for v in m.as_dict().values())
    np.testing.assert_array_equal(m.trajectory, ep[3])
    assert not m.trajectory.flags.writeable
    assert m.trajectory is not ep[3]  # a copy: the caller's array stays writable
    other = EpisodeMetrics(**m.as_dict(), trajectory=np.zeros((7, 3)))
    assert other == m and hash(other) == hash(m)  # trajectory takes no part
    with pytest.raises(AttributeError):
        m.deviation = 0.0  # type: ignore[misc]
    with pytest.raises(ValueError, match="trajectory"):
        EpisodeMetrics(**m.as_dict(), trajectory=np.zeros(3))
