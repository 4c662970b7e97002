"""The model's geoms as rerun archetypes: fixed geoms one by one, robot geoms grouped by kind."""

from __future__ import annotations

import dataclasses
import warnings

import mujoco
import numpy as np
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
