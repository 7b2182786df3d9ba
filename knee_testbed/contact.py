"""The gap ends' contact law and the mount's load-dependent friction, applied every physics step.

Gap ends: Modelica's ElastoBacklash (``Modelica.Mechanics.Rotational.Components.
ElastoBacklash``; ``knee_testbed.backlash.elasto_backlash_torque`` is the same law in
numpy): past a gap end by x with rate x', tau_c = K x, tau_d = D x', and the hinge
feels -(tau_c + clip(tau_d, -|tau_c|, |tau_c|)): the torque starts from zero at contact
(no force jump) and never pulls. It is written into each play hinge's applied force
and joint damping before every ``mj_step`` (``GapContacts.apply``), so K and D hold in
motion exactly as at rest. (MuJoCo's soft joint limits blend the
constraint with the unconstrained acceleration, impedance d, and give a free impact only
(1 - d) of the static stiffness and damping.)

Mount friction (thesis sec. 4.4.2: "as the shank rotates, it presses the socket against
the shaft, which increases the friction"): the mount hinge's dry-friction limit is
``mount_friction + mount_friction_coefficient * |tau_mesh|``, with tau_mesh the torque
the gear mesh's gap end carries at that step. MuJoCo's friction constraint (with its
no-slip pass) holds the mount below that limit and lets it slide with Coulomb's law above.
"""

from __future__ import annotations

import mujoco

from knee_testbed.params import Fidelity, KneeParams


class GapContacts:
    """The spring-damper gap ends and the mount's friction law of one compiled knee model."""

    def __init__(self, model: mujoco.MjModel, params: KneeParams, features: Fidelity) -> None:
        self.stiffness = params.contact_stiffness
        self.damping = params.contact_damping
        self._range = model.jnt_range
        # (joint id, qpos address, dof address) of each play hinge with elastic ends.
        self._hinges: list[tuple[int, int, int]] = []
        self._names: list[str] = []
        self._mesh_index = -1
        if features.elastic_gap_ends:
            for name in features.play_stages:
                joint = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)
                if joint < 0:
                    continue
                if name == "mesh_play":
                    self._mesh_index = len(self._hinges)
                self._names.append(name)
                self._hinges.append(
                    (joint, int(model.jnt_qposadr[joint]), int(model.jnt_dofadr[joint]))
                )
        mount = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, "mount_play")
        self._friction_dof = -1
        self._friction_constant = params.mount_friction
        self._friction_coefficient = params.mount_friction_coefficient
        loaded = self._friction_coefficient > 0 and self._mesh_index >= 0
        if features.dry_friction and mount >= 0 and loaded:
            self._friction_dof = int(model.jnt_dofadr[mount])
        self._frictionloss = model.dof_frictionloss
        self._dof_damping = model.dof_damping
        # "Touching" at first, so that the first step clears whatever the model holds.
        self._touching = [True] * len(self._hinges)
        self._ends = [[0.0, 0.0] for _ in self._hinges]
        self._fast = [
            (q, d, ends) for (_, q, d), ends in zip(self._hinges, self._ends, strict=True)
        ]
        self._friction_limit = self._friction_constant
        self.sync_ends()
        self.torques = [0.0] * len(self._hinges)
        """The last step's gap-end torque of each elastic play hinge, N m (load side positive)."""

    @property
    def active(self) -> bool:
        return bool(self._hinges)

    def torque(self, name: str) -> float:
        """The last step's torque at a play hinge's gap end, N m (0 without elastic ends there)."""
        return self.torques[self._names.index(name)] if name in self._names else 0.0

    def mesh_torque(self) -> float:
        """Torque carried through the gear mesh's gap end at the last step, N m (0 in the gap)."""
        return self.torques[self._mesh_index] if self._mesh_index >= 0 else 0.0

    def apply(self, data: mujoco.MjData) -> None:
        """Writes this state's gap-end law and the mount's friction limit before a step.

        The spring K x goes into ``qfrc_applied``; the damper, of coefficient D while
        |D x'| <= |K x| and |K x| / |x'| beyond (Modelica's bound on the damping torque),
        is split trapezoidally: half on this step's rate in ``qfrc_applied``, half as the
        hinge's joint damping, which MuJoCo's implicitfast integrator applies to the next
        step's rate. That is second-order accurate (the impact test's error falls from 4 %
        to 0.7 % against a fully implicit damper) and stable however light the parts.
        Outside contact all three are zero.
        """
        # Python floats throughout: this runs before every physics step.
        qpos, qvel = data.qpos.tolist(), data.qvel.tolist()
        force, damping_of, touching = data.qfrc_applied, self._dof_damping, self._touching
        stiffness, damping, torques = self.stiffness, self.damping, self.torques
        for index, (qadr, dadr, ends) in enumerate(self._fast):
            angle = qpos[qadr]
            low, high = ends
            if angle > high:
                spring = stiffness * (angle - high)
            elif angle < low:
                spring = stiffness * (angle - low)
            else:
                if touching[index]:
                    touching[index] = False
                    torques[index] = 0.0
                    force[dadr] = 0.0
                    damping_of[dadr] = 0.0
                continue
            touching[index] = True
            rate = qvel[dadr]
            speed = rate if rate > 0 else -rate
            bound = spring if spring > 0 else -spring
            # Modelica's bound on the damper, as a coefficient: |D x'| <= |K x|.
            coefficient = damping if damping * speed <= bound else bound / speed
            torques[index] = spring + coefficient * rate
            # Trapezoidal damper: half on this step's rate, half (implicit) on the next.
            force[dadr] = -spring - 0.5 * coefficient * rate
            damping_of[dadr] = 0.5 * coefficient
        if self._friction_dof >= 0:
            mesh = torques[self._mesh_index]
            limit = self._friction_constant + self._friction_coefficient * (
                mesh if mesh > 0 else -mesh
            )
            if limit != self._friction_limit:
                self._friction_limit = limit
                self._frictionloss[self._friction_dof] = limit

    def set_ends(self, name: str, low: float, high: float) -> None:
        """Moves one hinge's gap ends (the model's joint range is the caller's to set)."""
        ends = self._ends[self._names.index(name)]
        ends[0], ends[1] = low, high

    def sync_ends(self) -> None:
        """Re-reads the gap ends from the model's joint ranges (after they were moved)."""
        for (joint, _, _), ends in zip(self._hinges, self._ends, strict=True):
            ends[0], ends[1] = (float(x) for x in self._range[joint])

    def reset(self, data: mujoco.MjData) -> None:
        """Back to no contact torque and the friction's constant part."""
        for index, (_, _, dadr) in enumerate(self._hinges):
            self.torques[index] = 0.0
            self._touching[index] = False
            data.qfrc_applied[dadr] = 0.0
            self._dof_damping[dadr] = 0.0
        if self._friction_dof >= 0:
            self._frictionloss[self._friction_dof] = self._friction_constant
            self._friction_limit = self._friction_constant
        self.sync_ends()
