"""``PIDLaw`` against a sequence computed by hand from its equations (backward Euler for
the integrator and the derivative filter, back-calculation while saturated)."""

from __future__ import annotations

import pytest

from controllers.pid import PIDLaw


def test_three_steps_computed_by_hand():
    # kp 2, ki 1, kd 0.5, h 0.1 s, tau 0.1 s (alpha = h / (tau + h) = 0.5), limit 1.5,
    # T_t 0.5 s; the reference 1, the measurement 0, 0.2, 0.5.
    law = PIDLaw(2.0, 1.0, 0.5, 0.1, derivative_tau=0.1, output_limit=1.5, tracking_time=0.5)
    # 1: e = 1, D = 0, u* = 2 -> 1.5 (saturated); I += 0.1 (1 + (1.5 - 2) / 0.5) = 0.
    assert law(1.0, 0.0) == pytest.approx(1.5)
    assert law.integral == pytest.approx(0.0)
    # 2: e = 0.8, raw rate 2, D = 0.5 (2 - 0) = 1, u = 1.6 + 0 - 0.5 = 1.1; I += 0.08.
    assert law(1.0, 0.2) == pytest.approx(1.1)
    assert law.integral == pytest.approx(0.08)
    # 3: e = 0.5, raw rate 3, D = 1 + 0.5 (3 - 1) = 2, u = 1 + 0.08 - 1 = 0.08; I += 0.05.
    assert law(1.0, 0.5) == pytest.approx(0.08)
    assert law.integral == pytest.approx(0.13)


def test_the_default_tracking_time_is_the_geometric_mean_of_ti_and_td():
    # Ti = kp / ki = 3.5 s, Td = kd / kp = 1/7 s: T_t = sqrt(0.5) s (Astrom & Hagglund).
    assert PIDLaw(35.0, 10.0, 5.0, 0.001).tracking_time == pytest.approx(0.5**0.5)
    # No derivative: T_t = Ti; no integral: one second, never below one sample.
    assert PIDLaw(35.0, 10.0, 0.0, 0.001).tracking_time == pytest.approx(3.5)
    assert PIDLaw(35.0, 0.0, 5.0, 0.001).tracking_time == pytest.approx(1.0)
