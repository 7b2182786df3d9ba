"""Builds the knee's MuJoCo model from the MJCF files, applying KneeParams with MjSpec.

The XML holds the structure and the nominal values; this module edits the spec for a
parameter set and a fidelity level (its features, ``knee_testbed.params.Fidelity``), then
compiles it. On ``ideal`` the gap ends are MuJoCo joint limits, rigid and inelastic; on
``sandwiched`` and ``full`` the play hinges are unlimited and ``knee_testbed.contact``
applies the ElastoBacklash law at their ranges every physics step. ``check_stability``
refuses a parameter set the integrator cannot carry, before any run.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import mujoco

from knee_testbed.params import Fidelity, KneeParams, fidelity_features

PLAY_JOINTS: tuple[str, ...] = ("gearhead_play", "mount_play", "mesh_play")
"""The chain's play hinges, from the motor to the shank."""

RIGID_SOLIMP = [0.95, 0.99, 0.001, 0.5, 2.0]
"""solimp of rigid constraints: the ``ideal`` gap ends and dry friction (MuJoCo's hard-contact range)."""

LIGHT_STAGE_INERTIA = 2.5e-3
"""Inertia (kg m^2, about the knee axis) lumped on each body between two gaps on ``full``.

The real parts (gearhead output shaft 3e-7, socket ring and pinion 4e-6: the XML) would
make their gap ends ring at tens of kHz. The gap ends' springs are integrated explicitly, which at
the 0.25 ms step needs (omega dt)^2 = K w dt^2 well inside 4 (w about 2 / inertia):
2.5e-3 keeps (omega dt)^2 at 1.5 at the defaults. tests/test_contact.py measures what this costs
the knee against parts four times lighter at a quarter of the step.
"""

NO_SLIP_ITERATIONS = 1
"""MuJoCo's no-slip passes over the dry friction: without one, a soft friction constraint creeps."""


def models_dir() -> Path:
    """The folder holding the MJCF files, from a source checkout or an installed wheel."""
    package = Path(__file__).resolve().parent
    # The wheel ships models/ inside the package (pyproject.toml: knee_testbed.models).
    for candidate in (package / "models", package.parent / "models"):
        if (candidate / "scene.xml").is_file():
            return candidate
    raise FileNotFoundError(f"models: scene.xml not found beside {package}")


def model_path(name: str = "scene.xml") -> Path:
    return models_dir() / name


def nominal_damping(params: KneeParams) -> float:
    """Motor viscous damping (N m s/rad) giving time constant T with the nominal leg attached.

    The thesis's T (Table 4.3, eq. 4.1) is the time constant of motor plus leg, so the
    damping is (J_motor + I_chain) / T, with every body the motor turns at the nominal
    leg mass and length: the damping is a property of the motor and does not change when
    the leg is varied (nor with the fidelity: ``_lend_light_inertia`` keeps the total).
    """
    nominal = KneeParams()
    chain = nominal.shank_inertia_about_knee + sum(_drive_inertias().values())
    return (params.motor_armature + chain) / params.motor_time_constant


DRIVE_BODIES: tuple[str, ...] = ("rotor", "motor_shaft", "coupling_pipe", "knee_gear")
"""The drive's bodies between the motor hinge and the shank."""


def _drive_inertias() -> dict[str, float]:
    """The XML's inertia about the knee axis of each drive body, kg m^2."""
    spec = mujoco.MjSpec.from_file(str(model_path("scene.xml")))
    return {name: float(spec.body(name).inertia[1]) for name in DRIVE_BODIES}


LIGHT_BODY_HINGES: dict[str, str] = {
    "motor_shaft": "gearhead_play",
    "coupling_pipe": "mount_play",
    "knee_gear": "mesh_play",
}
"""Each light body and the play hinge that lets it move apart from the body before it."""


def _lend_light_inertia(spec: mujoco.MjSpec, params: KneeParams, gaps: dict[str, float]) -> None:
    """Gives each body between two springs ``LIGHT_STAGE_INERTIA``, taken from its neighbours.

    A body counts when its own play hinge is present (without it the body is rigid with
    the one before). The gearhead shaft's extra inertia comes out of the motor's
    armature, the socket's and the knee gear's out of the shank (the mesh is closed
    whenever the shank is loaded), so motor side and load side keep their true inertias
    and only the light parts' own rattle is slowed.
    """
    real = _drive_inertias()
    extra = _lent_inertia(gaps, real)
    light = list(extra)
    motor_extra = extra.get("motor_shaft", 0.0)
    load_extra = extra.get("coupling_pipe", 0.0) + extra.get("knee_gear", 0.0)
    shank_about_com = params.shank_mass * params.shank_gyration_radius**2
    if params.motor_armature <= motor_extra:
        raise ValueError(
            f"gear_ratio: {params.gear_ratio:g} leaves the motor lighter ({params.motor_armature:.3g}"
            f" kg m^2) than the gearhead shaft's lumped inertia {motor_extra:.3g} kg m^2"
        )
    if shank_about_com <= load_extra:
        raise ValueError(
            f"shank_gyration_radius: {params.shank_gyration_radius:g} m leaves the shank lighter"
            f" ({shank_about_com:.3g} kg m^2 about its centre) than the socket's and knee gear's"
            f" lumped inertia {load_extra:.3g} kg m^2"
        )
    spec.joint("motor").armature = params.motor_armature - motor_extra
    i_com = shank_about_com - load_extra
    spec.body("shank").inertia = [i_com, i_com, 0.1 * shank_about_com]
    for body in light:
        spec.body(body).inertia = [LIGHT_STAGE_INERTIA] * 3


def _lent_inertia(gaps: dict[str, float], real: dict[str, float]) -> dict[str, float]:
    """The inertia each light body gets on top of its own (``_lend_light_inertia``)."""
    light = [body for body, hinge in LIGHT_BODY_HINGES.items() if hinge in gaps]
    return {body: LIGHT_STAGE_INERTIA - real[body] for body in light}


def chain_inertias(params: KneeParams, fidelity: str | Fidelity) -> tuple[float, float, float]:
    """Inertia about the knee axis (kg m^2) of the drive train's three parts as
    ``build_spec`` builds them: the motor side of the gaps (armature, rotor and gearhead
    shaft: the gearhead's own gap is closed while the motor pushes), the parts beyond
    the mount gap up to the shank flex (socket and knee gear, lumped: the mesh gap
    between them is closed in a strike), and the shank beyond the flex. Without a flex hinge the parts between turn with the shank and count with it.
    """
    features = fidelity_features(fidelity)
    gaps = fidelity_gaps(params, features)
    real = _drive_inertias()
    extra = {} if features.lumped_play else _lent_inertia(gaps, real)
    motor_side = params.motor_armature + real["rotor"] + real["motor_shaft"]
    lent = extra.get("coupling_pipe", 0.0) + extra.get("knee_gear", 0.0)
    between = real["coupling_pipe"] + real["knee_gear"] + lent
    shank = params.shank_inertia_about_knee - lent
    if not features.shank_flex:
        return motor_side, 0.0, shank + between
    return motor_side, between, shank


def half_gap_rad(total_gap_deg: float) -> float:
    return math.radians(total_gap_deg) / 2.0


def fidelity_gaps(params: KneeParams, fidelity: str | Fidelity) -> dict[str, float]:
    """Total gap (deg) of each play hinge present at a fidelity level.

    ``ideal`` and ``sandwiched`` lump all the play into the mount hinge (one gap, as in
    the static and sandwiched models of thesis sec. 2.1); ``full`` keeps the three stages.
    A stage without play is no hinge at all: its two sides are one rigid body.
    """
    features = fidelity_features(fidelity)
    if features.lumped_play:
        gaps = {"mount_play": params.total_gap_deg}
    else:
        gaps = {
            "gearhead_play": params.gearhead_gap_deg,
            "mount_play": params.mount_gap_deg,
            "mesh_play": params.mesh_gap_deg,
        }
    return {name: gap for name, gap in gaps.items() if gap > 0}


def build_spec(
    params: KneeParams | None = None, fidelity: str | Fidelity = "full"
) -> mujoco.MjSpec:
    """The scene's spec with ``params`` applied for ``fidelity`` (not yet compiled)."""
    params = params or KneeParams()
    features = fidelity_features(fidelity)
    spec = mujoco.MjSpec.from_file(str(model_path("scene.xml")))
    spec.option.timestep = params.timestep
    spec.option.gravity = [0.0, 0.0, -params.gravity]
    if features.dry_friction:
        spec.option.noslip_iterations = NO_SLIP_ITERATIONS

    motor = spec.joint("motor")
    motor.armature = params.motor_armature
    motor.damping = [nominal_damping(params), 0.0, 0.0]
    motor.frictionloss = params.gearhead_friction if features.dry_friction else 0.0
    motor.solref_friction = [2.0 * params.timestep, 1.0]
    motor.solimp_friction = RIGID_SOLIMP
    spec.actuator("knee_motor").gear[0] = params.torque_at_1v

    gaps = fidelity_gaps(params, features)
    for name in PLAY_JOINTS:
        joint = spec.joint(name)
        if name not in gaps:
            spec.delete(joint)
            continue
        half = half_gap_rad(gaps[name])
        joint.range = [-half, half]
        # Dry friction stiff enough not to creep (MuJoCo's default time constant, 20 ms,
        # lets a carried shank slide); 2 dt is the solver's stable minimum.
        joint.solref_friction = [2.0 * params.timestep, 1.0]
        joint.solimp_friction = RIGID_SOLIMP
        mount_friction = name == "mount_play" and features.dry_friction
        joint.frictionloss = params.mount_friction if mount_friction else 0.0
        if features.elastic_gap_ends:
            # The range stays as the gap; knee_testbed.contact applies the gap ends.
            joint.limited = mujoco.mjtLimited.mjLIMITED_FALSE
        else:
            joint.solref_limit = [2.0 * params.timestep, 1.0]
            joint.solimp_limit = RIGID_SOLIMP

    shank = spec.body("shank")
    shank.mass = params.shank_mass
    shank.ipos = [0.0, 0.0, -params.leg_length]
    i_com = params.shank_mass * params.shank_gyration_radius**2
    shank.inertia = [i_com, i_com, 0.1 * i_com]
    if not features.lumped_play:
        _lend_light_inertia(spec, params, gaps)
    flex = spec.joint("shank_flex")
    if features.shank_flex:
        flex.stiffness = [params.shank_stiffness, 0.0, 0.0]
        flex.damping = [params.shank_damping, 0.0, 0.0]
    else:
        spec.delete(flex)
    _rebuild_knee_tendon(spec)
    _scale_shank_geometry(spec, params.leg_length)
    _place_slot_walls(spec, half_gap_rad(gaps.get("mount_play", 0.0)))
    return spec


CHAIN_JOINTS: tuple[str, ...] = ("motor", *PLAY_JOINTS, "shank_flex")
"""The coaxial hinges from the thigh to the shank; the knee angle is their sum."""


def _rebuild_knee_tendon(spec: mujoco.MjSpec) -> None:
    """Re-creates the ``knee`` tendon over the hinges this fidelity keeps."""
    damping = spec.tendon("knee").damping.copy()
    spec.delete(spec.tendon("knee"))
    tendon = spec.add_tendon(name="knee")
    tendon.damping = damping
    present = {joint.name for joint in spec.joints}
    for name in CHAIN_JOINTS:
        if name in present:
            tendon.wrap_joint(name, 1.0)


def _scale_shank_geometry(spec: mujoco.MjSpec, leg_length: float) -> None:
    """The visible shank reaches 1.2 leg lengths down to the ankle (the COM includes the ankle motors)."""
    ankle_z = -1.2 * leg_length
    spec.geom("shank").fromto = [0.0, 0.03, -0.02, 0.0, 0.03, ankle_z]
    spec.geom("ankle").pos = [0.0, 0.03, ankle_z]
    spec.geom("foot").pos = [0.04, 0.03, ankle_z - 0.04]
    spec.site("shank_tip").pos = [0.0, 0.03, ankle_z]


KEY_RADIUS = 0.011
"""Radius (m) at which the key sits in the socket's slot."""


def _place_slot_walls(spec: mujoco.MjSpec, half_gap: float) -> None:
    """Puts the slot walls where the key touches them exactly at the gap ends."""
    key = spec.geom("key")
    key_half_angle = key.size[0] / KEY_RADIUS
    key.pos = [0.0, key.pos[1], KEY_RADIUS]
    for name, sign in (("slot_wall_pos", 1.0), ("slot_wall_neg", -1.0)):
        wall = spec.geom(name)
        wall_half_angle = wall.size[0] / KEY_RADIUS
        angle = sign * (half_gap + key_half_angle + wall_half_angle)
        # Hinge axis is -y: a positive angle turns +z towards +x.
        wall.pos = [KEY_RADIUS * math.sin(angle), wall.pos[1], KEY_RADIUS * math.cos(angle)]
        wall.quat = [math.cos(angle / 2), 0.0, -math.sin(angle / 2), 0.0]


def compile_model(
    spec: mujoco.MjSpec, params: KneeParams, fidelity: str | Fidelity
) -> mujoco.MjModel:
    """Compiles ``spec``; ValueError (``check_stability``) if the step cannot carry the springs."""
    model = spec.compile()
    check_stability(model, params, fidelity_features(fidelity))
    return model


STABILITY_LIMIT = 2.25
"""Largest (omega dt)^2 accepted for a spring integrated explicitly (omega dt <= 1.5).

The gap ends' springs and the shank flex's are explicit (their dampers are implicit
joint damping): semi-implicit Euler is stable below omega dt = 2, and 5 s of random
voltages on the full model over stiffnesses of 1e4-1e5 N m/rad and steps of 0.2-1 ms
were stable up to omega dt = 1.62 and unstable from 1.78.
"""


GAP_FIELDS = ("gearhead_gap_deg", "mount_gap_deg", "mesh_gap_deg")

OUTSIDE_THE_STABILITY_CHECK = frozenset(
    {
        "mesh_gap_drift_deg",
        "mesh_gap_drift_period",
        "gravity",
        "amplifier_gain",
        "gear_efficiency",
        "torque_at_1v",
        "gearhead_friction",
        "mount_friction",
        "mount_friction_coefficient",
        "contact_damping",
        "shank_damping",
        "motor_encoder_resolution_deg",
        "knee_encoder_resolution_deg",
        "velocity_filter_tau",
        "control_rate",
    }
)
"""KneeParams fields ``check_stability`` does not depend on: no inertia, stiffness or step
(the dampers are implicit, the rest acts through forces, limits or the sensors)."""


def stability_key(params: KneeParams, fidelity: str | Fidelity) -> tuple:
    """What ``check_stability`` depends on: equal keys, equal verdicts. A gap enters only by
    being there or not (a stage without play is no hinge), not by its width."""
    values = dataclasses.asdict(params)
    key = [(name, values[name] > 0) for name in GAP_FIELDS]
    key += [
        (name, value)
        for name, value in sorted(values.items())
        if name not in OUTSIDE_THE_STABILITY_CHECK and name not in GAP_FIELDS
    ]
    return (fidelity_features(fidelity), *key)


def check_stability(model: mujoco.MjModel, params: KneeParams, features: Fidelity) -> None:
    """ValueError naming the timestep if a gap end or the shank's flex is too stiff for it.

    A spring of stiffness K on a hinge of inverse weight w (``dof_invweight0``: the
    hinge's inverse inertia with the rest of the chain free, which the contact stiffness,
    the masses, the armature and the gear ratio all enter) oscillates at omega = sqrt(K w).
    """
    springs: list[tuple[str, float]] = []
    if features.elastic_gap_ends:
        springs += [(name, params.contact_stiffness) for name in PLAY_JOINTS]
    if features.shank_flex:
        springs.append(("shank_flex", params.shank_stiffness))
    stiffest = (0.0, "")
    for name, stiffness in springs:
        joint_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)
        if joint_id >= 0:
            w = float(model.dof_invweight0[model.jnt_dofadr[joint_id]])
            stiffest = max(stiffest, (math.sqrt(stiffness * w), name))
    omega, name = stiffest
    limit = math.sqrt(STABILITY_LIMIT)
    if omega * params.timestep > limit:
        raise ValueError(
            f"timestep: {params.timestep * 1e3:g} ms makes the model unstable: {name} oscillates"
            f" at {omega:.0f} rad/s and needs a step of at most {limit / omega * 1e3:.3g} ms"
            " (or softer springs)"
        )


def build_model(
    params: KneeParams | None = None, fidelity: str | Fidelity = "full"
) -> mujoco.MjModel:
    """The compiled knee model for ``params`` at ``fidelity``."""
    params = params or KneeParams()
    return compile_model(build_spec(params, fidelity), params, fidelity)
