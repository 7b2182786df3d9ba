"""The mount's set-screw clamp and its loosening, in isolation (``full``, the default step,
the motor held by a stiff PD through its amplifier). References: statics (a steady load
below the limit is held), and the loosening law integrated independently of the plugin:
the preload p falls as exp(-theta / theta_s) with the mount's slip theta, and by
d ln p = -|d tau| / (4 N T_c) while the torque tau the mount's friction carries is above
the onset share of its limit (thesis sec. 4.2: the screws hold "only if the load is small
enough and the system does not oscillate").
"""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest
from physics_helpers import make_physics

CLAMP = {
    "mount_clamp_torque": 1.5,
    "mount_friction_coefficient": 0.0,
    "mesh_gap_drift_deg": 0.0,
    "gravity": 0.0,
}


def _held(physics, hold: float) -> None:
    error = physics.motor_angle() - hold
    volts = -(2000.0 * error + 40.0 * physics.motor_velocity()) / physics.params.torque_at_1v
    physics.set_voltage(min(1.0, max(-1.0, volts)))


def _shank_torque(physics, torque: float) -> None:
    """A torque on the shank about the knee axis (positive swings the foot forward)."""
    shank = mujoco.mj_name2id(physics.model.ptr, mujoco.mjtObj.mjOBJ_BODY, "shank")
    physics.data.xfrc_applied[shank, 4] = -torque  # the hinge axis is -y


def _inside_the_mount_gap(end: int = 0, **changes):
    """The other gaps closed at their lower (``end`` 0) or upper (1) ends, the mount in the
    middle of its gap."""
    physics = make_physics("full", **{**CLAMP, **changes})
    for name in set(physics.play_joints()) - {"mount_play"}:
        physics.set_play_angle(name, physics.gap_ends(name)[end])
    physics.set_play_angle("mount_play", 0.0)
    physics.set_motor_angle(-physics.total_play_angle())
    physics.forward()
    return physics


def _run(physics, seconds: float, torque=lambda t: 0.0, volts=None):
    """Steps with the motor held (or driven by ``volts(t)``) and ``torque(t)`` on the shank;
    the mount's angle and rate, the torque its friction carries and the preload at every
    step."""
    hold = physics.motor_angle()
    mount = physics.play_dof("mount_play")
    rows = []
    for _ in range(int(round(seconds / physics.params.timestep))):
        if volts is None:
            _held(physics, hold)
        else:
            physics.set_voltage(volts(physics.time()))
        _shank_torque(physics, torque(physics.time()))
        physics.step()
        rows.append(
            (
                physics.play_angle(),
                physics.data.qvel[mount],
                physics.clamp_carried_torque(),
                physics.clamp_preload(),
            )
        )
    return np.array(rows).T


def _integrated_loosening(rate, tau, preload, params) -> np.ndarray:
    """The law on the recorded rate and torque, step by step: ln p falls by
    |q'| h / theta_s and, when the larger |tau| of the step's two is above onset x limit
    (0.03 N m plus the clamp's share at the step's start), by |d tau| / (4 N T_c)."""
    limit = 0.03 + params.mount_clamp_torque * np.r_[1.0, preload[:-1]]
    change = np.abs(np.diff(tau, prepend=0.0))
    larger = np.maximum(np.abs(tau), np.abs(np.r_[0.0, tau[:-1]]))
    cyclic = np.where(larger > params.clamp_micro_slip_onset * limit, change, 0.0)
    loss = np.abs(rate) * params.timestep / params.clamp_slip_loosening_angle
    loss += cyclic / (4 * params.clamp_loosening_cycles * params.mount_clamp_torque)
    return np.exp(-np.cumsum(loss))


def test_the_clamp_holds_a_steady_load_below_its_limit_indefinitely():
    """1.2 N m on the shank against a limit of 0.03 + 1.5 N m: in 20 s the mount slips less
    than 0.002 deg, the clamp carries the push less gravity, and once the load has settled
    the preload all but stops falling (a steady load does not loosen it; gravity on, as
    runs use the model)."""
    physics = _inside_the_mount_gap(end=1, gravity=9.8)  # the push finds the gaps closed
    angle, _, carried, preload = _run(physics, 20.0, lambda t: 1.2)
    assert math.degrees(np.ptp(angle[int(len(angle) / 10) :])) < 0.002
    # The clamp carries the push less gravity at the shank's angle.
    params = physics.params
    weight = params.shank_mass * params.gravity * params.leg_length
    expected = 1.2 - weight * math.sin(physics.shank_tip_angle())
    assert abs(carried[-1]) == pytest.approx(expected, rel=0.02)
    assert abs(carried[-1]) > 1.0
    # The step of load, and the flex ringing after it, took 0.4 % (cyclic load above the
    # onset); the steady load since then takes under 1e-6 a second (measured 6e-7: the
    # friction constraint's residual creep and wobble), a life of more than 10 days.
    settled = int(2.0 / params.timestep)
    assert preload[settled] > 0.99
    assert (preload[settled] - preload[-1]) / 18.0 < 1e-6
    assert np.all(np.diff(preload) <= 0)


def test_slip_takes_the_preload_at_the_documented_rate():
    """3 N m on the shank, beyond the limit: the mount slides; the preload follows
    exp(-theta / theta_s) of the angle slid (theta_s = 0.5 rad) within 1 % while the cyclic
    term is off (N = 1e9)."""
    physics = _inside_the_mount_gap(clamp_loosening_cycles=1e9)
    angle, _, _, preload = _run(physics, 0.25, lambda t: 3.0)
    slid = np.abs(angle - angle[0])
    assert slid[-1] > 0.1  # it did slide (and stayed inside the gap)
    assert physics.contact_side("mount_play") == 0
    expected = np.exp(-slid / physics.params.clamp_slip_loosening_angle)
    np.testing.assert_allclose(preload, expected, rtol=0.01)


def test_an_oscillating_load_takes_the_preload_at_the_documented_rate():
    """1.2 N m at 2 Hz on the shank for 10 s (gravity off, the mount's the only play), below
    the limit (the mount stays put) but above half of it: the preload falls by the law
    integrated from the recorded torque (within 1e-9), by
    1 - exp(-4 (A - onset x limit) / (4 N T_c)) in the first cycle (within 5 %), and never
    rises."""
    # No gearhead or mesh play: their gaps' impacts under the reversing load would put
    # spikes of their own through the clamp (the next test's).
    physics = _inside_the_mount_gap(gearhead_gap_deg=0.0, mesh_gap_deg=0.0, mesh_gap_drift_deg=0.0)
    params = physics.params
    angle, rate, carried, preload = _run(
        physics, 10.0, lambda t: 1.2 * math.sin(2 * math.pi * 2 * t)
    )
    assert math.degrees(np.ptp(angle)) < 0.01  # held: no gross slip
    np.testing.assert_allclose(
        preload, _integrated_loosening(rate, carried, preload, params), rtol=1e-9
    )
    excess = 4 * (1.2 - params.clamp_micro_slip_onset * 1.53)
    first = math.exp(-excess / (4 * params.clamp_loosening_cycles * params.mount_clamp_torque))
    assert preload[int(0.5 / params.timestep)] == pytest.approx(first, rel=0.05)
    assert 0.9 < preload[-1] < 0.999
    assert np.all(np.diff(preload) <= 0)


def test_a_train_of_impacts_takes_the_preload():
    """The motor driven by a 0.1 V square wave at 4 Hz, gravity on: it crosses the
    gearhead's gap and strikes its ends, each impact putting a torque spike through the
    mount's friction (some past its limit: the mount slips 0.4 deg in all). The preload
    falls by the law integrated from the recorded rate and torque (within 1e-9) and never
    rises."""
    physics = _inside_the_mount_gap(gravity=9.8)
    params = physics.params
    _, rate, carried, preload = _run(
        physics, 5.0, volts=lambda t: 0.1 if math.sin(2 * math.pi * 4 * t) >= 0 else -0.1
    )
    np.testing.assert_allclose(
        preload, _integrated_loosening(rate, carried, preload, params), rtol=1e-9
    )
    assert preload[-1] < 0.97  # the impacts loosened it
    assert np.all(np.diff(preload) <= 0)
