"""What a task file changes of its model for dynamic motion, from ``[motion]``: equality
constraints switched off (``disable_equality``), joints held where the task starts them
(``hold``), gravity compensated on what the action joints move (``gravcomp``). Kinematic
motions set qpos directly and feel none of it. ``rrcc check`` says when a model needs them
(``check.dynamics_findings``); the README's "Dynamic mode on robots as they ship" shows them
on metaworld's Sawyer and gymnasium-robotics' Fetch.
"""

from __future__ import annotations

import mujoco
import numpy as np

from rrcc.env.names import equality_label, listing, matching
from rrcc.env.tables import Table

HOLD_PREFIX = "rrcc_hold_"
"""The names of the equality constraints that ``[motion] hold`` adds, before the joint's name."""


def moved_by(model: mujoco.MjModel, joints: list[int]) -> np.ndarray:
    """nbody x len(joints) bools: which of ``joints`` (ids) move each body (the joint's own body and
    everything below it)."""
    moved = np.zeros((model.nbody, len(joints)), dtype=bool)
    for k, joint in enumerate(joints):
        moved[model.jnt_bodyid[joint], k] = True
    for b in range(1, model.nbody):  # parents precede children in MuJoCo's body order
        moved[b] |= moved[model.body_parentid[b]]
    return moved


def add_holds(table: Table, mj_spec: mujoco.MjSpec, known: list[str], action_names: list[str]) -> list[str]:
    """[motion] hold: for each joint named, an equality constraint (``HOLD_PREFIX`` + its name) that
    keeps it where the task starts it (``_set_holds`` sets the value once the start is known)."""
    held = table.joint_names("hold", known, required=False)
    for joint in held:
        if joint in action_names:
            raise table.error("hold", "joints that are not action joints (a servo drives those)", joint)
        kind = mj_spec.joint(joint).type
        if kind not in (mujoco.mjtJoint.mjJNT_HINGE, mujoco.mjtJoint.mjJNT_SLIDE):
            raise table.error("hold", "hinge or slide joints (one number each)", joint)
        # One joint alone: qpos - qpos0 = data[0]. Twice the timestep: MuJoCo's stiffest stable constraint.
        timestep = mj_spec.option.timestep
        mj_spec.add_equality(
            name=HOLD_PREFIX + joint, type=mujoco.mjtEq.mjEQ_JOINT, name1=joint, solref=[2 * timestep, 1.0]
        )
    return held


def compensate_gravity(table: Table, mj_spec: mujoco.MjSpec, action_names: list[str]) -> bool:
    """[motion] gravcomp: whether MuJoCo cancels the weight of every body the action joints move
    (``gravcomp="1"`` on them, set before compiling: MuJoCo counts such bodies then)."""
    gravcomp = table.take("gravcomp", bool, False)
    if gravcomp:
        for joint in action_names:
            body = mj_spec.joint(joint).parent
            for moved in [body, *body.find_all(mujoco.mjtObj.mjOBJ_BODY)]:
                moved.gravcomp = 1.0
    return gravcomp


def set_holds(model: mujoco.MjModel, held: list[str], qpos: np.ndarray) -> None:
    """Hold each joint of ``held`` at its value in ``qpos``."""
    for joint in held:
        eq = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_EQUALITY, HOLD_PREFIX + joint)
        adr = model.jnt_qposadr[model.joint(joint).id]
        model.eq_data[eq, :5] = [qpos[adr] - model.qpos0[adr], 0.0, 0.0, 0.0, 0.0]


def disable_equality(table: Table, model: mujoco.MjModel) -> tuple[str, ...]:
    """[motion] disable_equality: switch the named equality constraints off (names, ``equality#k``
    labels or patterns); their labels."""
    value = table.take("disable_equality", (str, list), [])
    labels = [equality_label(model, e) for e in range(model.neq)]
    off: list[int] = []
    for pattern in [value] if isinstance(value, str) else value:
        hits = matching(labels, pattern) if isinstance(pattern, str) else np.array([], dtype=np.int64)
        if not hits.size:
            known = f"it has {listing(labels)}" if labels else "it has none"
            expected = f"names or equality#k labels of equality constraints ({known})"
            raise table.error("disable_equality", expected, pattern)
        off += [int(e) for e in hits if e not in off]
    model.eq_active0[off] = 0
    return tuple(labels[e] for e in off)
