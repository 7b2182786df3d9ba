"""Tao & Kokotovic's backlash inverse, fixed and adaptive: exact inversion, adaptation, branches."""

from __future__ import annotations

import math

import numpy as np
import pytest
from controller_helpers import observation

import controllers
from controllers.inverse import LEFT, RIGHT, AdaptiveBacklashInverse, BacklashInverse
from knee_testbed.backlash import play_step

pytestmark = pytest.mark.slow  # see pyproject.toml's markers

H = 1e-3


def _desired_output(n: int, seed: int) -> np.ndarray:
    """A smooth u_d with many reversals of assorted size."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) * H
    u = np.zeros(n)
    for _ in range(4):
        u += rng.uniform(0.02, 0.3) * np.sin(
            2 * math.pi * rng.uniform(0.2, 3.0) * t + rng.uniform(0, 6)
        )
    return u


def _invert(law: BacklashInverse, u_d: np.ndarray, slope: float, c_r: float, c_l: float):
    """Feeds u_d through the law's inverse and then the play operator; returns the play's output."""
    out = np.empty_like(u_d)
    u = u_d[0]
    for k, target in enumerate(u_d):
        rate = (target - u_d[k - 1]) / H if k else (u_d[1] - u_d[0]) / H
        law.update_branch(target, rate, 0.0)
        u = play_step(law.inverse(target), u, c_r, c_l, slope)
        out[k] = u
    return out


@pytest.mark.parametrize(("slope", "c_r", "c_l"), [(1.0, 0.2273, -0.2273), (1.3, 0.1, -0.35)])
def test_inverse_inverts_the_play_operator_exactly(slope, c_r, c_l):
    law = controllers.make("inverse", switch_threshold=0.0)
    law.theta = np.array([slope, slope * c_r, slope * c_l])
    u_d = _desired_output(5000, seed=int(slope * 10))
    assert np.count_nonzero(np.diff(np.sign(np.diff(u_d)))) > 10  # many reversals
    np.testing.assert_allclose(_invert(law, u_d, slope, c_r, c_l), u_d, rtol=0, atol=1e-12)


def test_switching_threshold_bounds_the_inversion_error():
    threshold = 0.01
    law = controllers.make("inverse", switch_threshold=threshold)
    c = law.nominal_half_gap
    u_d = _desired_output(5000, seed=3)
    u_d += 0.004 * np.sin(2 * math.pi * 40 * np.arange(len(u_d)) * H)  # jitter below threshold
    error = _invert(law, u_d, 1.0, c, -c) - u_d
    assert np.abs(error).max() <= threshold + 1e-12
    assert np.abs(error).max() > 0.5 * threshold  # the threshold is what it costs


def test_a_wrong_gap_estimate_costs_the_gap_error_at_reversals():
    law = controllers.make("inverse", switch_threshold=0.0, gap_scale=0.9)
    c = law.nominal_half_gap
    error = _invert(law, _desired_output(5000, seed=4), 1.0, c, -c) - _desired_output(5000, seed=4)
    assert np.abs(error).max() == pytest.approx(0.1 * c, rel=1e-6)


def _static_model_run(law: BacklashInverse, c_r: float, c_l: float, slope: float, seconds: float):
    """The law on its model: the motor is an ideal servo (it sits at v), the knee is B(v)."""
    knee, knee_rate, v = 0.0, 0.0, 0.0
    errors = []
    law.reset()
    for k in range(int(seconds / H)):
        t = k * H
        ref = 0.3 * math.sin(2 * math.pi * t / 4) + 0.1 * math.sin(2 * math.pi * t / 1.3)
        ref_rate = 0.3 * 2 * math.pi / 4 * math.cos(
            2 * math.pi * t / 4
        ) + 0.1 * 2 * math.pi / 1.3 * math.cos(2 * math.pi * t / 1.3)
        law.control(observation(knee, knee_rate, ref, ref_rate, 0.0, motor=v))
        v = law.last["v"]
        new_knee = play_step(v, knee, c_r, c_l, slope)
        knee_rate, knee = (new_knee - knee) / H, new_knee
        errors.append(abs(knee - ref))
    return np.asarray(errors)


def test_adaptive_inverse_learns_the_gap_on_its_model():
    law = controllers.make("inverse_adaptive", gap_scale=0.7)
    c = law.nominal_half_gap
    errors = _static_model_run(law, c, -c, 1.0, 40.0)
    first, last = errors[:4000], errors[-4000:]
    assert first.max() > 0.1 * c  # the underestimated gap shows at the first reversals
    assert last.max() < 0.1 * first.max()
    assert law.theta[1] / law.theta[0] == pytest.approx(c, rel=0.03)
    assert law.theta[2] / law.theta[0] == pytest.approx(-c, rel=0.03)
    # The fixed inverse with the same wrong estimate keeps its error.
    fixed = controllers.make("inverse", gap_scale=0.7)
    assert _static_model_run(fixed, c, -c, 1.0, 8.0)[-4000:].max() > 0.25 * c


def test_adaptive_estimates_stay_in_the_projection_box():
    law = controllers.make("inverse_adaptive", gamma_c=1e3, gamma_m=1e3, eps=0.0)
    rng = np.random.default_rng(7)
    for _ in range(3000):
        law.control(observation(*rng.normal(scale=[1.0, 5.0, 1.0, 5.0, 5.0]), motor=rng.normal()))
        assert np.all(law.theta >= law.theta_low) and np.all(law.theta <= law.theta_high)
        assert law.theta[0] >= law.m_min > 0 and law.theta[1] >= 0.0 >= law.theta[2]


def test_fixed_inverse_does_not_adapt():
    law = controllers.make("inverse")
    theta = law.theta.copy()
    for k in range(100):
        law.control(observation(0.1, 0.0, 0.3 * math.sin(k * 0.1), 0.2, 0.0))
    assert np.array_equal(law.theta, theta)


def test_branch_rules_classical_and_by_load():
    """Shank above hanging, reference descending: motion says LEFT, the gravity load says RIGHT."""
    obs = observation(0.4, -0.05, 0.4, -0.05, 0.0, motor=0.6)
    classical = controllers.make("inverse", switch_threshold=0.0)
    classical.branch, classical.extremum = LEFT, 0.41
    classical.control(obs)
    assert classical.last["branch"] == LEFT
    by_load = controllers.make("inverse", branch_by_load=1.0)
    by_load.control(obs)
    assert by_load.last["branch"] == RIGHT
    assert by_load.last["v"] == pytest.approx(0.4 + by_load.nominal_half_gap)


def test_registered_variants():
    assert controllers.REGISTRY["inverse"] is BacklashInverse
    assert controllers.REGISTRY["inverse_adaptive"] is AdaptiveBacklashInverse
    assert controllers.make("inverse").adaptive == 0.0
    assert controllers.make("inverse_adaptive").adaptive == 1.0
    assert controllers.make("inverse_adaptive", adaptive=0).adaptive == 0.0


@pytest.mark.parametrize(
    ("gains", "named"),
    [
        ({"adaptive": 0.5}, "adaptive"),
        ({"gap_scale": math.nan}, "gap_scale"),
        ({"kp_motor": -1.0}, "kp_motor"),
        ({"m": 2.0}, "m"),
        ({"m_min": 2.0}, "m_min"),
        ({"switch_threshold": -0.1}, "switch_threshold"),
        ({"gamma": 1.0}, "gamma"),
    ],
)
def test_bad_gains_name_themselves(gains, named):
    with pytest.raises(ValueError, match=named):
        controllers.make("inverse", **gains)
