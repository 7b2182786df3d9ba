"""The knee's dm_control Physics: short named accessors over cached views."""

from __future__ import annotations

import logging

import mujoco
import numpy as np
from dm_control import mujoco as dm_mujoco
from dm_control.mujoco.wrapper import MjModel
from dm_control.rl import control

from knee_testbed.errors import ModelFileError
from knee_testbed.model import CHAIN_JOINTS, PLAY_JOINTS, build_model
from knee_testbed.params import Fidelity, KneeParams, fidelity_features

DRIVE_TRAIN = "drive_train"
"""Name of the drive-train plugin's instance and of its sensor in the MJCF."""


class KneePhysics(dm_mujoco.Physics):
    """Physics of the NUSBIP-I knee with accessors in radians and seconds.

    The model is the whole plant: its gap ends, the mount's load-dependent friction and
    the mesh gap's drift are the ``knee_testbed.drive_train`` engine plugin's, computed
    inside ``mj_step``, so ``step`` is one ``mujoco.mj_step`` call and anything else that
    steps the model (``mujoco.rollout``, ``mujoco.batch.Batch``, the viewer) steps the
    same knee. Names are resolved once per model (``_cache_views``) and the accessors read
    the raw ``mujoco.MjData`` arrays directly: the control loop's hot path does no name
    lookups and goes through no wrapper properties.
    """

    params: KneeParams
    fidelity: str
    features: Fidelity

    @classmethod
    def from_params(
        cls, params: KneeParams | None = None, fidelity: str | Fidelity = "full"
    ) -> KneePhysics:
        """The physics of ``build_model(params, fidelity)``.

        Parameters
        ----------
        params : KneeParams, optional
            The plant's parameters (default: nominal).
        fidelity : str or Fidelity
            A fidelity level's name (``ideal``, ``sandwiched``, ``full``: the default) or
            the level itself.

        Returns
        -------
        KneePhysics
            At the model's initial state.

        Raises
        ------
        InvalidInputError
            If the fidelity is unknown or the parameters do not build a stable model.
        """
        params = params or KneeParams()
        features = fidelity_features(fidelity)
        physics = cls.from_model(MjModel(build_model(params, features)))
        physics.params = params
        physics.features = features
        physics.fidelity = features.name
        # One mj_step per physics step, as the tasks' environments step it (dm_control's
        # legacy split, mj_step2 then mj_step1, is the default of a bare Physics).
        physics.legacy_step = False
        physics.forward()  # the drive-train sensor's readings (gap ends) from the start
        return physics

    def _reload_from_data(self, data) -> None:
        super()._reload_from_data(data)
        self._cache_views()

    def copy(self, share_model: bool = False) -> KneePhysics:
        """A copy (dm_control's copy knows nothing of the params); the plant is in the model."""
        new = super().copy(share_model=share_model)
        new.params, new.features, new.fidelity = self.params, self.features, self.fidelity
        return new

    def _cache_views(self) -> None:
        model = self.model.ptr
        joint = mujoco.mjtObj.mjOBJ_JOINT
        ids = {name: mujoco.mj_name2id(model, joint, name) for name in CHAIN_JOINTS}
        ids = {name: joint_id for name, joint_id in ids.items() if joint_id >= 0}
        self._raw_model, self._raw_data = model, self.data.ptr
        self._qpos, self._qvel = self._raw_data.qpos, self._raw_data.qvel
        self._jnt_range = model.jnt_range
        self._motor_q = int(model.jnt_qposadr[ids["motor"]])
        self._motor_v = int(model.jnt_dofadr[ids["motor"]])
        self._play_ids = {name: ids[name] for name in PLAY_JOINTS if name in ids}
        self._play_q = {name: int(model.jnt_qposadr[i]) for name, i in self._play_ids.items()}
        mount = self._play_ids.get("mount_play")
        self._play_v_mount = -1 if mount is None else int(model.jnt_dofadr[mount])
        self._flex_q = int(model.jnt_qposadr[ids["shank_flex"]]) if "shank_flex" in ids else -1
        # The chain's hinges are the model's only joints, in order, the flex last: the knee
        # joint's angle is the sum of qpos before the flex, the shank tip's the sum of all
        # (checked here, so a model change cannot silently break it).
        adrs = [int(model.jnt_qposadr[ids[name]]) for name in CHAIN_JOINTS if name in ids]
        if adrs != list(range(model.nq)) or model.nq != model.nv:
            raise ModelFileError("the knee chain must be the model's only (hinge) joints")
        self._knee_count = model.nq - (1 if self._flex_q >= 0 else 0)
        self._actuator = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, "knee_motor")
        self._ctrl = self._raw_data.ctrl
        # The drive-train plugin's sensor: per play hinge (the builder lists them in
        # PLAY_JOINTS order) its gap-end torque and the two ends in force, then the
        # mount's friction limit.
        sensor = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SENSOR, DRIVE_TRAIN)
        adr = int(model.sensor_adr[sensor])
        self._drive_train = self._raw_data.sensordata[adr : adr + int(model.sensor_dim[sensor])]
        self._drive_train_index = {name: 3 * i for i, name in enumerate(self._play_ids)}
        # Its state: the drift's terms, then the clamp's preload and the torque it carried
        # (when the model has a clamp: the sensor then reports the preload last).
        plugin = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_PLUGIN, DRIVE_TRAIN)
        state = int(model.plugin_stateadr[plugin])
        clamp = int(model.sensor_dim[sensor]) - 3 * len(self._play_ids) - 1
        drift = int(model.plugin_statenum[plugin]) - 2 * clamp
        plugin_state = self._raw_data.plugin_state
        self._drift_state = plugin_state[state : state + drift]
        self._clamp_state = plugin_state[state + drift : state + drift + 2 * clamp]

    def step(self, nstep: int = 1) -> None:
        """Advances ``nstep`` physics steps; a new MuJoCo warning raises ``PhysicsError``.

        Same contract as ``dm_control.mujoco.Physics.step`` (whose legacy mode this
        keeps), with the warning check done on the counters' raw bytes: the generic
        context manager costs more than the 4 physics steps of a control period.
        """
        if self.legacy_step:
            super().step(nstep)
            return
        before = self._warnings.tobytes()
        mujoco.mj_step(self._raw_model, self._raw_data, nstep)
        if self._warnings.tobytes() != before:
            self._raise_new_warnings(np.frombuffer(before, dtype=self._warnings.dtype))

    def _raise_new_warnings(self, before: np.ndarray) -> None:
        new = self._warnings > before
        names = ", ".join(np.compress(new, list(mujoco.mjtWarning.__members__)))
        message = f"Physics state is invalid. Warning(s) raised: {names}"
        if self._warnings_cause_exception:
            raise control.PhysicsError(message)
        logging.warning(message)

    # State accessors.
    def time(self) -> float:
        return self._raw_data.time

    def motor_angle(self) -> float:
        """Gearhead output angle (before the play), rad."""
        return float(self._qpos[self._motor_q])

    def motor_velocity(self) -> float:
        return float(self._qvel[self._motor_v])

    def knee_angle(self) -> float:
        """The knee joint's angle from hanging straight down, rad: where its encoder sits
        (thesis sec. 4.2, Fig. 4.3), the sum of the hinge angles up to the knee gear."""
        # A Python sum of a list: numpy's reduction costs 6 times as much on 5 values.
        return sum(self._qpos.tolist()[: self._knee_count])

    def knee_velocity(self) -> float:
        return sum(self._qvel.tolist()[: self._knee_count])

    def shank_tip_angle(self) -> float:
        """The shank tip's angle, rad: the knee joint's plus the shank's flex."""
        return sum(self._qpos.tolist())

    def readings(self) -> tuple[float, ...]:
        """The state a run records, read at once: knee angle, motor angle, mount play angle,
        knee velocity, motor velocity, mount play velocity (rad, rad/s), the mount's contact
        side (-1, 0, +1; ``contact_side``), the lower and upper end of the whole dead zone
        in force (sums of the play hinges' ends, rad), the shank tip's angle (rad) and the
        mount clamp's preload (0 to 1)."""
        qpos, qvel = self._qpos.tolist(), self._qvel.tolist()
        joints = self._knee_count
        sensor = self._drive_train.tolist()
        mount = self._drive_train_index.get("mount_play")
        low = sum(sensor[i + 1] for i in self._drive_train_index.values())
        high = sum(sensor[i + 2] for i in self._drive_train_index.values())
        if mount is None:
            play, rate, side = 0.0, 0.0, 1
        else:
            play, rate = qpos[self._play_q["mount_play"]], qvel[self._play_v_mount]
            side = -1 if play <= sensor[mount + 1] else 1 if play >= sensor[mount + 2] else 0
        return (
            sum(qpos[:joints]),
            qpos[self._motor_q],
            play,
            sum(qvel[:joints]),
            qvel[self._motor_v],
            rate,
            side,
            low,
            high,
            sum(qpos),
            self._clamp_state[0] if len(self._clamp_state) else 1.0,
        )

    def play_angle(self, name: str = "mount_play") -> float:
        """Angle of a play hinge inside its gap, rad (the mount's by default; 0 without that play)."""
        adr = self._play_q.get(name)
        return 0.0 if adr is None else float(self._qpos[adr])

    def total_play_angle(self) -> float:
        """Sum of all play hinges' angles: the knee joint's angle minus the motor's."""
        return float(sum(self._qpos[adr] for adr in self._play_q.values()))

    def set_play_angle(self, name: str, angle: float) -> None:
        """Places a play hinge inside its gap (call ``forward()`` afterwards)."""
        self._qpos[self._play_q[name]] = angle

    def set_motor_angle(self, angle: float) -> None:
        self._qpos[self._motor_q] = angle

    def play_dof(self, name: str) -> int:
        return int(self._raw_model.jnt_dofadr[self._play_ids[name]])

    def motor_dof(self) -> int:
        return self._motor_v

    def play_joints(self) -> tuple[str, ...]:
        return tuple(self._play_q)

    def gap_ends(self, name: str = "mount_play") -> np.ndarray:
        """Lower and upper end of a play hinge's gap in force, rad ((0, 0) without that play).

        The drive-train plugin's reading at the last physics step (the mesh gap drifts on
        ``full``); the model's joint range is the nominal gap.
        """
        index = self._drive_train_index.get(name)
        if index is None:
            return np.zeros(2)
        return self._drive_train[index + 1 : index + 3].copy()

    def nominal_gap_ends(self, name: str = "mount_play") -> np.ndarray:
        """Lower and upper end of a play hinge's gap as built (its joint range), rad."""
        if name not in self._play_ids:
            return np.zeros(2)
        return self._jnt_range[self._play_ids[name]].copy()

    def has_gap_drift(self) -> bool:
        """Whether the mesh gap drifts (the plugin has drift terms)."""
        return len(self._drift_state) > 0

    def drift_terms(self) -> np.ndarray:
        """The mesh gap's drift terms: amplitudes (rad), periods (s), phases (rad), as rows."""
        return self._drift_state.reshape(3, -1).copy()

    def set_drift_terms(self, amplitudes, periods, phases) -> None:
        """Sets the mesh gap's drift w(t) = sum a_i sin(2 pi t / T_i + phi_i) (plugin state)."""
        self._drift_state[:] = np.concatenate([amplitudes, periods, phases])

    def mesh_torque(self) -> float:
        """Torque carried through the gear mesh's gap end at the last step, N m (0 inside the gap)."""
        return self.gap_end_torque("mesh_play")

    def gap_end_torque(self, name: str = "mount_play") -> float:
        """Last step's ElastoBacklash torque at a play hinge's gap end, N m (0 if rigid or absent)."""
        index = self._drive_train_index.get(name)
        return 0.0 if index is None else float(self._drive_train[index])

    def mount_friction_limit(self) -> float:
        """The mount's dry-friction limit at the last step, N m (its constant part, the
        share of the mesh load and the clamp's; 0 without dry friction)."""
        return float(self._drive_train[3 * len(self._play_ids)])

    def has_clamp(self) -> bool:
        """Whether the mount has the set-screw clamp (``full``: the plugin's state holds it)."""
        return len(self._clamp_state) > 0

    def clamp_preload(self) -> float:
        """The mount clamp's preload left, 0 to 1 of the fitted clamp (1 without a clamp)."""
        return float(self._clamp_state[0]) if len(self._clamp_state) else 1.0

    def clamp_carried_torque(self) -> float:
        """The torque the mount's dry friction carried at the last step, N m (the clamp's
        state: its loosening counts its changes; 0 without a clamp)."""
        return float(self._clamp_state[1]) if len(self._clamp_state) else 0.0

    def set_clamp_preload(self, preload: float) -> None:
        """Sets the clamp's preload (plugin state; a reset fits it again: 1)."""
        self._clamp_state[0] = preload

    def contact_side(self, name: str = "mount_play") -> int:
        """-1 at the gap's lower end, +1 at its upper end, 0 inside the gap (+1 without play)."""
        index = self._drive_train_index.get(name)
        if index is None:
            return 1
        low, high = self._drive_train[index + 1 : index + 3]
        angle = self._qpos[self._play_q[name]]
        if angle <= low:
            return -1
        if angle >= high:
            return 1
        return 0

    def shank_flex_angle(self) -> float:
        return 0.0 if self._flex_q < 0 else float(self._qpos[self._flex_q])

    def motor_actuator(self) -> int:
        """Index of the knee motor's actuator (the others are the plugin's gap-end dampers)."""
        return self._actuator

    def voltage(self) -> float:
        return float(self._ctrl[self._actuator])

    def set_voltage(self, volts: float) -> None:
        self._ctrl[self._actuator] = volts

    def motor_torque(self) -> float:
        """Torque the actuator applies at the gearhead output, N m."""
        return float(self._raw_data.actuator_force[self._actuator])

    # Energy and mass properties.
    def mechanical_energy(self) -> float:
        """Kinetic + gravitational + spring energy, J, with the gap ends' elastic energy.

        MuJoCo's ``data.energy`` (needs mjENBL_ENERGY) counts joint springs but not the
        soft joint limits; a gap end penetrated by x stores (1/2) K x^2.
        """
        elastic = 0.0
        if self.features.elastic_gap_ends:
            for name, adr in self._play_q.items():
                low, high = self.gap_ends(name)
                angle = self._qpos[adr]
                penetration = max(low - angle, angle - high, 0.0)
                elastic += 0.5 * self.params.contact_stiffness * penetration**2
        return float(self._raw_data.energy[0] + self._raw_data.energy[1] + elastic)

    def leg_inertia_about_knee(self) -> float:
        """Inertia about the knee axis of every body the motor hinge turns, kg m^2 (no armature)."""
        model = self._raw_model
        data = mujoco.MjData(model)
        mujoco.mj_forward(model, data)
        motor = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, "motor")
        axis_point, axis = data.xanchor[motor], data.xaxis[motor]
        rotor = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "rotor")
        total = 0.0
        for body in range(rotor, model.nbody):
            com = data.xipos[body] - axis_point
            off_axis = com - np.dot(com, axis) * axis
            rot = data.ximat[body].reshape(3, 3)
            inertia_world = rot @ np.diag(model.body_inertia[body]) @ rot.T
            total += float(axis @ inertia_world @ axis) + model.body_mass[body] * float(
                off_axis @ off_axis
            )
        return total
