"""The knee's dm_control Physics: short named accessors over cached views."""

from __future__ import annotations

import logging

import mujoco
import numpy as np
from dm_control import mujoco as dm_mujoco
from dm_control.mujoco.wrapper import MjModel
from dm_control.rl import control

from knee_testbed.errors import ModelFileError
from knee_testbed.plant.chain import CHAIN_JOINTS, PLAY_JOINTS
from knee_testbed.plant.drive_train_views import DriveTrainViews
from knee_testbed.plant.model import build_model
from knee_testbed.plant.params import Fidelity, KneeParams, fidelity_features
from knee_testbed.plant.readings import ReadingsLayout, chain_sum, readings_columns


class KneePhysics(DriveTrainViews, dm_mujoco.Physics):
    """Physics of the NUSBIP-I knee with accessors in radians and seconds.

    The model is the whole plant: its gap ends, the mount's load-dependent friction and
    the mesh gap's drift are the ``knee_testbed.drive_train`` engine plugin's, computed
    inside ``mj_step``, so ``step`` is one ``mujoco.mj_step`` call and anything else that
    steps the model (``mujoco.rollout``, ``mujoco.batch.Batch``, the viewer) steps the
    same knee. Names are resolved once per model (``_cache_views``) and the accessors read
    the raw ``mujoco.MjData`` arrays directly: the control loop's hot path does no name
    lookups and goes through no wrapper properties.

    Build one with ``from_params``; the constructor is dm_control's.

    Parameters
    ----------
    *args, **kwargs
        Passed to ``dm_control.mujoco.Physics`` (a ``mujoco.MjData``); ``from_params``
        and ``from_model`` call it and then set the knee's ``params`` and ``features``.

    Attributes
    ----------
    params : KneeParams
        The parameters the model was built from.
    fidelity : str
        The fidelity level's name.
    features : Fidelity
        The fidelity level's features.

    Examples
    --------
    >>> from knee_testbed import KneePhysics
    >>> physics = KneePhysics.from_params(fidelity="ideal")
    >>> physics.play_joints(), physics.knee_angle()
    (('mount_play',), 0.0)
    >>> physics.nominal_gap_ends().round(4)  # half the 26.05 deg total gap, rad
    array([-0.2273,  0.2273])
    >>> physics.set_voltage(1.0)
    >>> physics.step(400)  # 0.1 s: the motor crosses the gap and pushes the shank
    >>> round(physics.time(), 3), round(physics.motor_angle(), 3), physics.contact_side()
    (0.1, 0.251, -1)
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
        """A copy that keeps the knee's ``params`` and fidelity (dm_control's drops them).

        Parameters
        ----------
        share_model : bool
            Share the ``MjModel`` with this physics instead of copying it (the plant is
            in the model, the state in the data, which is always copied).

        Returns
        -------
        KneePhysics
            The copy, at this physics' state.
        """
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
        self._cache_drive_train(model, self._raw_data)
        self._layout: ReadingsLayout | None = None

    def step(self, nstep: int = 1) -> None:
        """Advances ``nstep`` physics steps; a new MuJoCo warning raises ``PhysicsError``.

        Same contract as ``dm_control.mujoco.Physics.step`` (whose legacy mode this
        keeps), with the warning check done on the counters' raw bytes: the generic
        context manager costs more than the 4 physics steps of a control period.

        Parameters
        ----------
        nstep : int
            Physics steps of ``params.timestep`` each (default 1).

        Raises
        ------
        dm_control.rl.control.PhysicsError
            If MuJoCo raised a new warning (e.g. an unstable state) during the steps and
            warnings cause exceptions (dm_control's default); otherwise it is logged.
        """
        if self.legacy_step:
            super().step(nstep)
            return
        warnings = self._warnings  # the counters as a list: 56 ns against tobytes' 97
        before = warnings.tolist()
        mujoco.mj_step(self._raw_model, self._raw_data, nstep)
        if warnings.tolist() != before:
            self._raise_new_warnings(np.array(before, dtype=warnings.dtype))

    def _raise_new_warnings(self, before: np.ndarray) -> None:
        new = self._warnings > before
        names = ", ".join(np.compress(new, list(mujoco.mjtWarning.__members__)))
        message = f"Physics state is invalid. Warning(s) raised: {names}"
        if self._warnings_cause_exception:
            raise control.PhysicsError(message)
        logging.warning(message)

    # State accessors.
    def time(self) -> float:
        """The simulation time, s.

        Returns
        -------
        float
            ``data.time``.
        """
        return self._raw_data.time

    def motor_angle(self) -> float:
        """The gearhead output's angle (before the play), rad.

        Returns
        -------
        float
            The motor hinge's angle.
        """
        return float(self._qpos[self._motor_q])

    def motor_velocity(self) -> float:
        """The gearhead output's velocity, rad/s.

        Returns
        -------
        float
            The motor hinge's velocity.
        """
        return float(self._qvel[self._motor_v])

    def knee_angle(self) -> float:
        """The knee joint's angle from hanging straight down, rad.

        Where its encoder sits (thesis sec. 4.2, Fig. 4.3): the sum of the hinge angles up
        to the knee gear, before the shank's flex.

        Returns
        -------
        float
            The angle; positive swings the foot forward.
        """
        # A Python sum of a list: numpy's reduction costs 6 times as much on 5 values.
        return chain_sum(self._qpos.tolist()[: self._knee_count])

    def knee_velocity(self) -> float:
        """The knee joint's velocity, rad/s (of ``knee_angle``).

        Returns
        -------
        float
            The sum of the hinge velocities up to the knee gear.
        """
        return chain_sum(self._qvel.tolist()[: self._knee_count])

    def shank_tip_angle(self) -> float:
        """The shank tip's angle: the knee joint's plus the shank's flex.

        Returns
        -------
        float
            The angle, rad (the knee's when there is no flex hinge).
        """
        return chain_sum(self._qpos.tolist())

    def joint_readings(self) -> tuple[float, float, float, float, float]:
        """What the encoders and the shank tip see, read at once (one copy of the state).

        Returns
        -------
        tuple of float
            Motor angle, knee angle (rad), motor velocity, knee velocity (rad/s) and the
            shank tip's angle (rad): ``motor_angle()``, ``knee_angle()``,
            ``motor_velocity()``, ``knee_velocity()`` and ``shank_tip_angle()``.
        """
        qpos, qvel = self._qpos.tolist(), self._qvel.tolist()
        joints = self._knee_count
        # chain_sum's loops written out: its calls are a sixth of this, once a control step.
        knee = knee_speed = 0.0
        for angle in qpos[:joints]:
            knee += angle
        for speed in qvel[:joints]:
            knee_speed += speed
        tip = knee  # chain_sum(qpos), bit for bit: the same sum, carried on past the knee
        for flex in qpos[joints:]:
            tip += flex
        return qpos[self._motor_q], knee, qvel[self._motor_v], knee_speed, tip

    def readings_layout(self) -> ReadingsLayout:
        """Where this model keeps what ``readings`` needs, for ``readings_columns``.

        Returns
        -------
        knee_testbed.plant.readings.ReadingsLayout
            Indices into a raw row (the ``state_views`` one after the other) and into
            the drive-train sensor (``drive_train_sensor``).
        """
        if self._layout is not None:
            return self._layout
        model, sensor = self._raw_model, self._drive_layout
        mount = "mount_play" in sensor.hinges
        self._layout = ReadingsLayout(
            state_size=model.nq + model.nv + 1,
            knee_count=self._knee_count,
            joint_count=model.nq,
            motor=self._motor_q,
            mount=self._play_q.get("mount_play", -1),
            mount_low=sensor.hinge_entry("mount_play", "gap_low") if mount else -1,
            mount_high=sensor.hinge_entry("mount_play", "gap_high") if mount else -1,
            gap_lows=sensor.hinge_entries("gap_low"),
            gap_highs=sensor.hinge_entries("gap_high"),
            preload=model.nq + model.nv,
        )
        return self._layout

    def state_views(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Live views of what a raw row holds: qpos, qvel and the clamp's preload.

        Returns
        -------
        tuple of numpy.ndarray
            ``qpos``, ``qvel`` and a length-1 array of the preload (the plugin's state;
            a constant 1 without a clamp).
        """
        preload = self._clamp_state[:1] if len(self._clamp_state) else np.ones(1)
        return self._qpos, self._qvel, preload

    def readings(self) -> tuple[float, ...]:
        """The state a run records, read at once (``state_rows.readings_columns``).

        Returns
        -------
        tuple of float
            Eleven values (``state_rows.READINGS``): knee angle, motor angle, mount play
            angle, knee velocity, motor velocity, mount play velocity (rad, rad/s), the
            mount's contact side (-1, 0, +1; ``contact_side``), the lower and upper end of
            the whole dead zone in force (sums of the play hinges' ends, rad), the shank
            tip's angle (rad) and the mount clamp's preload (0 to 1; 1 without a clamp).
        """
        state = np.concatenate(self.state_views())[None, :]
        columns = readings_columns(self.readings_layout(), state, self._drive_train[None, :])
        return tuple(column[0].item() for column in columns)

    def play_angle(self, name: str = "mount_play") -> float:
        """The angle of a play hinge inside its gap.

        Parameters
        ----------
        name : str
            A play hinge (``knee_testbed.plant.chain.PLAY_JOINTS``; default the mount's).

        Returns
        -------
        float
            Its angle, rad (0 in the gap's middle; 0 if the model has no such hinge).
        """
        adr = self._play_q.get(name)
        return 0.0 if adr is None else float(self._qpos[adr])

    def total_play_angle(self) -> float:
        """The sum of all play hinges' angles: the knee joint's angle minus the motor's.

        Returns
        -------
        float
            The whole play's angle, rad.
        """
        return float(sum(self._qpos[adr] for adr in self._play_q.values()))

    def set_play_angle(self, name: str, angle: float) -> None:
        """Places a play hinge inside its gap (call ``forward()`` afterwards).

        Parameters
        ----------
        name : str
            A play hinge the model has (``play_joints()``).
        angle : float
            Its angle, rad.

        Raises
        ------
        KeyError
            If the model has no such hinge.
        """
        self._qpos[self._play_q[name]] = angle

    def set_motor_angle(self, angle: float) -> None:
        """Sets the gearhead output's angle (call ``forward()`` afterwards).

        Parameters
        ----------
        angle : float
            The motor hinge's angle, rad.
        """
        self._qpos[self._motor_q] = angle

    def play_dof(self, name: str) -> int:
        """The degree of freedom of a play hinge, an index into ``qvel``.

        Parameters
        ----------
        name : str
            A play hinge the model has (``play_joints()``).

        Returns
        -------
        int
            Its dof address.

        Raises
        ------
        KeyError
            If the model has no such hinge.
        """
        return int(self._raw_model.jnt_dofadr[self._play_ids[name]])

    def motor_dof(self) -> int:
        """The motor hinge's degree of freedom, an index into ``qvel``.

        Returns
        -------
        int
            Its dof address.
        """
        return self._motor_v

    def play_joints(self) -> tuple[str, ...]:
        """The play hinges this model has, from the motor to the shank.

        Returns
        -------
        tuple of str
            A subset of ``knee_testbed.plant.chain.PLAY_JOINTS`` (a stage without play has none).
        """
        return tuple(self._play_q)

    def nominal_gap_ends(self, name: str = "mount_play") -> np.ndarray:
        """Lower and upper end of a play hinge's gap as built (its joint range), rad.

        Parameters
        ----------
        name : str
            A play hinge (default the mount's).

        Returns
        -------
        numpy.ndarray
            Shape (2,): lower and upper end, rad ((0, 0) without that play).
        """
        if name not in self._play_ids:
            return np.zeros(2)
        return self._jnt_range[self._play_ids[name]].copy()

    def shank_flex_angle(self) -> float:
        """The shank's torsional flex, rad.

        Returns
        -------
        float
            The ``shank_flex`` hinge's angle (0 without it).
        """
        return 0.0 if self._flex_q < 0 else float(self._qpos[self._flex_q])

    def motor_actuator(self) -> int:
        """The knee motor's actuator, an index into ``ctrl``.

        Returns
        -------
        int
            Its id (the model's other actuators are the plugin's gap-end dampers).
        """
        return self._actuator

    def voltage(self) -> float:
        """The knee motor's command.

        Returns
        -------
        float
            V, as set (MuJoCo clamps it to the actuator's +-1 V ``ctrlrange`` in the step).
        """
        return float(self._ctrl[self._actuator])

    def set_voltage(self, volts: float) -> None:
        """Sets the knee motor's command for the next steps.

        Parameters
        ----------
        volts : float
            V (MuJoCo clamps it to the actuator's +-1 V ``ctrlrange``).
        """
        self._ctrl[self._actuator] = volts

    def motor_torque(self) -> float:
        """The torque the actuator applies at the gearhead output.

        Returns
        -------
        float
            N m, at the last step (``torque_at_1v`` per volt).
        """
        return float(self._raw_data.actuator_force[self._actuator])

    def leg_inertia_about_knee(self) -> float:
        """The inertia about the knee axis of every body the motor hinge turns.

        Returns
        -------
        float
            kg m^2, without the motor's armature (computed at the model's initial pose).
        """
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
