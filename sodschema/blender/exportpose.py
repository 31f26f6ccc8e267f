"""The export's transforms: what the scene's poses are against what the import recorded.

Part by part (:data:`~sodschema.blender.fingerprint.POSE`), :class:`Poses` tells whether an
object's transform is still the one the import made (then the node keeps the file's matrix, bit
for bit) or was edited (then it is written from Blender, rigid, with what the format's matrix
cannot hold baked into the mesh); it keeps each object's world matrix and its rest (its keyed
properties at the import's values) for the meshes and keyframes written after it.
"""

from __future__ import annotations

import json
from typing import Any

import numpy as np
from mathutils import Euler, Matrix, Quaternion, Vector

from sodschema.base.errors import SodError
from sodschema.format.model import Node
from sodschema.blender.exportstate import ExportState, key
from sodschema.blender.fingerprint import POSE, action_print, basis_print, keyed_curves, pose_record
from sodschema.blender.frame import blender_matrix, to_sod_matrix

__all__ = ["Poses", "inverse", "earlier_key_values"]


class Poses:
    """Each written object's transform, world and rest, decided once."""

    def __init__(self, state: ExportState) -> None:
        self.state = state
        self.scene = state.scene
        self.world: dict[int, np.ndarray] = {}
        self.exact: dict[int, bool] = {}
        self.scales_dropped: list[str] = []
        self._transforms: dict[int, np.ndarray | None] = {}
        self._rests: dict[int, np.ndarray] = {}

    def unscaled(self, o: Any) -> None:
        """Record an object without a mesh whose world in Blender holds a scale or shear its
        node's matrix does not: the format's matrix is a rotation and a position, and a writer
        puts a scale into vertices, of which this node has none."""
        if self.exact.get(key(o), False):
            return
        residual = inverse(self.world[key(o)]) @ self.rest_world(o)
        if not np.allclose(residual[:3, :3], np.eye(3), atol=1e-5):
            self.scales_dropped.append(o.name)

    def parent_world(self, o: Any) -> np.ndarray:
        parent = o.parent if o.parent is not None and key(o.parent) in self.state.exported else None
        if parent is None:
            return np.eye(4)
        if key(parent) not in self.world:
            self.transform(parent, self.state.stored.nodes[parent.sod.index] if key(parent) in self.state.known and self.state.stored else None)
        return self.world[key(parent)]

    def transform(self, o: Any, stored_node: Node | None) -> np.ndarray | None:
        """The node's local transform where Blender's differs from the file's (else ``None``);
        records the node's world in Blender's frame."""
        if key(o) in self.world:
            return self._transforms.get(key(o))
        parent_world = self.parent_world(o)
        parent = o.parent if o.parent is not None and key(o.parent) in self.state.exported else None
        parent_exact = parent is None or self.exact.get(key(parent), False)
        p = o.sod
        same_parent = stored_node is not None and (
            (parent is None and p.parent_was == -1) or (parent is not None and self.state.known.get(key(parent)) == p.parent_was))
        untouched = stored_node is not None and same_parent and self.pose_kept(o)
        if untouched and not parent_exact and not self.state.carries_mesh(o, stored_node):
            # the parent changed: a node without a mesh (no vertices to take what a scale of the
            # parent does to it) keeps the file's matrix only while Blender's world is the file's
            assert stored_node is not None
            world = parent_world @ blender_matrix(stored_node.local_transform)
            rest = self.rest_world(o)
            untouched = bool(np.allclose(world, rest, atol=1e-6 * max(1.0, float(np.abs(rest[:3, 3]).max()))))
        result = None
        if untouched:
            assert stored_node is not None
            local = blender_matrix(stored_node.local_transform)
            self.exact[key(o)] = parent_exact
        else:
            blender = self.rest_world(o)
            local = np.linalg.inv(parent_world) @ _rigid(blender)
            if stored_node is not None:
                # a scale, shear or mirror of the file's matrix stays in it (it is the file's); a
                # change of it goes into the vertices, as a scale made in Blender does
                file_local = blender_matrix(stored_node.local_transform)
                kept = inverse(_rigid(file_local)) @ file_local
                if not np.allclose(kept, np.eye(4), atol=1e-6):
                    full = inverse(parent_world) @ blender
                    rigid = _rigid(full)
                    local = full if np.allclose(inverse(rigid) @ full, kept, atol=1e-5) else rigid @ kept
            rows = to_sod_matrix(local).astype("<f4")
            if stored_node is not None:
                # a row the edit left as it was (a move leaves the rotation) keeps the file's bits
                old = np.asarray(stored_node.local_transform, dtype="<f4")
                for r in range(4):
                    near = np.abs(rows[r].astype(np.float64) - old[r, :3]) <= 1e-6 * max(1.0, float(np.abs(old[r, :3]).max()))
                    if np.all(near):
                        rows[r] = old[r, :3]
                if old.size == 16:
                    full = old.copy()
                    full[:, :3] = rows
                    rows = full
            result = rows
            self.exact[key(o)] = False
        self.world[key(o)] = parent_world @ local
        self._transforms[key(o)] = result
        return result

    def pose_kept(self, o: Any) -> bool:
        """Whether the object's transform is as the import made it: every property it is made of
        (:data:`~sodschema.blender.fingerprint.POSE`) holds the import's value, or is driven by
        keyframes (then the animation channel holds it). An empty action drives nothing, so it
        proves nothing; a keyed property that holds neither the import's value nor its keyframes'
        was changed without a key, which the file cannot hold (its channel would undo it)."""
        p = o.sod
        if not p.pose:  # kept by an older add-on: the whole basis as the import made it
            return basis_print(o) == p.basis_print or bool(keyed_curves(o)) and action_print(o) == p.action_print
        was = json.loads(p.pose)
        now = pose_record(o)
        if any(now[k] != was[k] for k in ("rotation_mode", "parent_type", "parent_inverse")):
            return False
        keyed = keyed_curves(o)
        frame = float(self.scene.frame_current)
        kept = True
        for path, size in POSE:
            for axis in range(size):
                value, old = now["values"][path][axis], was["values"][path][axis]
                if value == old:
                    continue
                fc = keyed.get((path, axis))
                if fc is None:
                    kept = False
                    continue
                given = float(fc.evaluate(frame))
                if abs(given - value) > 1e-5 * max(1.0, abs(given)) and action_print(o) == p.action_print:
                    raise SodError(f"object {o.name!r}: its {path}[{axis}] is {value:g} at frame {frame:g}, not "
                                   f"{given:g} as its keyframes give: a change to an animated property without a "
                                   "keyframe cannot be written (the node's animation channel sets it); insert a "
                                   "keyframe or undo the change")
        return kept

    def rest_world(self, o: Any) -> np.ndarray:
        """The object's world matrix with its keyframed properties (and its parents') at the
        values the import gave them: the node's transform is its rest, the animation channel
        holds the animation. Without keyframes, Blender's world matrix."""
        if key(o) not in self._rests:
            keyed = keyed_curves(o)
            values = None
            if keyed and o.sod.pose:
                was = json.loads(o.sod.pose)["values"]
                now = pose_record(o)["values"]
                values = {path: [was[path][a] if (path, a) in keyed else now[path][a] for a in range(size)]
                          for path, size in POSE}
            self._rests[key(o)] = self.world_with(o, values)
        return self._rests[key(o)]

    def world_with(self, o: Any, values: dict[str, list[float]] | None) -> np.ndarray:
        """The object's world matrix were its :data:`~sodschema.blender.fingerprint.POSE`
        properties ``values`` (``None``: as they are), its parents at rest. Made from the
        parent chain's bases, which Blender keeps up to date even where it does not evaluate
        the object (in a hidden collection, as the import puts the other levels of detail);
        an object with constraints, or parented to a bone or vertices, as Blender evaluated it."""
        now = pose_record(o)["values"] if values is not None else None
        changed = values is not None and values != now
        if o.constraints or o.parent_type != "OBJECT":
            world = np.array(o.matrix_world, dtype=np.float64)
            parent = o.parent
            if parent is not None:
                above = self.rest_world(parent)
                blender = np.array(parent.matrix_world, dtype=np.float64)
                if not np.array_equal(above, blender):
                    world = above @ inverse(blender) @ world
            if changed:
                assert values is not None and now is not None
                world = world @ inverse(_basis(now, o.rotation_mode)) @ _basis(values, o.rotation_mode)
            return world
        above = self.rest_world(o.parent) if o.parent is not None else np.eye(4)
        if changed:
            assert values is not None
            basis = _basis(values, o.rotation_mode)
        else:
            basis = np.array(o.matrix_basis, dtype=np.float64)
        return above @ np.array(o.matrix_parent_inverse, dtype=np.float64) @ basis




def _basis(values: dict[str, list[float]], mode: str) -> np.ndarray:
    """The ``matrix_basis`` Blender makes of these :data:`~sodschema.blender.fingerprint.POSE`
    values in rotation ``mode``."""
    v = values
    loc = Vector(v["location"]) + Vector(v["delta_location"])
    if mode == "QUATERNION":
        rot = (Quaternion(v["rotation_quaternion"]).normalized() @ Quaternion(v["delta_rotation_quaternion"]).normalized()).to_matrix()
    elif mode == "AXIS_ANGLE":
        angle, *axis = v["rotation_axis_angle"]
        rot = Matrix.Rotation(angle, 3, Vector(axis)) if any(axis) else Matrix.Identity(3)
    else:
        rot = Euler(v["rotation_euler"], mode).to_matrix() @ Euler(v["delta_rotation_euler"], mode).to_matrix()
    scale = [a * b for a, b in zip(v["scale"], v["delta_scale"])]
    return np.array(Matrix.LocRotScale(loc, rot, scale), dtype=np.float64)


def earlier_key_values(key: np.ndarray) -> np.ndarray:
    """A matrix key as the add-on's earlier imports keyed it (Blender's own split of the
    matrix, in float32; :func:`~sodschema.blender.frame.key_values` splits it in float64, which
    differs in the last bits for two keys of three of the real files): a scene imported then and
    saved still keeps its keys exactly."""
    position, rotation, size = Matrix(blender_matrix(key).tolist()).decompose()
    return np.array([*position, *rotation, *size], dtype=np.float32)


def inverse(m: np.ndarray) -> np.ndarray:
    """``m``'s inverse; the pseudo-inverse where a zero scale makes it singular."""
    try:
        return np.linalg.inv(m)
    except np.linalg.LinAlgError:
        return np.linalg.pinv(m)


def _rigid(world: np.ndarray) -> np.ndarray:
    """``world`` without scale or shear: its rotation (the nearest, by the polar decomposition)
    and translation. What it leaves out is baked into the mesh."""
    u, _, vt = np.linalg.svd(world[:3, :3])
    r = u @ vt
    if np.linalg.det(r) < 0:
        u[:, -1] = -u[:, -1]
        r = u @ vt
    out = np.eye(4)
    out[:3, :3] = r
    out[:3, 3] = world[:3, 3]
    return out


