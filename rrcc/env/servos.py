"""Position servos: gains derived from the model, and whether gains are stable under
MuJoCo's integrator at the model's timestep.

A servo on joint i pushes with ``kp_i (target - q_i) - kv_i qdot_i``. Linearised at a
pose, the joints obey ``M qddot = -K q - (C + D) qdot`` with M the joint-space inertia
(armature included), K = diag(kp), C = diag(kv) and D the joints' own damping. One
physics step of MuJoCo's semi-implicit Euler is then a linear map of (q, qdot); the
servos are stable when its spectral radius is below 1. MuJoCo's ``Euler`` integrates
the joints' damping implicitly, ``implicit``/``implicitfast`` the servos' kv as well;
RK4 is estimated as Euler (its stable region is larger, so the estimate is cautious).

Derived gains put every joint, alone, at the natural frequency
``omega = NATURAL_FREQUENCY_STEPS / timestep`` with damping ratio ``DAMPING_RATIO``:
``kp = M_ii omega**2``, ``kv = 2 zeta M_ii omega``. For zeta = 1 semi-implicit Euler
with explicit damping is stable up to omega·h = 2(sqrt(2) - 1) = 0.83; 0.1 leaves room
for the coupling between joints and for poses whose inertia differs from the initial
one, and the coupled map is checked (omega is halved until it is stable).
"""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np

NATURAL_FREQUENCY_STEPS = 0.1
"""omega·h of derived servos: the natural frequency in units of 1/timestep."""
DAMPING_RATIO = 1.0
"""zeta of derived servos: critically damped."""


@dataclasses.dataclass(frozen=True)
class Gains:
    """Servo gains on some joints and what they do at one pose."""

    kp: np.ndarray
    """Stiffness per joint (N m/rad or N/m)."""
    kv: np.ndarray
    """Damping per joint (N m s/rad or N s/m)."""
    omega: np.ndarray
    """Natural frequency of each joint alone, sqrt(kp / M_ii) (rad/s)."""
    radius: float
    """Spectral radius of one physics step of the linearised joints (< 1: stable)."""

    @property
    def stable(self) -> bool:
        return self.radius < 1.0


def joint_inertia(model: mujoco.MjModel, qpos: np.ndarray, dofs: np.ndarray) -> np.ndarray:
    """The block of the joint-space inertia M (armature included) on ``dofs`` at ``qpos``."""
    data = mujoco.MjData(model)
    data.qpos[:] = qpos
    mujoco.mj_forward(model, data)
    full = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, full)
    return full[np.ix_(dofs, dofs)]


def step_radius(model: mujoco.MjModel, inertia: np.ndarray, dofs: np.ndarray, kp: np.ndarray, kv: np.ndarray) -> float:
    """Spectral radius of one semi-implicit Euler step of M qddot = -K q - (C + D) qdot."""
    h = model.opt.timestep
    integrator = int(model.opt.integrator)
    implicit = integrator in (int(mujoco.mjtIntegrator.mjINT_IMPLICIT), int(mujoco.mjtIntegrator.mjINT_IMPLICITFAST))
    eulerdamp = not model.opt.disableflags & int(mujoco.mjtDisableBit.mjDSBL_EULERDAMP)
    rk4 = integrator == int(mujoco.mjtIntegrator.mjINT_RK4)
    damping_implicit = (eulerdamp or implicit) and not rk4
    damping = model.dof_damping[dofs]
    c_implicit = np.diag(damping * damping_implicit + kv * implicit)
    c_explicit = np.diag(damping * (not damping_implicit) + kv * (not implicit))
    n = len(dofs)
    lhs = np.linalg.inv(inertia + h * c_implicit)
    # v' = lhs (M v - h K q - h C_explicit v);  q' = q + h v'
    a_vq = -h * lhs @ np.diag(kp)
    a_vv = lhs @ (inertia - h * c_explicit)
    step = np.block([[np.eye(n) + h * a_vq, h * a_vv], [a_vq, a_vv]])
    return float(np.max(np.abs(np.linalg.eigvals(step))))


def assess(model: mujoco.MjModel, qpos: np.ndarray, dofs: np.ndarray, kp, kv) -> Gains:
    """What servos of gains ``kp``, ``kv`` (a number or one per dof) do on ``dofs`` at ``qpos``."""
    inertia = joint_inertia(model, qpos, dofs)
    kp = np.broadcast_to(np.asarray(kp, dtype=np.float64), (len(dofs),)).copy()
    kv = np.broadcast_to(np.asarray(kv, dtype=np.float64), (len(dofs),)).copy()
    return Gains(kp, kv, np.sqrt(kp / np.diag(inertia)), step_radius(model, inertia, dofs, kp, kv))


def derive(model: mujoco.MjModel, qpos: np.ndarray, dofs: np.ndarray) -> Gains:
    """Gains for a natural frequency of NATURAL_FREQUENCY_STEPS / timestep per joint, critically
    damped, from the inertia at ``qpos``; omega halved until the coupled step is stable.

    A joint's own damping D adds to kv: past ``m omega / 2`` it would slow the servo's slower
    pole below omega / 2 (metaworld's Sawyer: D = 10 on a wrist of m = 0.01, a 0.5 s lag), so
    kp is raised to put that pole at omega / 2: kp = (omega / 2)(kv + D - m omega / 2)."""
    inertia = joint_inertia(model, qpos, dofs)
    m = np.diag(inertia)
    damping = model.dof_damping[dofs]
    omega = NATURAL_FREQUENCY_STEPS / model.opt.timestep
    for _ in range(30):
        kv = 2.0 * DAMPING_RATIO * m * omega
        kp = np.maximum(m * omega**2, omega / 2 * (kv + damping - m * omega / 2))
        radius = step_radius(model, inertia, dofs, kp, kv)
        if radius < 1.0:
            break
        omega /= 2.0
    return Gains(kp, kv, np.full(len(dofs), omega), radius)


def gains_of(model: mujoco.MjModel, actuators: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The joint-space kp, kv of position actuators (bias -kp·length - kv·velocity, through the gear)."""
    gear = model.actuator_gear[actuators, 0]
    # 0.0 - x rather than -x: a servo without damping has kv 0, not -0.
    return 0.0 - model.actuator_biasprm[actuators, 1] * gear**2, 0.0 - model.actuator_biasprm[actuators, 2] * gear**2


def set_gains(model: mujoco.MjModel, actuators: np.ndarray, kp: np.ndarray, kv: np.ndarray) -> None:
    """Make ``actuators`` (position servos of gear 1) servos of gains kp, kv, in the compiled model."""
    model.actuator_gainprm[actuators, 0] = kp
    model.actuator_biasprm[actuators, 1] = -kp
    model.actuator_biasprm[actuators, 2] = -kv


class UnstableGains(ValueError):
    """Servo gains that one step of the model's integrator amplifies."""


# --- the servos rrcc adds -----------------------------------------------------


def add_servos(mj_spec: mujoco.MjSpec, joints: list[str], kp: float, kv: float) -> list[int]:
    """Add a position servo to each joint that has none; the indices of those joints."""
    servo_of = {}
    for act in mj_spec.actuators:
        if (
            act.trntype == mujoco.mjtTrn.mjTRN_JOINT
            and act.biastype == mujoco.mjtBias.mjBIAS_AFFINE
            and act.biasprm[1] < 0
            and act.target
        ):
            servo_of[act.target] = act.name
    added = []
    pristine = mujoco.MjSpec().add_actuator()
    for i, joint in enumerate(joints):
        if joint not in servo_of:
            servo = mj_spec.add_actuator(name=f"rrcc_servo_{joint}", target=joint, trntype=mujoco.mjtTrn.mjTRN_JOINT)
            # A new actuator takes the model's actuator defaults, which are meant for its
            # own motors (a ctrlrange of -1..1 would cap every target at 1 rad).
            for field in _PRISTINE_FIELDS:
                if hasattr(pristine, field):
                    setattr(servo, field, getattr(pristine, field))
            servo.set_to_position(kp=kp, kv=kv)
            added.append(i)
    return added


# The fields a new actuator must not take from the model's defaults.
_PRISTINE_FIELDS = (
    "gear", "ctrllimited", "ctrlrange", "forcelimited", "forcerange", "actlimited", "actrange", "dyntype",
    "dynprm", "gaintype", "gainprm", "biastype", "biasprm", "actearly", "actdim", "armature", "damping",
    "delay", "lengthrange", "inheritrange",
)  # fmt: skip


def position_servos(model: mujoco.MjModel) -> dict[int, int]:
    """Joint id -> the first position actuator driving it (joint transmission, bias -kp·length)."""
    found: dict[int, int] = {}
    for a in range(model.nu):
        if (
            int(model.actuator_trntype[a]) == int(mujoco.mjtTrn.mjTRN_JOINT)
            and int(model.actuator_biastype[a]) == int(mujoco.mjtBias.mjBIAS_AFFINE)
            and model.actuator_biasprm[a, 1] < 0
        ):
            found.setdefault(int(model.actuator_trnid[a, 0]), a)
    return found


def servo_of(model: mujoco.MjModel, jid: int) -> int:
    """The position actuator driving joint ``jid`` (one exists after ``add_servos``)."""
    servo = position_servos(model).get(int(jid))
    if servo is not None:
        return servo
    raise AssertionError(f"no position servo on joint {jid}")


def set_added_gains(
    model: mujoco.MjModel,
    actuators: np.ndarray,
    dofs: np.ndarray,
    qpos: np.ndarray,
    given: tuple[float | None, float | None],
    joints: list[str],
) -> str:
    """Set the gains of the servos rrcc added: the task file's, checked for stability, or derived
    from the joint-space inertia at the initial pose. What was chosen, in words (UnstableGains for
    given gains that the timestep cannot integrate)."""
    kp, kv = given
    if kp is None:
        gains = derive(model, qpos, dofs)
        set_gains(model, actuators, gains.kp, gains.kv)
        return (
            f"added position servos for {', '.join(joints)} (the model had no position actuator on them), "
            f"gains from the joint-space inertia at the initial pose for {gains.omega[0]:.3g} rad/s "
            f"({NATURAL_FREQUENCY_STEPS:g}/timestep), damping ratio {DAMPING_RATIO:g}: "
            f"kp=[{_numbers(gains.kp)}], kv=[{_numbers(gains.kv)}]"
        )
    gains = assess(model, qpos, dofs, kp, kv)
    if not gains.stable:
        worst = int(np.argmax(gains.omega))
        raise UnstableGains(
            f"expected gains stable at the timestep {model.opt.timestep:g} s, found "
            f"kp={kp:g}, kv={kv:g}: unstable servo (one step grows by {gains.radius:.3g}; {joints[worst]!r} at "
            f"{gains.omega[worst]:.3g} rad/s, omega*timestep {gains.omega[worst] * model.opt.timestep:.2g}); "
            "leave both out to derive them from the model"
        )
    return (
        f"added position servos for {', '.join(joints)} (kp={kp}, kv={kv}): the model had no position actuator on them"
    )


def _numbers(values: np.ndarray) -> str:
    return ", ".join(f"{v:.3g}" for v in values)
