"""The model's geoms as rerun archetypes: fixed geoms one by one, robot geoms grouped by kind; trail
strips as columns; names of the joint positions."""

from __future__ import annotations

import dataclasses
import warnings

import mujoco
import numpy as np
import pyarrow as pa
import rerun as rr

_GEOM = mujoco.mjtGeom


def rgba8(values) -> np.ndarray:
    """Colours in 0..1 (..., 3 or 4) as rerun's 0..255 bytes."""
    return np.round(np.clip(np.asarray(values, dtype=np.float64), 0, 1) * 255).astype(np.uint8)


def xyzw(wxyz: np.ndarray) -> np.ndarray:
    """Quaternions from MuJoCo's order (w, x, y, z) to rerun's (x, y, z, w)."""
    return np.asarray(wxyz)[..., [1, 2, 3, 0]]


def geom_shape(model: mujoco.MjModel, geom: int, rgba) -> rr.AsComponents | None:
    """The geom as a rerun archetype in the geom's own frame; None for planes, height fields, SDFs."""
    kind, size = int(model.geom_type[geom]), model.geom_size[geom]
    colour = rgba8(rgba)
    if kind == _GEOM.mjGEOM_BOX:
        return rr.Boxes3D(half_sizes=[size], colors=[colour], fill_mode="solid")
    if kind == _GEOM.mjGEOM_SPHERE:
        return rr.Ellipsoids3D(half_sizes=[[size[0]] * 3], colors=[colour], fill_mode="solid")
    if kind == _GEOM.mjGEOM_ELLIPSOID:
        return rr.Ellipsoids3D(half_sizes=[size], colors=[colour], fill_mode="solid")
    if kind == _GEOM.mjGEOM_CAPSULE:  # rerun's capsule starts at its origin and runs along +z
        return rr.Capsules3D(lengths=[2 * size[1]], radii=[size[0]], translations=[[0, 0, -size[1]]], colors=[colour])
    if kind == _GEOM.mjGEOM_CYLINDER:
        return rr.Cylinders3D(lengths=[2 * size[1]], radii=[size[0]], colors=[colour], fill_mode="solid")
    if kind == _GEOM.mjGEOM_MESH:
        mesh = int(model.geom_dataid[geom])
        vert = model.mesh_vert[model.mesh_vertadr[mesh] : model.mesh_vertadr[mesh] + model.mesh_vertnum[mesh]]
        face = model.mesh_face[model.mesh_faceadr[mesh] : model.mesh_faceadr[mesh] + model.mesh_facenum[mesh]]
        corners = vert[face].astype(np.float32)  # flat shading: each face its own three vertices
        normals = np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0])
        normals /= np.maximum(np.linalg.norm(normals, axis=1, keepdims=True), 1e-12)
        return rr.Mesh3D(
            vertex_positions=corners.reshape(-1, 3),
            triangle_indices=np.arange(3 * len(face), dtype=np.uint32).reshape(-1, 3),
            vertex_normals=np.repeat(normals, 3, axis=0),
            albedo_factor=colour,
        )
    return None


def geom_rgba(model: mujoco.MjModel, geom: int) -> np.ndarray:
    """The geom's colour (4,): its material's, else its own."""
    mat = int(model.geom_matid[geom])
    return model.mat_rgba[mat] if mat >= 0 else model.geom_rgba[geom]


@dataclasses.dataclass(frozen=True)
class Group:
    """Robot geoms of one kind drawn as the instances of one entity (or one mesh geom alone):
    one row per physics step carries every instance's pose, far smaller than one entity per geom."""

    entity: str
    columns: np.ndarray  # which of the robot geoms (indices into Kinematics.geoms)
    kind: int

    def shape(self, model: mujoco.MjModel, geoms: np.ndarray, names: list[str], rgba) -> rr.AsComponents:
        """The instances' shapes, colours and names (their poses come per row)."""
        g = geoms[self.columns]
        size = model.geom_size[g]
        colours = [rgba8(rgba if rgba is not None else geom_rgba(model, x)) for x in g]
        labels = [names[j] for j in self.columns]
        if self.kind == _GEOM.mjGEOM_CAPSULE:
            return rr.Capsules3D(
                lengths=2 * size[:, 1], radii=size[:, 0], colors=colours, labels=labels, show_labels=False
            )
        if self.kind == _GEOM.mjGEOM_CYLINDER:
            return rr.Cylinders3D(
                lengths=2 * size[:, 1],
                radii=size[:, 0],
                colors=colours,
                labels=labels,
                show_labels=False,
                fill_mode="solid",
            )
        if self.kind == _GEOM.mjGEOM_BOX:
            return rr.Boxes3D(half_sizes=size, colors=colours, labels=labels, show_labels=False, fill_mode="solid")
        if self.kind in (_GEOM.mjGEOM_SPHERE, _GEOM.mjGEOM_ELLIPSOID):
            half = np.where(self.kind == _GEOM.mjGEOM_SPHERE, size[:, :1], size)
            return rr.Ellipsoids3D(half_sizes=half, colors=colours, labels=labels, show_labels=False, fill_mode="solid")
        return geom_shape(model, int(g[0]), colours[0])  # a mesh

    def pose_columns(
        self, model: mujoco.MjModel, geoms: np.ndarray, xpos: np.ndarray, xmat: np.ndarray, quat: np.ndarray
    ) -> rr.ComponentColumnList:
        """Each row's instance poses from geom poses (rows, g, ...) of all robot geoms."""
        c = self.columns
        xpos, quat = xpos[:, c], xyzw(quat[:, c])
        rows, k = xpos.shape[:2]
        if self.kind == _GEOM.mjGEOM_MESH:
            return rr.Transform3D.columns(translation=xpos[:, 0], quaternion=quat[:, 0])
        if self.kind == _GEOM.mjGEOM_CAPSULE:  # rerun's capsule starts at its origin and runs along +z
            base = xpos - model.geom_size[geoms[c], 1][None, :, None] * xmat[:, c][..., 2]
            columns = rr.Capsules3D.columns(translations=base.reshape(-1, 3), quaternions=quat.reshape(-1, 4))
        else:
            kind = {int(_GEOM.mjGEOM_CYLINDER): rr.Cylinders3D, int(_GEOM.mjGEOM_BOX): rr.Boxes3D}.get(
                self.kind, rr.Ellipsoids3D
            )
            columns = kind.columns(centers=xpos.reshape(-1, 3), quaternions=quat.reshape(-1, 4))
        return columns.partition(np.full(rows, k))


def robot_groups(model: mujoco.MjModel, geoms: np.ndarray, names: list[str]) -> list[Group]:
    """The robot's geoms grouped by kind: capsules, boxes, ... as one entity each; meshes alone."""
    plural = {
        int(_GEOM.mjGEOM_CAPSULE): "capsules",
        int(_GEOM.mjGEOM_CYLINDER): "cylinders",
        int(_GEOM.mjGEOM_BOX): "boxes",
        int(_GEOM.mjGEOM_SPHERE): "spheres",
        int(_GEOM.mjGEOM_ELLIPSOID): "ellipsoids",
    }
    kinds = model.geom_type[geoms].astype(int)
    groups = [
        Group(name, np.flatnonzero(kinds == kind), kind) for kind, name in plural.items() if (kinds == kind).any()
    ]
    groups += [
        Group(names[j], np.array([j]), int(_GEOM.mjGEOM_MESH)) for j in np.flatnonzero(kinds == _GEOM.mjGEOM_MESH)
    ]
    skipped = [names[j] for j in range(len(geoms)) if kinds[j] not in plural and kinds[j] != _GEOM.mjGEOM_MESH]
    if skipped:
        warnings.warn(
            f"Recorder: robot geoms {', '.join(skipped)} are of a type rerun cannot draw; left out", stacklevel=3
        )
    return groups


class _Arrow:
    """An arrow array standing in for a rerun component batch (no per-element conversion)."""

    def __init__(self, array: pa.Array):
        self.array = array

    def as_arrow_array(self) -> pa.Array:
        return self.array


_VEC3_TYPE = pa.list_(pa.field("item", pa.float32(), nullable=False), 3)
_STRIP_TYPE = pa.list_(pa.field("item", _VEC3_TYPE, nullable=False))


def strip_columns(drawings: list[tuple]) -> list[rr.ComponentColumn]:
    """LineStrips3D columns (strips, colours, radii) for buffered trail drawings, one row each:
    built as arrow arrays directly, since rerun converts line strips one by one."""
    points = np.concatenate([d[1] for d in drawings]).astype(np.float32)
    lengths = np.concatenate([d[2] for d in drawings]).astype(np.int32)
    offsets = np.concatenate([[0], np.cumsum(lengths)]).astype(np.int32)
    inner = pa.FixedSizeListArray.from_arrays(points.ravel(), type=_VEC3_TYPE)
    strips = pa.ListArray.from_arrays(pa.array(offsets), inner, type=_STRIP_TYPE)
    colours = pa.array(np.concatenate([d[3] for d in drawings]).astype(np.uint32), pa.uint32())
    radii = pa.array(np.concatenate([d[4] for d in drawings]).astype(np.float32))
    per_row = [len(d[2]) for d in drawings]
    return [
        rr.ComponentColumn(rr.LineStrips3D.descriptor_strips(), _Arrow(strips), lengths=per_row),
        rr.ComponentColumn(rr.LineStrips3D.descriptor_colors(), _Arrow(colours), lengths=per_row),
        rr.ComponentColumn(rr.LineStrips3D.descriptor_radii(), _Arrow(radii), lengths=per_row),
    ]


def qpos_names(model: mujoco.MjModel) -> list[str]:
    """A name for each qpos entry: its joint's name (suffixed with the index for multi-entry joints)."""
    names = [f"qpos_{i}" for i in range(model.nq)]
    for j in range(model.njnt):
        name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, j) or f"joint_{j}"
        adr = int(model.jnt_qposadr[j])
        width = {int(mujoco.mjtJoint.mjJNT_FREE): 7, int(mujoco.mjtJoint.mjJNT_BALL): 4}.get(int(model.jnt_type[j]), 1)
        for i in range(width):
            names[adr + i] = name if width == 1 else f"{name}[{i}]"
    return names
