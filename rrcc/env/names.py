"""How rrcc names a model's elements to people, and reads those names back.

Models from other packages leave many elements unnamed (the collision geoms of
metaworld's Sawyer, of the Franka kitchen, an ``<equality>`` weld). rrcc prints
such an element by where it is, and a task file may name it so:

- a geom: its name, or ``body/geom#k``, the k-th geom (from 0) of its body;
- a body: its name, or ``body#k`` (its id);
- an equality constraint: its name, or ``equality#k`` (its index in the model).

``check``, ``render`` and the recordings print these labels; ``[obstacles] geoms``
and ``[motion] disable_equality`` accept them.
"""

from __future__ import annotations

import fnmatch

import mujoco
import numpy as np


def geom_label(model: mujoco.MjModel, geom: int) -> str:
    """A geom's name, or ``body/geom#k`` (k counted from 0 within its body) for an unnamed one."""
    name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, int(geom))
    if name:
        return name
    body = int(model.geom_bodyid[geom])
    return f"{body_label(model, body)}/geom#{int(geom) - int(model.body_geomadr[body])}"


def body_label(model: mujoco.MjModel, body: int) -> str:
    """A body's name, or ``body#k`` (its id) for an unnamed one."""
    return mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, int(body)) or f"body#{int(body)}"


def equality_label(model: mujoco.MjModel, eq: int) -> str:
    """An equality constraint's name, or ``equality#k`` (its index) for an unnamed one."""
    return mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_EQUALITY, int(eq)) or f"equality#{int(eq)}"


def geom_labels(model: mujoco.MjModel) -> list[str]:
    """``geom_label`` of every geom, in id order."""
    return [geom_label(model, g) for g in range(model.ngeom)]


def matching(labels: list[str], pattern: str) -> np.ndarray:
    """The indices of the labels that ``pattern`` (a label or an fnmatch pattern) matches."""
    return np.array([i for i, label in enumerate(labels) if fnmatch.fnmatchcase(label, pattern)], dtype=np.int64)


def listing(labels, most: int = 8) -> str:
    """Labels as one comma-separated phrase, the first ``most`` of them and how many more."""
    labels = list(labels)
    more = f" and {len(labels) - most} more" if len(labels) > most else ""
    return ", ".join(labels[:most]) + more
