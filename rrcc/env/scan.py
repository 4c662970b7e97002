"""The scan model of kinematic motions: a copy of the task's compiled model that computes only
what a kinematic decision counts.

A kinematic decision asks two things of each state on its line: does a contact that counts
occur (``Physics.collisions``), is the reaching point in the goal box. On a real scene
MuJoCo's ``mj_kinematics`` and ``mj_collision`` compute far more: every body and geom of
a kitchen, and every contact its own filter allows (the kettle on the stove, the arm's
fixed base against its first link, two links that no joint of the task moves apart).
The scan model is a copy of the compiled model (every number the same), in which

- the geoms' ``contype``/``conaffinity`` let MuJoCo's filter through only pairs of the
  task's table that MuJoCo's own filter allows (robot-obstacle and robot-robot), and
  not the pairs of robot geoms that no joint of the task moves relative to each other
  when they are apart (``APART``) at the start: they stay as far apart;
- the kinematic trees that no joint of the task moves sleep (MuJoCo's sleeping
  islands): ``mj_kinematics`` skips them and their poses stay where MjData's
  initialization computed them (their qpos never changes in a kinematic motion).

The compiled kinematic motion scans the states of its line on this copy, and computes
the state where the scan finds an end (and the last state) on the task's own model,
so that a decision, its contacts and MjData are those of the motion without the scan
(tests/test_decisions.py compares them with the Python reference on models where each
pruning applies). ``for_task`` compares the copy with the task's model on sample states
and gives None if anything differs, or if the copy would compute the same work; it
builds the copy once per TaskSpec (MuJoCo only reads a model), each environment its
own MjData (``new_data``).
"""

from __future__ import annotations

import copy
import weakref
from typing import NamedTuple

import mujoco
import numpy as np

from rrcc.env.physics import point_view
from rrcc.env.taskfile import TaskSpec

APART = 1e-3
"""Metres beyond their margin at which two robot geoms that no joint of the task moves
apart are left out of the scan: far beyond what rounding of their world poses changes."""
_OBSTACLE_BIT = 1 << 30
_GROUP_BITS = 30  # bits 0..29 for the robot's rigid groups (more groups share the last)
_SAMPLES = 24  # sample states on which build compares the copy with the task's model


class Scan(NamedTuple):
    """A scan model, the geom pairs it tests and the state it assumes."""

    model: mujoco.MjModel
    pairs: np.ndarray
    """(ngeom, ngeom) bool: the task's pairs, less those MuJoCo's filter refuses and
    those of rigidly joined geoms apart at the start."""
    qpos: np.ndarray
    """The initial state it was built at (quaternions normalized, as MuJoCo leaves them)."""
    fixed: np.ndarray
    """int64: the qpos addresses that must hold ``qpos``'s values for the scan to hold
    (all but the joints a task moves); a motion from another state does not scan."""


_BUILT: weakref.WeakKeyDictionary[TaskSpec, Scan | None] = weakref.WeakKeyDictionary()


def for_task(spec: TaskSpec) -> Scan | None:
    """The scan model of the task's kinematic motions from its initial state, or None when
    it would compute what the task's model does or does not reproduce it on sample states."""
    if spec not in _BUILT:
        _BUILT[spec] = _build(spec)
    return _BUILT[spec]


def new_data(scan: Scan) -> mujoco.MjData:
    """An MjData of the scan model at its state, kinematics computed (the sleeping trees'
    poses come from MjData's initialization)."""
    data = mujoco.MjData(scan.model)
    data.qpos[:] = scan.qpos
    mujoco.mj_kinematics(scan.model, data)
    return data


def _build(spec: TaskSpec) -> Scan | None:
    model = spec.model
    qpos = spec.initial_qpos.copy()
    mujoco.mj_normalizeQuat(model, qpos)
    moving = _moving_joints(spec)
    group = _rigid_groups(model, moving)
    pairs = spec.collision_pairs & _allowed(model) & ~_apart(spec, group, qpos)
    scan = copy.deepcopy(model)
    _set_masks(scan, spec, group, pairs)
    asleep = _sleep(scan, moving, qpos)
    try:
        mujoco.MjData(scan)
    except mujoco.FatalError:  # MuJoCo 4.1 cannot sleep some models (e.g. with tendon equalities)
        scan.opt.enableflags = model.opt.enableflags
        scan.tree_sleep_policy[:] = model.tree_sleep_policy
        asleep = False
    if not asleep and _candidates(scan) >= _candidates(model):
        return None
    fixed = np.setdiff1d(np.arange(model.nq), np.concatenate([spec.action_qpos, spec.state_qpos]))
    found = Scan(scan, pairs, qpos, fixed.astype(np.int64))
    return found if _reproduces(spec, found) else None


def _moving_joints(spec: TaskSpec) -> np.ndarray:
    """(njnt,) bool: the joints whose qpos a task ever changes (action joints; state
    joints, which ``jitter`` draws)."""
    model = spec.model
    addresses = set(spec.action_qpos.tolist()) | set(spec.state_qpos.tolist())
    return np.array([int(model.jnt_qposadr[j]) in addresses for j in range(model.njnt)], dtype=bool)


def _rigid_groups(model: mujoco.MjModel, moving: np.ndarray) -> np.ndarray:
    """(nbody,) int: for each body the nearest body at or above it with a moving joint
    (0 when none): bodies of one group never move relative to each other."""
    group = np.zeros(model.nbody, dtype=np.int64)
    for b in range(1, model.nbody):  # parents precede children in MuJoCo's body order
        first = model.body_jntadr[b]
        joints = moving[first : first + model.body_jntnum[b]] if first >= 0 else ()
        group[b] = b if any(joints) else group[model.body_parentid[b]]
    return group


def _allowed(model: mujoco.MjModel) -> np.ndarray:
    """(ngeom, ngeom) bool: the geom pairs MuJoCo's bitmask filter passes, and the
    model's explicit ``<pair>`` geoms."""
    contype, conaffinity = model.geom_contype, model.geom_conaffinity
    allowed = ((contype[:, None] & conaffinity[None, :]) | (contype[None, :] & conaffinity[:, None])) != 0
    allowed[model.pair_geom1, model.pair_geom2] = allowed[model.pair_geom2, model.pair_geom1] = True
    return allowed


def _apart(spec: TaskSpec, group: np.ndarray, qpos: np.ndarray) -> np.ndarray:
    """(ngeom, ngeom) bool: pairs of robot geoms in one rigid group, counted, and more
    than their margin plus APART apart at ``qpos``."""
    model = spec.model
    apart = np.zeros((model.ngeom, model.ngeom), dtype=bool)
    robot = spec.robot_geoms
    same = group[model.geom_bodyid[robot]]
    data = mujoco.MjData(model)
    data.qpos[:] = qpos
    mujoco.mj_kinematics(model, data)
    for i, a in enumerate(robot.tolist()):
        for b in robot[i + 1 :][same[i + 1 :] == same[i]].tolist():
            if spec.collision_pairs[a, b]:
                far = max(model.geom_margin[a], model.geom_margin[b]) + APART
                apart[a, b] = apart[b, a] = mujoco.mj_geomDistance(model, data, a, b, far, None) >= far
    return apart


def _set_masks(scan: mujoco.MjModel, spec: TaskSpec, group: np.ndarray, pairs: np.ndarray) -> None:
    """contype/conaffinity of the scan model: a geom in no pair of ``pairs`` touches nothing;
    an obstacle touches robot geoms only; robot geoms of rigid groups g and h touch when
    ``pairs`` holds a pair of theirs (a bit for each group; more than 30 share bits).
    MuJoCo's filter then passes every pair of ``pairs``, and fewer others."""
    body = scan.geom_bodyid
    robot = np.zeros(scan.ngeom, dtype=bool)
    robot[spec.robot_geoms] = True
    _, index = np.unique(group[body[robot]], return_inverse=True)
    bit = np.zeros(scan.ngeom, dtype=np.int32)
    bit[robot] = np.left_shift(1, np.minimum(index, _GROUP_BITS - 1))
    with_obstacle = pairs & robot[:, None] & ~robot[None, :]
    with_robot = pairs & robot[:, None] & robot[None, :]
    contype = np.where(with_obstacle.any(axis=1), _OBSTACLE_BIT, 0) | np.where(with_robot.any(axis=1), bit, 0)
    conaffinity = np.where(with_obstacle.any(axis=0), _OBSTACLE_BIT, 0)
    conaffinity |= np.bitwise_or.reduce(np.where(with_robot, bit[None, :], 0), axis=1)
    scan.geom_contype[:], scan.geom_conaffinity[:] = contype, conaffinity
    # MuJoCo's broadphase reads the bodies' masks, which its compiler ORs from their geoms.
    scan.body_contype[:], scan.body_conaffinity[:] = 0, 0
    np.bitwise_or.at(scan.body_contype, body, contype)
    np.bitwise_or.at(scan.body_conaffinity, body, conaffinity)


def _sleep(scan: mujoco.MjModel, moving: np.ndarray, qpos: np.ndarray) -> bool:
    """Put to sleep (from MjData's initialization on) the kinematic trees that no moving
    joint is in and that start at the model's qpos0 (where that initialization puts
    them); whether any is. Not where MuJoCo's islands are off (sleeping needs them)."""
    if scan.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_ISLAND:
        return False
    busy = set(scan.body_treeid[scan.jnt_bodyid[moving]].tolist())
    trees = []
    for tree in range(scan.ntree):
        bodies = np.flatnonzero(scan.body_treeid == tree)
        joints = np.flatnonzero(np.isin(scan.jnt_bodyid, bodies))
        adr = [a for j in joints for a in range(scan.jnt_qposadr[j], _qpos_end(scan, j))]
        if tree not in busy and np.array_equal(qpos[adr], scan.qpos0[adr]):
            trees.append(tree)
    if not trees:
        return False
    scan.opt.enableflags |= mujoco.mjtEnableBit.mjENBL_SLEEP
    scan.tree_sleep_policy[trees] = mujoco.mjtSleepPolicy.mjSLEEP_INIT
    return True


def _qpos_end(model: mujoco.MjModel, joint: int) -> int:
    return model.jnt_qposadr[joint + 1] if joint + 1 < model.njnt else model.nq


def _candidates(model: mujoco.MjModel) -> int:
    """The geom pairs that MuJoCo's collision may test: passed by the bitmask filter, on
    bodies of different welds, not parent and child (its filterparent), not excluded."""
    weld = model.body_weldid
    parent = weld[model.body_parentid[weld]]
    a, b = (weld[model.geom_bodyid][:, None], weld[model.geom_bodyid][None, :])
    tested = _allowed(model) & (a != b)
    if not model.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_FILTERPARENT:
        pa, pb = parent[a], parent[b]
        tested &= ~((a != 0) & (b != 0) & ((a == pb) | (b == pa)))
    excluded = {(s >> 16, s & 0xFFFF) for s in model.exclude_signature.tolist()}
    pairs = np.argwhere(np.triu(tested, 1))
    bodies = model.geom_bodyid[pairs]
    return sum((min(x, y), max(x, y)) not in excluded for x, y in bodies.tolist())


def _reproduces(spec: TaskSpec, scan: Scan) -> bool:
    """Whether the scan model gives the task's model's reaching point, the poses of the
    geoms it tests and their contacts, to the bit, at its state and on random poses of
    the action joints there (in contact or not)."""
    model, data, scan_data = spec.model, mujoco.MjData(spec.model), new_data(scan)
    rng = np.random.default_rng(0)
    tested = np.flatnonzero(scan.pairs.any(axis=1))
    states = np.repeat(scan.qpos[None], _SAMPLES, axis=0)
    states[1:, spec.action_qpos] = rng.uniform(spec.action.low, spec.action.high, (_SAMPLES - 1, spec.action.ndim))
    for state in states:
        views = []
        for m, d in ((model, data), (scan.model, scan_data)):
            d.qpos[:] = state
            try:
                mujoco.mj_kinematics(m, d)
                mujoco.mj_collision(m, d)
            except mujoco.FatalError:  # what MuJoCo refuses here, the kernels must never meet
                return False
            geoms = d.contact.geom[: d.ncon]
            contacts = geoms[scan.pairs[geoms[:, 0], geoms[:, 1]]]
            views.append((point_view(spec, d), d.geom_xpos[tested], d.geom_xmat[tested], contacts))
        if not all(np.array_equal(a, b) for a, b in zip(*views)):
            return False
    return True
