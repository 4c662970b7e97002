"""Builders of the paper's two MJCF models.

Both tasks live in the same arena: the unit square 0 <= x, y <= 1 in a
horizontal plane (z up), walled on four sides, with convex polygon obstacles
extruded into prisms and a non-colliding box marking the goal region
(docs/paper.md, tasks 1 and 2). Every element is named systematically so that
Python reads the model by name only: ``link_i``, ``joint_i``, ``servo_i``,
``tip``, ``wall_*``, ``obstacle_*``, ``goal``.

The builders write MJCF text rather than going through ``MjSpec.to_xml``:
that writer rounds every number to six digits (the ±0.75π limits would become
±2.35619) and writes compiled mesh offsets, while this text keeps angles in
degrees (±135, exact) and is meant to be read. ``rrcc make-arm --links N`` and
``rrcc make-rod`` print these models; ``models/`` holds their output, and a
test keeps the two equal.
"""

from __future__ import annotations

from collections.abc import Sequence

Point = tuple[float, float]

ARM_LENGTH = 0.6
ARM_ROOT = (0.75, 0.5)
ARM_LIMIT_DEG = 135.0  # 0.75π
ROD_LENGTH = 0.4
LINK_RADIUS = 0.01

ARM_OBSTACLES: tuple[tuple[Point, ...], ...] = (
    ((0.8, 0.0), (0.8, 0.2), (1.0, 0.3), (1.0, 0.0)),
    ((0.0, 0.45), (0.55, 0.45), (0.55, 0.55), (0.0, 0.55)),
)
ARM_GOAL = ((0.3, 0.8), (0.5, 0.9))

ROD_OBSTACLES: tuple[tuple[Point, ...], ...] = (
    ((1.0, 0.1), (0.5, 0.4), (1.0, 0.4)),
    ((0.4, 0.0), (0.5, 0.25), (0.8, 0.0)),
    ((0.0, 0.5), (0.25, 0.35), (0.25, 0.3), (0.0, 0.1)),
    ((0.0, 1.0), (0.3, 0.8), (0.35, 0.55), (0.0, 0.9)),
)
ROD_GOAL = ((0.8, 0.6), (0.9, 0.7))

_HALF_HEIGHT = 0.05  # walls and obstacles are prisms of this half-height about z = 0
_WALL = 0.05


def make_arm(links: int) -> str:
    """MJCF of the planar ``links``-link arm of task 2: equal capsules totalling
    0.6, root at (0.75, 0.5), hinges limited to ±0.75π, a position servo each."""
    if isinstance(links, bool) or not isinstance(links, int) or links < 2:
        raise ValueError(f"make_arm: expected an integer number of links >= 2, found {links!r}")
    length = ARM_LENGTH / links
    lim = _f(ARM_LIMIT_DEG)
    bodies, close = [], []
    for i in range(1, links + 1):
        pad = "  " * (i + 2)
        pos = "0 0 0" if i == 1 else f"{_f(length)} 0 0"
        bodies.append(
            f'{pad}<body name="link_{i}" pos="{pos}">\n'
            f'{pad}  <joint name="joint_{i}" class="arm_joint"/>\n'
            f'{pad}  <geom name="link_{i}" class="robot" fromto="0 0 0 {_f(length)} 0 0"/>\n'
        )
        close.append(f"{pad}</body>\n")
    tip_pad = "  " * (links + 3)
    bodies.append(f'{tip_pad}<site name="tip" class="point" pos="{_f(length)} 0 0"/>\n')
    servos = "".join(
        f'    <position name="servo_{i}" class="arm_servo" joint="joint_{i}"/>\n' for i in range(1, links + 1)
    )
    # The armature (rotor inertia) outweighs the links' own inertia (at most ~0.03 about
    # joint 1) and every servo has the same kv/kp (a 0.04 s lag behind a ramp), so the
    # joints lag alike and a dynamic motion stays close to the straight line of the
    # kinematic one: with kp=2, kv=0.2 and armature 0.002 the two modes agreed on the
    # outcome of only 61% of random arm8 decisions, now on 99%.
    defaults = (
        f'    <default class="arm_joint">\n'
        f'      <joint type="hinge" axis="0 0 1" range="-{lim} {lim}" damping="0.02" armature="0.05"/>\n'
        f"    </default>\n"
        f'    <default class="arm_servo">\n'
        f'      <position kp="150" kv="6" inheritrange="1"/>\n'
        f"    </default>\n"
    )
    robot = (
        f'    <body name="base" pos="{_f(ARM_ROOT[0])} {_f(ARM_ROOT[1])} 0">\n'
        f'      <geom name="base" type="cylinder" size="0.02 0.01" contype="0" conaffinity="0" '
        f'group="1" rgba="0.2 0.2 0.2 1"/>\n' + "".join(bodies) + "".join(reversed(close)) + "    </body>\n"
    )
    # Capsules of LINK_RADIUS would overlap their neighbours' neighbours once a link is
    # shorter than 4 radii (arm32: 1.9 cm links), a self-collision in the straight start pose.
    radius = min(LINK_RADIUS, length / 4)
    return _document(f"arm{links}", defaults, ARM_OBSTACLES, ARM_GOAL, robot, servos, radius=radius)


def make_rod_maze() -> str:
    """MJCF of the rod in the maze of task 1: a capsule of length 0.4 whose centre
    slides in x and y over [0, 1] and which turns about z through θ in [0, π]."""
    half = _f(ROD_LENGTH / 2)
    defaults = '    <default class="rod_joint">\n      <joint damping="0.05" armature="0.01"/>\n    </default>\n'
    robot = (
        '    <body name="rod">\n'
        '      <joint name="joint_x" class="rod_joint" type="slide" axis="1 0 0" range="0 1"/>\n'
        '      <joint name="joint_y" class="rod_joint" type="slide" axis="0 1 0" range="0 1"/>\n'
        '      <joint name="joint_theta" class="rod_joint" type="hinge" axis="0 0 1" range="0 180"/>\n'
        f'      <geom name="rod" class="robot" fromto="-{half} 0 0 {half} 0 0"/>\n'
        '      <site name="centre" class="point"/>\n'
        "    </body>\n"
    )
    servos = (
        '    <position name="servo_x" joint="joint_x" kp="20" kv="2" inheritrange="1"/>\n'
        '    <position name="servo_y" joint="joint_y" kp="20" kv="2" inheritrange="1"/>\n'
        '    <position name="servo_theta" joint="joint_theta" kp="2" kv="0.2" inheritrange="1"/>\n'
    )
    return _document("rod_maze", defaults, ROD_OBSTACLES, ROD_GOAL, robot, servos)


def _obstacle_meshes(obstacles: Sequence[Sequence[Point]]) -> tuple[list[str], list[str]]:
    """The convex prisms of the obstacles: their mesh assets and their geoms."""
    h = _HALF_HEIGHT
    meshes, geoms = [], []
    for i, polygon in enumerate(obstacles, start=1):
        cx, cy = _centroid(polygon)
        # Vertices about the area centroid, where MuJoCo puts a mesh's frame anyway.
        vertices = " ".join(f"{_f(x - cx)} {_f(y - cy)} {_f(z)}" for x, y in polygon for z in (-h, h))
        meshes.append(f'    <mesh name="obstacle_{i}" vertex="{vertices}"/>\n')
        geoms.append(
            f'    <geom name="obstacle_{i}" class="obstacle" type="mesh" mesh="obstacle_{i}" '
            f'pos="{_f(cx)} {_f(cy)} 0"/>\n'
        )
    return meshes, geoms


def _walls() -> str:
    """The four walls around the unit square, as box geoms."""
    h, t = _HALF_HEIGHT, _WALL
    walls = [
        ("wall_left", (-t / 2, 0.5), (t / 2, 0.5 + t)),
        ("wall_right", (1 + t / 2, 0.5), (t / 2, 0.5 + t)),
        ("wall_bottom", (0.5, -t / 2), (0.5 + t, t / 2)),
        ("wall_top", (0.5, 1 + t / 2), (0.5 + t, t / 2)),
    ]
    return "".join(
        f'    <geom name="{n}" class="obstacle" type="box" pos="{_f(x)} {_f(y)} 0" size="{_f(sx)} {_f(sy)} {_f(h)}"/>\n'
        for n, (x, y), (sx, sy) in walls
    )


def _document(
    name: str,
    defaults: str,
    obstacles: Sequence[Sequence[Point]],
    goal: tuple[Point, Point],
    robot: str,
    servos: str,
    *,
    radius: float = LINK_RADIUS,
) -> str:
    h = _HALF_HEIGHT
    meshes, geoms = _obstacle_meshes(obstacles)
    wall_geoms = _walls()
    (x0, y0), (x1, y1) = goal
    return (
        f'<mujoco model="{name}">\n'
        "  <!-- Written by rrcc.env.mjcf; edit the builder, not this file. -->\n"
        '  <compiler angle="degree" autolimits="true"/>\n'
        "  <!-- A horizontal plane: gravity does no work on these joints. -->\n"
        '  <option timestep="0.002" gravity="0 0 0" integrator="implicitfast"/>\n'
        "  <default>\n"
        f'    <default class="robot">\n'
        f'      <geom type="capsule" size="{_f(radius)}" rgba="0.85 0.45 0.15 1"/>\n'
        "    </default>\n"
        '    <default class="point">\n'
        '      <site size="0.012" rgba="0.1 0.1 0.9 1"/>\n'
        "    </default>\n"
        '    <default class="obstacle">\n'
        '      <geom rgba="0.45 0.45 0.5 1"/>\n'
        "    </default>\n"
        f"{defaults}"
        "  </default>\n"
        "  <asset>\n"
        f"{''.join(meshes)}"
        "  </asset>\n"
        "  <worldbody>\n"
        '    <light name="light" pos="0.5 0.5 2" dir="0 0 -1"/>\n'
        f'    <geom name="floor" type="plane" pos="0.5 0.5 {_f(-h)}" size="0.6 0.6 0.01" contype="0" '
        'conaffinity="0" group="1" rgba="0.95 0.95 0.92 1"/>\n'
        f"{wall_geoms}{''.join(geoms)}"
        f'    <geom name="goal" type="box" pos="{_f((x0 + x1) / 2)} {_f((y0 + y1) / 2)} 0" '
        f'size="{_f((x1 - x0) / 2)} {_f((y1 - y0) / 2)} {_f(h)}" contype="0" conaffinity="0" '
        'group="2" rgba="0.2 0.8 0.3 0.35"/>\n'
        f"{robot}"
        "  </worldbody>\n"
        "  <actuator>\n"
        f"{servos}"
        "  </actuator>\n"
        "</mujoco>\n"
    )


def _centroid(polygon: Sequence[Point]) -> Point:
    """Area centroid of a simple polygon (shoelace formula)."""
    area = cx = cy = 0.0
    for (x0, y0), (x1, y1) in zip(polygon, [*polygon[1:], polygon[0]]):
        cross = x0 * y1 - x1 * y0
        area += cross
        cx += (x0 + x1) * cross
        cy += (y0 + y1) * cross
    return cx / (3 * area), cy / (3 * area)


def _f(x: float) -> str:
    """A number as short as it can be written without losing precision."""
    text = repr(round(float(x), 12))
    return text[:-2] if text.endswith(".0") else text
