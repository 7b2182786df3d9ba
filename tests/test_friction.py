"""Dry friction as runs use it (default step, gravity where it matters): it sticks below
its limit with no creep, slides with Coulomb's law above it, and the mount's limit grows
with the torque the gear mesh carries (thesis sec. 4.4.2). References: statics, and the
analytic acceleration of the sliding parts from the model's own mass matrix.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest
from physics_helpers import ZERO_PLAY, make_physics

SETTLE = 1.0
WATCH = 5.0


def _hold_motor(physics, target: float) -> None:
    """A stiff PD on the motor through its amplifier (volts, clipped to +-1 V), every step."""
    error = physics.motor_angle() - target
    volts = -(2000.0 * error + 40.0 * physics.motor_velocity()) / physics.params.torque_at_1v
    physics.set_voltage(min(1.0, max(-1.0, volts)))


def _run(physics, seconds: float, hold: float | None = None) -> None:
    for _ in range(int(round(seconds / physics.params.timestep))):
        if hold is not None:
            _hold_motor(physics, hold)
        physics.step()


def _shank_torque(physics, torque: float) -> None:
    """A torque on the shank about the knee axis (positive swings the foot forward)."""
    shank = mujoco.mj_name2id(physics.model.ptr, mujoco.mjtObj.mjOBJ_BODY, "shank")
    physics.data.xfrc_applied[shank, 4] = -torque  # the hinge axis is -y


@pytest.mark.parametrize("angle_deg", [3.0, 5.0, 6.0])
def test_mount_friction_holds_the_shank_without_creep(angle_deg):
    """Knee 3/5/6 deg off hanging (gravity 0.43/0.72/0.87 N m), mount friction 1 N m, motor
    held: once settled the mount slips less than 0.002 deg/s."""
    physics = make_physics(
        "full",
        mount_friction=1.0,
        mount_friction_coefficient=0.0,
        mount_clamp_torque=0.0,
        mesh_gap_drift_deg=0.0,
    )
    for name in ("gearhead_play", "mesh_play"):
        physics.set_play_angle(name, physics.gap_ends(name)[0])
    physics.set_play_angle("mount_play", math.radians(angle_deg))
    physics.set_motor_angle(0.0)
    physics.forward()
    placed = physics.play_angle()
    _run(physics, SETTLE, hold=0.0)
    start, t0 = physics.play_angle(), physics.time()
    _run(physics, WATCH, hold=0.0)
    slip = math.degrees(abs(physics.play_angle() - start)) / (physics.time() - t0)
    assert slip < 0.002
    assert abs(physics.play_angle() - placed) < math.radians(0.05)  # it held where it was put


def test_gearhead_friction_holds_the_unpowered_leg_without_creep():
    """No play, motor unpowered, knee 1 deg off hanging: gravity 0.14 N m < the gearhead's
    0.2 N m; the leg stays (slip < 0.002 deg/s). From 2 deg (0.29 N m) it slides back
    to where gravity falls below the limit, asin(0.2 / m g l) = 1.38 deg, and stops."""
    physics = make_physics("full", **ZERO_PLAY)
    physics.set_motor_angle(math.radians(1.0))
    physics.forward()
    _run(physics, SETTLE)
    start, t0 = physics.knee_angle(), physics.time()
    _run(physics, WATCH)
    assert math.degrees(abs(physics.knee_angle() - start)) / (physics.time() - t0) < 0.002
    falling = make_physics("full", **ZERO_PLAY)
    falling.set_motor_angle(math.radians(2.0))
    falling.forward()
    _run(falling, SETTLE)
    assert 1.0 < math.degrees(falling.knee_angle()) < 1.39


def _sliding_acceleration(
    constant: float, coefficient: float, torque: float
) -> tuple[float, float]:
    """Measured and analytic acceleration of the mount sliding under a shank torque.

    Gravity off, motor held, the mesh pressed shut by the torque. With I_L the inertia
    below the mount and I_m below the mesh (the model's mass matrix), the mesh carries
    tau - I_m a and the mount's limit is F = c0 + c1 (tau - I_m a), so
    a = (tau (1 - c1) - c0) / (I_L - c1 I_m).
    """
    physics = make_physics(
        "full",
        gravity=0.0,
        mount_friction=constant,
        mount_friction_coefficient=coefficient,
        mount_clamp_torque=0.0,
        mesh_gap_drift_deg=0.0,
        shank_damping=50.0,  # the flex critically damped: its ringing would blur the fit
    )
    for name in ("gearhead_play", "mesh_play"):
        physics.set_play_angle(name, physics.gap_ends(name)[0])
    physics.set_play_angle("mount_play", 0.9 * physics.gap_ends()[1])
    physics.set_motor_angle(-physics.total_play_angle())
    physics.forward()
    mass = np.zeros((physics.model.nv,) * 2)
    mujoco.mj_fullM(physics.model.ptr, physics.data.ptr, mass)
    below_mount = mass[physics.play_dof("mount_play")][physics.play_dof("mount_play")]
    below_mesh = mass[physics.play_dof("mesh_play")][physics.play_dof("mesh_play")]
    expected = (torque * (1 - coefficient) - constant) / (below_mount - coefficient * below_mesh)
    _shank_torque(physics, -torque)
    hold = physics.motor_angle()
    times, angles = [], []
    for _ in range(int(round(0.3 / physics.params.timestep))):
        _hold_motor(physics, hold)
        physics.step()
        times.append(physics.time())
        angles.append(physics.play_angle())
    times, angles = np.array(times), np.array(angles)
    window = times > 0.1
    measured = -2.0 * np.polyfit(times[window], angles[window], 2)[0]
    assert physics.contact_side("mount_play") == 0  # still sliding inside the gap
    return measured, expected


@pytest.mark.parametrize(("constant", "coefficient"), [(0.5, 0.0), (0.03, 0.12), (0.3, 0.5)])
def test_sliding_mount_follows_coulomb(constant, coefficient):
    """Above its limit the mount slides at the analytic Coulomb acceleration within 2 %."""
    measured, expected = _sliding_acceleration(constant, coefficient, torque=2.0)
    assert expected > 0.5
    assert measured == pytest.approx(expected, rel=0.02)


def test_mount_friction_limit_follows_the_mesh_load():
    """The mount's limit is c0 + c1 |tau_mesh| at every step, so the shank torque it can
    carry alone is c0 / (1 - c1): 0.05 N m sticks with c1 = 0.5 (limit 0.06 N m) and
    slides with c1 = 0 (limit 0.03 N m)."""
    results = {}
    for coefficient in (0.5, 0.0):
        physics = make_physics(
            "full",
            gravity=0.0,
            mount_friction=0.03,
            mount_friction_coefficient=coefficient,
            mount_clamp_torque=0.0,
            mesh_gap_drift_deg=0.0,
        )
        for name in ("gearhead_play", "mesh_play"):
            physics.set_play_angle(name, physics.gap_ends(name)[0])
        physics.set_play_angle("mount_play", 0.0)
        physics.set_motor_angle(-physics.total_play_angle())
        physics.forward()
        _shank_torque(physics, -0.05)
        hold = physics.motor_angle()
        _run(physics, SETTLE, hold=hold)
        limit = physics.mount_friction_limit()
        assert limit == pytest.approx(0.03 + coefficient * abs(physics.mesh_torque()), rel=1e-9)
        # Stuck, the mesh carries the whole 0.05 N m; sliding, only what the friction passes.
        carried = 0.05 if coefficient else 0.03
        assert abs(physics.mesh_torque()) == pytest.approx(carried, rel=0.05)
        start = physics.play_angle()
        _run(physics, 1.0, hold=hold)
        results[coefficient] = math.degrees(abs(physics.play_angle() - start))
    assert results[0.5] < 0.002
    assert results[0.0] > 1.0
