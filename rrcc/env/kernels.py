"""Compiled macro-motions: a whole decision's physics steps in one call from Python.

The decision loop of ``rrcc.env.environment`` spends most of its time in MuJoCo when the
per-step work between MuJoCo's calls (setting a qpos row, filtering the contacts,
the goal test) is compiled too. Here numba calls MuJoCo's C functions
(``mj_kinematics``, ``mj_collision``, ``mj_step1``, ``mj_step2``) through their
addresses in the ``libmujoco`` shared library that the mujoco wheel ships and its
bindings have already loaded, so the model and data are the bindings' own.

Two numbers that MuJoCo's Python bindings do not expose as arrays are read from
mjData's memory: ``ncon`` and the ``contact`` pointer. Their byte offsets in
mjData are not assumed from a header but found at start-up (``layout``): ``ncon``
by writing distinctive values through the bindings and finding the one word that
changes with them, the pointer as the word holding the address of the contacts'
array as the bindings show it, and the per-contact stride and ``geom`` offset
from the bindings' own numpy views. ``available`` then checks every reading
against the bindings on states with and without contacts. Written against
mujoco 4.1.0 (mjData as of that release); if any of it fails on another release,
``available()`` is False and ``rrcc.env.environment`` runs its pure-Python loop, which
is also the reference these kernels are tested against, decision for decision.

A motion kernel takes its targets and one record, ``Motion``: the handles of the
model and data (an int64 array of named slots), the action joints' table
(``JOINTS``), the goal box and the collision table of ``rrcc.env.physics.Queries``,
the settings (``LIMITS``) and the arrays it writes. A kinematic motion on a real
scene first computes its states on the task's scan model (``rrcc.env.scan``) and
on the task's own model only where the scan finds an end.
"""

from __future__ import annotations

import ctypes
import enum
import functools
import glob
import os
from typing import NamedTuple

import mujoco
import numba
import numpy as np
from llvmlite import ir
from numba import types
from numba.extending import intrinsic

from rrcc.env.physics import Queries, in_box
from rrcc.env.scan import Scan
from rrcc.env.taskfile import TaskSpec

# Slots of the handle array passed to every kernel (int64 addresses and sizes).
(
    KINEMATICS,
    COLLISION,
    STEP1,
    STEP2,
    FORWARD,
    MODEL,
    DATA,
    NCON,
    CONTACT,
    GEOM,
    STRIDE,
    MAXCON,
    QPOS,
    QVEL,
    ACT,
    CTRL,
    POINT,
    NQ,
    NV,
    NA,
    NU,
) = range(21)


class Ending(enum.IntEnum):
    """How a compiled motion ended (the second value it returns)."""

    GOING = 0
    """Not yet: no contact that counts and the point outside the goal."""
    RAN_OUT = 1
    GOAL = 2
    COLLIDED = 3
    ARRIVED = 4
    UNREADABLE = 5
    """ncon beyond what MjData's arena can hold (a bug: ``available`` checked the layout)."""


JOINTS = np.dtype(
    [
        ("adr", np.int64),
        ("dof", np.int64),
        ("servo", np.int64),
        ("low", np.float64),
        ("high", np.float64),
        ("step", np.float64),
    ]
)
"""A motion's table of its action joints, one row each: qpos address, dof address, the
servo driving it, the action box (low, high) and its largest step per physics step."""
LIMITS = np.dtype(
    [
        ("max_steps", np.int64),
        ("backoff", np.float64),
        ("settle_velocity", np.float64),
        ("tolerance", np.float64),
        ("scanning", np.bool_),
    ]
)
"""A motion's settings (``rrcc.config.Motion``; backoff 0 for ``collision = "stop"``), and
whether its kinematic states are scanned on a scan model first (``rrcc.env.scan``)."""


class Motion(NamedTuple):
    """Everything a compiled motion reads and writes but its targets, built once per
    environment (``DecisionEnvironment``)."""

    mj: np.ndarray
    """The handles of the task's model and data (``handles``)."""
    joints: np.ndarray
    """(n,) JOINTS."""
    goal: np.ndarray
    """The goal box, for ``rrcc.env.physics.in_box`` (``Queries.goal``)."""
    pairs: np.ndarray
    """(ngeom, ngeom) bool: the pairs whose contact ends a motion (``Queries.pairs``)."""
    limits: np.ndarray
    """(1,) LIMITS."""
    traj: np.ndarray
    """(max_steps + 2, nq) out: the motion's states."""
    hits: np.ndarray
    """(contacts MjData can hold, 2) int32 out: the geom pairs of the contacts that ended it."""
    # The scan model (``rrcc.env.scan.Scan``), the task's own model when there is none (one
    # record, not a record in a record: numba's dispatch of each named tuple costs ~1.5 us).
    scan_mj: np.ndarray
    """The handles of the scan model and its data."""
    scan_pairs: np.ndarray
    """(ngeom, ngeom) bool: the pairs it tests."""
    scan_qpos: np.ndarray
    """The state it assumes at the qpos addresses ``scan_fixed`` (all but the moving joints')."""
    scan_fixed: np.ndarray


def motion(
    spec: TaskSpec, mj: np.ndarray, queries: Queries, scan: Scan | None = None, scan_mj: np.ndarray | None = None
) -> Motion:
    """The Motion of a task's compiled motions on the model and data of handles ``mj``,
    kinematic motions scanning on ``scan``, whose model and data have handles ``scan_mj``
    (None: no scan)."""
    joints = np.zeros(spec.action.ndim, dtype=JOINTS)
    joints["adr"], joints["dof"], joints["servo"] = spec.action_qpos, spec.action_dof, spec.servos
    joints["low"], joints["high"], joints["step"] = spec.action.low, spec.action.high, spec.joint_step
    settings = spec.motion
    limits = np.zeros(1, dtype=LIMITS)
    limits[0] = (
        settings.max_steps,
        settings.backoff if settings.collision == "backoff" else 0.0,
        settings.settle_velocity,
        settings.tolerance,
        scan is not None,
    )
    traj = np.empty((settings.max_steps + 2, spec.model.nq))
    hits = np.empty((int(mj[MAXCON]), 2), dtype=np.int32)
    tables = {"mj": mj, "joints": joints, "goal": queries.goal, "pairs": queries.pairs, "limits": limits}
    tables |= {"traj": traj, "hits": hits}
    if scan is None:  # never read (limits.scanning is False)
        none = {"scan_qpos": np.zeros(0), "scan_fixed": np.zeros(0, dtype=np.int64)}
        return Motion(**tables, scan_mj=mj, scan_pairs=queries.pairs, **none)
    return Motion(**tables, scan_mj=scan_mj, scan_pairs=scan.pairs, scan_qpos=scan.qpos, scan_fixed=scan.fixed)


_PROBE = """<mujoco><worldbody>
  <geom name="floor" type="plane" size="2 2 .1"/>
  <body name="a" pos="0 0 .05"><freejoint/><geom name="ga" type="sphere" size=".1"/></body>
  <body name="b" pos=".15 0 .05"><freejoint/><geom name="gb" type="sphere" size=".1"/></body>
</worldbody></mujoco>"""


@intrinsic
def _call(typingctx, fn, model, data):
    """fn(model, data) for a C function ``void fn(const mjModel*, mjData*)`` at address fn."""
    sig = types.void(types.int64, types.int64, types.int64)

    def codegen(context, builder, signature, args):
        address = ir.IntType(8).as_pointer()
        fnty = ir.FunctionType(ir.VoidType(), [address, address])
        target = builder.inttoptr(args[0], fnty.as_pointer())
        builder.call(target, [builder.inttoptr(args[1], address), builder.inttoptr(args[2], address)])
        return context.get_dummy_value()

    return sig, codegen


@intrinsic
def _doubles(typingctx, address):
    """The address as a pointer to float64 (for numba.carray)."""
    sig = types.CPointer(types.float64)(types.int64)

    def codegen(context, builder, signature, args):
        return builder.inttoptr(args[0], ir.DoubleType().as_pointer())

    return sig, codegen


@intrinsic
def _int32_at(typingctx, address):
    sig = types.int32(types.int64)

    def codegen(context, builder, signature, args):
        return builder.load(builder.inttoptr(args[0], ir.IntType(32).as_pointer()))

    return sig, codegen


@intrinsic
def _int64_at(typingctx, address):
    sig = types.int64(types.int64)

    def codegen(context, builder, signature, args):
        return builder.load(builder.inttoptr(args[0], ir.IntType(64).as_pointer()))

    return sig, codegen


@numba.njit(cache=True)
def call(mj: np.ndarray, slot: int) -> None:
    """One MuJoCo function of the handles (slot KINEMATICS, COLLISION, STEP1, STEP2 or
    FORWARD) on their model and data: MuJoCo's own cost, with no binding in between
    (``benchmarks/bench_physics.py`` times the motions against it)."""
    _call(mj[slot], mj[MODEL], mj[DATA])


@numba.njit(cache=True)
def contact_count(mj: np.ndarray) -> int:
    """mjData.ncon, as read from its memory."""
    return _int32_at(mj[NCON])


@numba.njit(cache=True)
def contact_geom(mj: np.ndarray, i: int, side: int) -> int:
    """mjData.contact[i].geom[side], as read from its memory."""
    return _int32_at(_int64_at(mj[CONTACT]) + mj[GEOM] + i * mj[STRIDE] + 4 * side)


@numba.njit(cache=True)
def _collides(mj: np.ndarray, pairs: np.ndarray) -> int:
    """1 if a current contact's geom pair is marked in ``pairs`` (Physics.collisions's
    table), 0 if none is, -1 if ncon is beyond what MjData's arena can hold."""
    ncon = _int32_at(mj[NCON])
    if ncon == 0:
        return 0
    if ncon < 0 or ncon > mj[MAXCON]:
        return -1
    base = _int64_at(mj[CONTACT]) + mj[GEOM]
    for i in range(ncon):
        at = base + i * mj[STRIDE]
        if pairs[_int32_at(at), _int32_at(at + 4)]:
            return 1
    return 0


@numba.njit(cache=True)
def _record_hits(mj: np.ndarray, pairs: np.ndarray, hits: np.ndarray) -> int:
    """Write the geom pairs of the current contacts marked in ``pairs`` to ``hits`` (in
    MuJoCo's order, as Physics.collisions returns them); their count."""
    base, count = _int64_at(mj[CONTACT]) + mj[GEOM], 0
    for i in range(_int32_at(mj[NCON])):
        at = base + i * mj[STRIDE]
        g1, g2 = _int32_at(at), _int32_at(at + 4)
        if pairs[g1, g2]:
            hits[count, 0], hits[count, 1] = g1, g2
            count += 1
    return count


@numba.njit(cache=True)
def _views(mj: np.ndarray):
    """MjData's qpos, qvel and ctrl."""
    return (
        numba.carray(_doubles(mj[QPOS]), mj[NQ]),
        numba.carray(_doubles(mj[QVEL]), mj[NV]),
        numba.carray(_doubles(mj[CTRL]), mj[NU]),
    )


@numba.njit(cache=True)
def _put(mj: np.ndarray, row: np.ndarray) -> None:
    """qpos = row, then its kinematics and contacts."""
    numba.carray(_doubles(mj[QPOS]), mj[NQ])[:] = row
    _call(mj[KINEMATICS], mj[MODEL], mj[DATA])
    _call(mj[COLLISION], mj[MODEL], mj[DATA])


@numba.njit(cache=True)
def _ended(mj, pairs, goal, hits):
    """After kinematics and contacts: (COLLIDED, hits recorded), (GOAL, 0), (UNREADABLE,
    0) or (GOING, 0); the goal test is ``in_box`` of the reaching point."""
    hit = _collides(mj, pairs)
    if hit > 0:
        return Ending.COLLIDED, _record_hits(mj, pairs, hits)
    if hit < 0:
        return Ending.UNREADABLE, 0
    if in_box(numba.carray(_doubles(mj[POINT]), 3), goal):
        return Ending.GOAL, 0
    return Ending.GOING, 0


@numba.njit(cache=True)
def _scan_holds(motion: Motion, start: np.ndarray) -> bool:
    """Whether a motion from ``start`` may scan: start holds the scan model's state."""
    for adr in motion.scan_fixed:  # noqa: SIM110 (a plain loop: numba's nopython mode)
        if start[adr] != motion.scan_qpos[adr]:
            return False
    return True


@numba.njit(cache=True)
def _scan_ends(scan: np.ndarray, pairs: np.ndarray, goal: np.ndarray, row: np.ndarray) -> bool:
    """Whether the scan model (handles ``scan``) finds a contact of ``pairs``, or the point
    in the goal, at ``row``."""
    _put(scan, row)
    return _collides(scan, pairs) != 0 or in_box(numba.carray(_doubles(scan[POINT]), 3), goal)


@numba.njit(cache=True)
def _line(qpos: np.ndarray, joints: np.ndarray, targets: np.ndarray):
    """The motion's joint-space line from ``qpos``: (delta, n), n the physics steps it
    takes at the joints' speeds (DecisionEnvironment._steps_for)."""
    delta = np.empty(targets.size)
    most = 0.0
    for i in range(targets.size):
        delta[i] = targets[i] - qpos[joints[i].adr]
        ratio = abs(delta[i]) / joints[i].step
        if i == 0 or ratio > most:
            most = ratio
    return delta, int(np.ceil(most - 1e-9))


@numba.njit(cache=True)
def kinematic_motion(motion: Motion, targets: np.ndarray):
    """The kinematic macro-motion: qpos set to start + (k / n) delta on the action joints
    for k = 1, 2, ..., kinematics and contacts at each, until a contact that counts, the
    point in the goal, the targets or ``max_steps``; then the robot at rest where it
    ended (``put_back`` after a collision). When scanning, the scan model computes the
    states and the task's model those where the scan finds an end, and the last.
    motion.traj gets the start and each row put (after a collision, where it rests in
    row k + 1). Returns (k, how, hits found): the last row put, and COLLIDED, GOAL,
    ARRIVED, RAN_OUT or UNREADABLE."""
    mj, joints, limits, traj = motion.mj, motion.joints, motion.limits[0], motion.traj
    qpos, qvel, ctrl = _views(mj)
    delta, n = _line(qpos, joints, targets)
    steps, divisor = min(n, limits.max_steps), max(n, 1)
    traj[0] = qpos
    scanning = limits.scanning and _scan_holds(motion, traj[0])
    k, how, found = 0, Ending.GOING, 0
    for k in range(1, steps + 1):  # the same float operations as the numpy of the Python loop
        traj[k] = traj[0]
        for i in range(targets.size):
            adr = joints[i].adr
            traj[k, adr] = traj[0, adr] + (k / divisor) * delta[i]
        if scanning and k < steps and not _scan_ends(motion.scan_mj, motion.scan_pairs, motion.goal, traj[k]):
            continue
        _put(mj, traj[k])
        how, found = _ended(mj, motion.pairs, motion.goal, motion.hits)
        if how != Ending.GOING:
            break
    if how == Ending.COLLIDED:
        put_back(motion, targets, k)
        return k, how, found
    qvel[:] = 0.0
    for i in range(targets.size):
        ctrl[joints[i].servo] = qpos[joints[i].adr]
    return k, how if how != Ending.GOING else Ending.ARRIVED if steps == n else Ending.RAN_OUT, found


@numba.njit(cache=True)
def dynamic_motion(motion: Motion, targets: np.ndarray):
    """The dynamic macro-motion: the servos track start + delta (k / n) for k = 1 .. n,
    then hold ``targets``; each physics step is mj_step1 (kinematics and contacts of
    the state reached), the tests in DecisionEnvironment's order, the control, then
    mj_step2. motion.traj[k] is the state after step k. Returns (k, how, hits found) as
    ``kinematic_motion``, RAN_OUT after ``max_steps``; the robot is left where it is
    (the caller checks for divergence, then calls ``put_back`` after a collision)."""
    mj, joints, limits, traj = motion.mj, motion.joints, motion.limits[0], motion.traj
    qpos, qvel, ctrl = _views(mj)
    delta, n = _line(qpos, joints, targets)
    n = max(n, 1)
    traj[0] = qpos
    for k in range(limits.max_steps + 1):
        _call(mj[STEP1], mj[MODEL], mj[DATA])
        if k > 0:
            how, found = _ended(mj, motion.pairs, motion.goal, motion.hits)
            if how != Ending.GOING:
                return k, how, found
            if k >= n and _settled(qpos, qvel, joints, targets, limits.settle_velocity, limits.tolerance):
                return k, Ending.ARRIVED, 0
        if k == limits.max_steps:
            break
        for i in range(targets.size):
            adr = joints[i].adr
            ctrl[joints[i].servo] = traj[0, adr] + delta[i] * ((k + 1) / n) if k < n else targets[i]
        _call(mj[STEP2], mj[MODEL], mj[DATA])
        traj[k + 1] = qpos
    return limits.max_steps, Ending.RAN_OUT, 0


@numba.njit(cache=True)
def _settled(qpos, qvel, joints, targets, settle_velocity, tolerance) -> bool:
    for i in range(targets.size):
        if not abs(qvel[joints[i].dof]) <= settle_velocity:
            return False
    for i in range(targets.size):  # noqa: SIM110 (a plain loop: numba's nopython mode)
        if not abs(qpos[joints[i].adr] - targets[i]) <= tolerance:
            return False
    return True


@numba.njit(cache=True)
def put_back(motion: Motion, targets: np.ndarray, k: int) -> None:
    """After a collision at row k: traj[k + 1] = where the robot rests, and MjData put
    there at rest (mj_forward). DecisionEnvironment._backed_off's float operations in
    its order: ``backoff`` back along the motion's line from traj[k - 1], measured on
    the joint that moves most, less where the action box ends first; traj[k - 1]
    itself if that state is in contact (or backoff is 0)."""
    mj, joints, traj, backoff = motion.mj, motion.joints, motion.traj, motion.limits[0].backoff
    qpos, qvel, ctrl = _views(mj)
    traj[k + 1] = traj[k - 1]
    largest = 0.0
    for i in range(targets.size):
        largest = max(largest, abs(targets[i] - traj[0, joints[i].adr]))
    if backoff != 0.0 and largest != 0.0:
        distance = backoff
        for i in range(targets.size):
            d, q = targets[i] - traj[0, joints[i].adr], traj[k - 1, joints[i].adr]
            if d != 0.0:
                limit = (q - joints[i].low if d > 0 else joints[i].high - q) * largest / abs(d)
                if limit < distance:  # Python's min(distance, limit)
                    distance = limit
        distance = distance if not distance < 0.0 else 0.0  # Python's max(distance, 0.0)
        for i in range(targets.size):
            adr = joints[i].adr
            traj[k + 1, adr] = traj[k - 1, adr] - distance / largest * (targets[i] - traj[0, adr])
        _put(mj, traj[k + 1])
        if _collides(mj, motion.pairs) != 0:
            traj[k + 1] = traj[k - 1]
    qpos[:] = traj[k + 1]
    qvel[:] = 0.0
    if mj[NA]:
        numba.carray(_doubles(mj[ACT]), mj[NA])[:] = 0.0
    for i in range(targets.size):
        ctrl[joints[i].servo] = traj[k + 1, joints[i].adr]
    _call(mj[FORWARD], mj[MODEL], mj[DATA])


def _library() -> ctypes.CDLL | None:
    """The libmujoco that the bindings loaded (dlopen of the same file shares it)."""
    folder = os.path.dirname(mujoco.__file__)
    found = sorted(
        path
        for pattern in ("libmujoco.so*", "libmujoco*.dylib", "mujoco.dll")
        for path in glob.glob(os.path.join(folder, pattern))
    )
    if not found:
        return None
    lib = ctypes.CDLL(found[0])
    lib.mj_version.restype = ctypes.c_int
    return lib if lib.mj_version() == mujoco.mj_version() else None


def _address(view: np.ndarray) -> int:
    return view.__array_interface__["data"][0]


def _ncon_offset(data: mujoco.MjData, span: int) -> int | None:
    """The byte offset of ncon in mjData: the one int32 among the first ``span`` bytes
    that follows values written through the bindings."""
    words = np.ctypeslib.as_array((ctypes.c_int32 * (span // 4)).from_address(data._address))
    saved, found = data.ncon, None
    for value in (0x5A17C3, 0x31E4A9):
        data.ncon = value
        at = set(np.flatnonzero(words == value).tolist())
        found = at if found is None else found & at
    data.ncon = saved
    return 4 * found.pop() if found is not None and len(found) == 1 else None


@functools.cache
def layout() -> dict[str, int] | None:
    """Function addresses and the mjData offsets the kernels read, found on a probe
    model; None if any of it cannot be found (another MuJoCo release)."""
    lib = _library()
    if lib is None:
        return None
    model = mujoco.MjModel.from_xml_string(_PROBE)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    if data.ncon < 2:
        return None
    geom, dist = _address(data.contact.geom), _address(data.contact.dist)
    stride = data.contact.geom.strides[0]
    span = _address(data.energy) - data._address  # ncon and the contact pointer lie near here
    ncon = _ncon_offset(data, span)
    # mjContact starts with ``dist`` (mujoco 4.1): the contact pointer holds its address.
    words = np.ctypeslib.as_array((ctypes.c_uint64 * (span // 8 + 256)).from_address(data._address))
    pointer = np.flatnonzero(words == np.uint64(dist))
    if ncon is None or len(pointer) == 0 or not 0 < geom - dist < stride:
        return None
    functions = {
        name: ctypes.cast(getattr(lib, name), ctypes.c_void_p).value
        for name in ("mj_kinematics", "mj_collision", "mj_step1", "mj_step2", "mj_forward")
    }
    return {**functions, "ncon": ncon, "contact": 8 * int(pointer[0]), "geom": geom - dist, "stride": stride}


def handles(model: mujoco.MjModel, data: mujoco.MjData, point: np.ndarray) -> np.ndarray | None:
    """The int64 handle array of the kernels for this model and data, ``point`` the
    reaching point's (x, y, z) view into MjData (None: no layout found)."""
    found = layout()
    if found is None:
        return None
    mj = np.zeros(21, dtype=np.int64)
    for slot, name in (
        (KINEMATICS, "mj_kinematics"),
        (COLLISION, "mj_collision"),
        (STEP1, "mj_step1"),
        (STEP2, "mj_step2"),
        (FORWARD, "mj_forward"),
    ):
        mj[slot] = found[name]
    mj[MODEL], mj[DATA] = model._address, data._address
    mj[NCON], mj[CONTACT] = data._address + found["ncon"], data._address + found["contact"]
    mj[GEOM], mj[STRIDE], mj[MAXCON] = found["geom"], found["stride"], data.narena // found["stride"]
    for slot, view in ((QPOS, data.qpos), (QVEL, data.qvel), (ACT, data.act), (CTRL, data.ctrl), (POINT, point)):
        mj[slot] = _address(view)  # MuJoCo never reallocates MjData's arrays
    mj[NQ], mj[NV], mj[NA], mj[NU] = model.nq, model.nv, model.na, model.nu
    return mj


def _agrees(model: mujoco.MjModel, data: mujoco.MjData) -> bool:
    """Whether the kernels read ncon and every contact's geom pair as the bindings do."""
    mj = handles(model, data, data.xpos[1])
    if mj is None or contact_count(mj) != data.ncon:
        return False
    return all(contact_geom(mj, i, s) == data.contact.geom[i, s] for i in range(data.ncon) for s in (0, 1))


@functools.cache
def available() -> bool:
    """Whether the compiled motions can run here: the layout was found and reads
    right on probe states with no, one and several contacts, after kinematics and
    contacts called through the kernels' own path and after full steps."""
    if layout() is None:
        return False
    model = mujoco.MjModel.from_xml_string(_PROBE)
    data = mujoco.MjData(model)
    mj = handles(model, data, data.xpos[1])
    checks, counts = [], set()
    for height, apart in ((0.05, 0.15), (0.5, 0.15), (0.5, 1.0), (0.09, 0.15)):
        data.qpos[[2, 9]], data.qpos[7] = height, apart  # 3, 1, 0, 3 contacts
        _kinematics_and_contacts(mj)
        checks.append(_agrees(model, data))
        counts.add(data.ncon)
        mujoco.mj_step(model, data)
        mujoco.mj_step1(model, data)
        checks.append(_agrees(model, data))
    return all(checks) and len(counts) >= 3


@numba.njit(cache=True)
def _kinematics_and_contacts(mj: np.ndarray) -> None:
    _call(mj[KINEMATICS], mj[MODEL], mj[DATA])
    _call(mj[COLLISION], mj[MODEL], mj[DATA])
