"""Stage 3 of the import, the transforms: each node's SOD matrix (a rotation and a position)
and what it carries down to its vertices and children (scale, shear, mirror, in a file
without the contract), the exact matrices of the contract while they agree with the glTF,
and every node's world matrix in the glTF frame (what skins are posed by)."""

from __future__ import annotations

import math
from typing import Any, cast

import numpy as np

from ...semantics.scene import matrix34
from ..contract import agrees, decompose, Key
from ..document import FLOAT32_MAX, GltfImportError, fail
from .state import IDENTITY, ImportState, NodeOut
from .readers import ONE3, UNIT_Q, ZERO3, extras_of, hint_f32s

POSED = 1e-5
"""How near a node's TRS must be to its animation's first key to count as Blender's posed copy
of it: Blender evaluates its curves in float32 and changes axes, which moves a value by up to
about 2e-6 (Zjemyard's ``cube2``: 1.7e-6 in a translation of 0.007)."""
FLIP3 = np.diag([-1.0, 1.0, 1.0])
FLIP_X = np.array([-1.0, 1.0, 1.0])


def read(st: ImportState) -> None:
    """Fill each node's matrix and carried part (parents first) and the folded children's maps
    (the world matrices skins need are made on demand: :func:`world_of`)."""
    r = st.doc
    st.first_keys = animation_first_keys(st)
    gns = []
    for out in st.outs:
        assert out.gltf is not None  # the hierarchy makes a node per glTF node; splits come later
        gns.append(r.item("nodes", out.gltf))
    known = Locals(gns)
    agreeing = agreeing_hints(gns, known) if st.contract is not None else {}
    for k, (out, gn) in enumerate(zip(st.outs, gns)):
        g = out.gltf
        assert g is not None
        if out.mesh_at is not None and out.mesh_at != g:  # a folded child: its transform into the vertices
            st.affine[g] = local(st, r.item("nodes", out.mesh_at), f"nodes[{out.mesh_at}]")[0]
        parent_g = st.parent_of.get(g)
        parent = st.outs[st.index_of[parent_g]] if parent_g is not None and parent_g in st.index_of else None
        exact = agreeing.get(k)
        if exact is not None:  # what transform() finds first for it: the exact matrix agrees with the TRS
            out.node.local_transform, out.carried = exact, IDENTITY
            continue
        out.node.local_transform, out.carried = transform(st, g, gn, f"nodes[{g}]", extras_of(gn), parent, known.of(k))


def world_of(st: ImportState, g: int) -> np.ndarray:
    """The world matrix of glTF node ``g`` in the glTF frame (4x4 for column vectors), as the
    default scene places it (remembered in ``st.world``)."""
    chain = []
    at: int | None = g
    while at is not None and at not in st.world:
        chain.append(at)
        at = st.parent_of.get(at)
    above = st.world[at] if at is not None else np.eye(4)
    for node in reversed(chain):
        _, _, linear, translation = local(st, st.doc.item("nodes", node), f"nodes[{node}]")
        m = np.eye(4)
        m[:3, :3], m[:3, 3] = linear, translation
        above = st.world[node] = above @ m
    return above


def animation_first_keys(st: ImportState) -> dict[int, dict[str, np.ndarray]]:
    """Node -> path -> the value of its animation at the first key (the TRS parts only)."""
    r = st.doc
    out: dict[int, dict[str, np.ndarray]] = {}
    if st.contract is None:
        return out
    for a in range(len(r.items("animations"))):
        anim = r.item("animations", a)
        samplers: list = anim["samplers"] if isinstance(anim.get("samplers"), list) else []
        channels: list = anim["channels"] if isinstance(anim.get("channels"), list) else []
        for ch in channels:
            target = ch.get("target") if isinstance(ch, dict) else None
            s = ch.get("sampler") if isinstance(ch, dict) else None
            if not isinstance(target, dict) or type(s) is not int or not 0 <= s < len(samplers):
                continue  # animations() names what is wrong
            node, path, sampler = target.get("node"), target.get("path"), samplers[s]
            if type(node) is not int or path not in ("translation", "rotation", "scale") \
                    or not isinstance(sampler, dict) or type(sampler.get("output")) is not int:
                continue
            try:
                values = r.accessor(sampler["output"], f"animations[{a}].samplers[{s}].output")
            except GltfImportError:
                continue
            at = 1 if sampler.get("interpolation") == "CUBICSPLINE" and len(values) > 1 else 0
            out.setdefault(node, {})[path] = values[at].astype(np.float64)
    return out


def transform(st: ImportState, g: int, gn: dict, where: str, extras: dict,
              parent: NodeOut | None, known: Local | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The SOD MATRIX34 (float32) of a node and what it carries down (see :class:`NodeOut`);
    ``known``: :func:`local` of the node where :class:`Locals` made it."""
    sod, trs, linear, translation = local(st, gn, where) if known is None else known
    carried_above = parent.carried if parent is not None else IDENTITY
    if st.contract is not None:
        exact = hint_f32s(extras.get(Key.MATRIX), 12)
        exact16 = hint_f32s(extras.get(Key.MATRIX), 16) if exact is None else None
        if exact16 is not None:  # the 16 FLOATs of the oldest files: their MATRIX34 is checked
            exact = matrix34(exact16).reshape(12)
            st.matrix16[g] = exact16.reshape(4, 4)
        if exact is not None and matrix_agrees(exact.reshape(4, 3), trs, sod, st.first_keys.get(g, {})):
            return exact.reshape(4, 3), IDENTITY
        st.matrix16.pop(g, None)
        if (exact is not None and "mesh" in gn and not st.children_of.get(g) and g not in st.first_keys
                and np.isfinite(exact).all()):
            # a tool rescaled the mesh into its node (quantize: a uniform scale and a
            # translation, the mesh's origin moved): keep the matrix, the vertices take the
            # difference. A move alone is an edit of the node, and an animated node's keys
            # would not follow vertices.
            base = affine4(exact.reshape(4, 3))
            singular = abs(np.linalg.det(base[:3, :3])) < 1e-12  # a hint no edit could leave (flat axes)
            difference = affine4(sod) @ np.linalg.inv(base) if not singular else np.full((4, 4), np.nan)
            part = difference[:3, :3]
            c = part[0, 0]
            if (not singular and abs(c - 1) > 1e-6
                    and np.allclose(part, c * np.eye(3), atol=1e-6 * max(1.0, abs(c)))):
                st.affine[g] = difference[:, :3]
                if exact16 is not None:
                    st.matrix16[g] = exact16.reshape(4, 4)
                return exact.reshape(4, 3), IDENTITY
        if carried_above is IDENTITY or np.array_equal(carried_above, IDENTITY):
            if not (np.abs(sod) <= FLOAT32_MAX).all():
                raise fail(where, "the transform is not finite (in float32)")
            return sod.astype("<f4"), IDENTITY
    return baked(st, sod, trs, carried_above, where)


Local = tuple[np.ndarray, Any, np.ndarray, np.ndarray]
"""What :func:`local` gives: the SOD-frame MATRIX34, the TRS (or ``None``), the glTF-frame 3x3
and translation."""
_PARTS = (("translation", 3, ZERO3), ("rotation", 4, UNIT_Q), ("scale", 3, ONE3))


_FLOATS = {float}


def _plain(value: Any, n: int) -> bool:
    """Whether ``value`` may be what :meth:`~sodschema.gltf.document.Document.numbers` takes at
    once, a list of ``n`` numbers within the float32 range: a list of ``n`` floats (their range
    is checked for all nodes at once, by :class:`Locals`) or of numbers in range."""
    if type(value) is not list or len(value) != n:
        return False
    if set(map(type, value)) == _FLOATS:
        return True
    return all((type(v) is float or type(v) is int) and -FLOAT32_MAX <= v <= FLOAT32_MAX for v in value)


class Locals:
    """:func:`local` of every node given as a TRS of plain numbers, made for all of them at once,
    the same floats as one by one (the same operations in the same order, element by element;
    the frame change is a product with one non-zero term per element, so its order of
    summation cannot change a bit). :meth:`of` gives a node's; ``None`` for any other node,
    which :func:`local` reads (and names what is wrong)."""

    def __init__(self, gns: list[dict]) -> None:
        self.gns = gns
        taken = []
        for k, gn in enumerate(gns):  # (the three parts written out: this runs for every node)
            if "matrix" in gn:
                continue
            if "translation" in gn and not _plain(gn["translation"], 3):
                continue
            if "rotation" in gn and not _plain(gn["rotation"], 4):
                continue
            if "scale" in gn and not _plain(gn["scale"], 3):
                continue
            taken.append(k)
        t, q, s = (np.array([gns[k][key] if key in gns[k] else default for k in taken], dtype=np.float64).reshape(-1, n)
                   for key, n, default in _PARTS)
        in_range = cast(list, ((np.abs(t) <= FLOAT32_MAX).all(axis=1) & (np.abs(q) <= FLOAT32_MAX).all(axis=1)
                               & (np.abs(s) <= FLOAT32_MAX).all(axis=1)).tolist())  # (NaN is not)
        self.row = {k: row for row, k in enumerate(taken) if in_range[row]}
        """Node -> its row of the arrays."""
        x, y, z, w = q.T
        with np.errstate(invalid="ignore", divide="ignore", over="ignore"):  # (the rows out of range are not taken)
            norm = np.sqrt(x * x + y * y + z * z + w * w)  # as rotation_of, element by element
            x, y, z, w = x / norm, y / norm, z / norm, w / norm
            rotation = np.empty((len(taken), 3, 3))
            rotation[:, 0, 0], rotation[:, 0, 1], rotation[:, 0, 2] = 1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)
            rotation[:, 1, 0], rotation[:, 1, 1], rotation[:, 1, 2] = 2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)
            rotation[:, 2, 0], rotation[:, 2, 1], rotation[:, 2, 2] = 2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)
            rotation[norm == 0] = np.eye(3)  # (and the rotation of UNIT_Q is the identity, bit for bit)
            self.linear = rotation * s[:, None, :]
            self.sod = np.empty((len(taken), 4, 3))
            self.sod[:, :3] = np.swapaxes(FLIP3 @ self.linear @ FLIP3, 1, 2)
            self.sod[:, 3] = t * FLIP_X
        self.trs = (t, q, s)

    def of(self, k: int) -> Local | None:
        """What :func:`local` gives for node ``k`` of the list, or ``None`` where it is not made here."""
        row = self.row.get(k)
        if row is None:
            return None
        gn = self.gns[k]
        trs = tuple(v[row] if key in gn else default for v, (key, _, default) in zip(self.trs, _PARTS))
        return self.sod[row], trs, self.linear[row], trs[0]


def agreeing_hints(gns: list[dict], known: Locals) -> dict[int, np.ndarray]:
    """Node -> its exact matrix hint (float32 MATRIX34), for the nodes whose hint is 12 floats
    within the float32 range (:func:`~.readers.hint_f32s` at once) that agree with the TRS
    ``known`` made (what :func:`transform` takes first), checked for all of them at once."""
    taken, hints, rows = [], [], []
    for k, gn in enumerate(gns):
        row = known.row.get(k)
        extras = gn.get("extras") if row is not None else None
        hint = extras.get(Key.MATRIX) if type(extras) is dict else None
        if type(hint) is list and len(hint) == 12 and set(map(type, hint)) == _FLOATS:
            taken.append(k)
            hints.append(hint)
            rows.append(row)
    if not taken:
        return {}
    given = np.array(hints, dtype=np.float64).reshape(-1, 4, 3)
    in_range = np.flatnonzero((np.abs(given) <= FLOAT32_MAX).all(axis=(1, 2)))  # (NaN is not)
    exact = given[in_range].astype("<f4")  # as hint_f32s: each Python float made a float32
    sod = known.sod[np.array(rows, dtype=np.intp)[in_range]]
    wide = exact.astype(np.float64)
    ok = (np.isfinite(exact).all(axis=(1, 2))
          & (np.abs(sod - wide) <= 1e-6 * np.maximum(1.0, np.abs(wide))).all(axis=(1, 2))).tolist()
    return {taken[at]: exact[i].copy() for i, at in enumerate(in_range.tolist()) if ok[i]}


def local(st: ImportState, gn: dict, where: str) -> Local:
    """A node's own transform: the SOD-frame MATRIX34 (float64), its TRS (or None for a
    ``matrix``), and the glTF-frame 3x3 and translation."""
    r = st.doc
    if "matrix" in gn:
        matrix = r.numbers(gn, "matrix", 16, where + ".matrix")
        assert matrix is not None  # "matrix" is in the node
        m = matrix.reshape(4, 4).T  # column-major
        if not np.allclose(m[3], [0, 0, 0, 1]):
            raise fail(where + ".matrix", "not an affine transform (last row is not 0 0 0 1)")
        linear, translation = m[:3, :3], m[:3, 3]
        trs = None
    else:
        t = r.numbers(gn, "translation", 3, where + ".translation", ZERO3)
        q = r.numbers(gn, "rotation", 4, where + ".rotation", UNIT_Q)
        s = r.numbers(gn, "scale", 3, where + ".scale", ONE3)
        linear = (IDENTITY if q is UNIT_Q else rotation_of(q)) * s
        translation = t
        trs = (t, q, s)
    sod = np.empty((4, 3))  # rows: right, up, front, position, in the SOD frame (X mirrored)
    sod[:3] = (FLIP3 @ linear @ FLIP3).T  # (a product, not a change of signs: its zeros are +0.0)
    sod[3] = translation * FLIP_X
    return sod, trs, linear, translation


def baked(st: ImportState, sod: np.ndarray, trs: Any, carried_above: np.ndarray, where: str) -> tuple[np.ndarray, np.ndarray]:
    """The rotation and position of ``sod`` after what is carried from above, and what this
    node carries down (scale, shear, mirror)."""
    if carried_above is IDENTITY and trs is not None and (trs[2] is ONE3 or bool((trs[2] == 1).all())):
        return sod.astype("<f4"), IDENTITY  # no scale here or above: nothing to bake
    # bake: for row vectors a point maps to its parent as p @ L + t, and the parent's carried
    # part K follows, (p @ L + t) @ K; keep the rotation of L @ K, carry the rest down
    lin = sod[:3] @ carried_above
    pos = sod[3] @ carried_above
    u, _, vt = np.linalg.svd(lin)
    rotation = u @ vt  # the polar decomposition: lin = carried @ rotation, carried symmetric
    if np.linalg.det(rotation) < 0:  # a mirror: carry a reflection too, the one leaving least rotation
        options = [(np.eye(3) - 2 * np.outer(u[:, k], u[:, k])) @ rotation for k in range(3)]
        rotation = max(options, key=np.trace)
    carried = lin @ rotation.T
    if not (np.isfinite(rotation).all() and (np.abs(pos) <= FLOAT32_MAX).all()):
        raise fail(where, "the transform is not finite (in float32)")
    if not np.allclose(carried, np.eye(3), atol=1e-6):
        own = sod[:3]
        if not np.allclose(own @ own.T, np.eye(3), atol=1e-6):  # said once, where it starts, not at every node below
            st.notes.append(f"{where}: scale, shear or mirror of the transform baked into the vertices of it and the nodes below")
    else:
        carried = IDENTITY
    return np.vstack([rotation, pos]).astype("<f4"), carried


def matrix_agrees(exact: np.ndarray, trs: Any, sod: np.ndarray, first: dict[str, np.ndarray]) -> bool:
    """Whether the exact matrix hint agrees with the node's TRS or matrix (``sod``: the node's
    transform as a SOD-frame MATRIX34, :func:`local`); a TRS part that an animation drives may
    instead equal the animation's first key (Blender writes that)."""
    if not np.isfinite(exact).all():
        return trs is not None and agrees(trs[0], 0) and agrees(trs[1], [0, 0, 0, 1]) and agrees(trs[2], 1)
    if agrees(sod, exact):
        return True
    if trs is None:
        return False
    t, q, s, _ = decompose(exact)
    if np.dot(q[0], trs[1]) < 0:
        q = -q
    # the export leaves out a part that is close to its default: the glTF then holds the default
    defaults = (np.zeros(3), np.array([0.0, 0, 0, 1]), np.ones(3))
    return all(agrees(given, wanted[0]) or (np.allclose(wanted[0], default) and agrees(given, default))
               or (path in first and (agrees(given, first[path], POSED) or agrees(-given, first[path], POSED)))
               for given, wanted, default, path in zip(trs, (t, q, s), defaults, ("translation", "rotation", "scale")))


def affine4(m: np.ndarray) -> np.ndarray:
    """A MATRIX34 as a 4x4 for row vectors."""
    out = np.eye(4)
    out[:, :3] = m
    return out


def rotation_of(q: np.ndarray) -> np.ndarray:
    """The 3x3 rotation of one quaternion (x y z w), normalised; plain floats, for speed."""
    x, y, z, w = map(float, q.tolist())  # the same floats, without a numpy scalar each
    norm = math.sqrt(x * x + y * y + z * z + w * w)
    if norm == 0:
        return np.eye(3)
    x, y, z, w = x / norm, y / norm, z / norm, w / norm
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])
