"""One glTF primitive read as the triangles a viewer shows, in the SOD frame: its positions
(morph targets at their default weights, a skin posed by its joints), the texture coordinates
its base colour reads (``texCoord``, ``KHR_texture_transform``), its triangles (strips and
fans made triangles, the winding kept under a mirror) and its material (:mod:`.materials`)."""

from __future__ import annotations

import dataclasses

import numpy as np

from ...base import words
from ..contract import INDEX_ATTRIBUTE
from ..document import (FLOAT32_MAX, LINE_STRIP, MODE_NAMES, TRIANGLE_FAN, TRIANGLE_STRIP, TRIANGLES, Document,
                        fail)
from .materials import material_of
from .state import IDENTITY, ImportState, Material, Part

MOST_VERTICES = 16 * 1024 * 1024
"""Most vertices one primitive may have (a bound on what this import reads), instances included."""
INSTANCING = "EXT_mesh_gpu_instancing"
_MIRROR_X = np.array([-1.0, 1.0, 1.0])


class Attributes:
    """A primitive's vertex attributes and indices: from its accessors, or decoded from its
    ``KHR_draco_mesh_compression`` buffer view (:meth:`~sodschema.gltf.document.Document.draco`)."""

    def __init__(self, doc: Document, prim: dict, where: str) -> None:
        self.doc, self.where = doc, where
        self.attributes: dict = doc.get(prim, "attributes", dict, where + ".attributes")
        self.prim = prim
        self.decoded = doc.draco(prim, where) if doc.draco_extension(prim, where) is not None else None

    def __contains__(self, name: str) -> bool:
        return name in self.attributes

    def get(self, name: str, *, normalised_ok: bool = True) -> np.ndarray:
        path = f"{self.where}.attributes.{name}"
        if self.decoded is not None and name in self.decoded:
            return self.decoded[name]
        return self.doc.accessor(self.doc.index(self.attributes, name, "accessors", path), path,
                                 normalised_ok=normalised_ok)

    def indices(self) -> np.ndarray | None:
        if self.decoded is not None and "indices" in self.decoded:
            return self.decoded["indices"]
        if "indices" not in self.prim:
            return None
        r, x_path = self.doc, self.where + ".indices"
        acc = r.index(self.prim, "indices", "accessors", x_path)
        idx = r.accessor(acc, x_path, normalised_ok=False)
        if idx.shape[1] != 1 or idx.dtype.kind != "u" or r.item("accessors", acc).get("normalized"):
            raise fail(x_path, "indices must be SCALAR unsigned bytes, shorts or ints")
        return idx.reshape(-1)


def primitive(st: ImportState, prim: dict, where: str, carried: np.ndarray, affine: np.ndarray | None,
              node: int | None = None, mesh: int | None = None) -> Part | None:
    """Primitive ``prim`` of glTF mesh ``mesh`` shown by glTF node ``node`` (``None``: a mesh no
    node shows), or ``None`` where it has no triangles."""
    r = st.doc
    if not isinstance(prim, dict):
        raise fail(where, "expected an object")
    mode = r.get(prim, "mode", int, where + ".mode", TRIANGLES)
    if mode not in MODE_NAMES:
        raise fail(where + ".mode", f"{mode} is not a glTF primitive mode")
    if mode <= LINE_STRIP:
        st.notes.append(f"{where}: {MODE_NAMES[mode]} dropped (SOD meshes are triangles)")
        return None
    attributes = Attributes(r, prim, where)
    a_path = where + ".attributes.POSITION"
    if "POSITION" not in attributes:
        raise fail(a_path, "missing")
    position = attributes.get("POSITION")
    if position.shape[1] != 3:
        raise fail(a_path, "POSITION must be VEC3")
    if position.dtype == np.dtype("<u4"):
        raise fail(a_path, "POSITION cannot be unsigned ints (floats, or bytes and shorts with KHR_mesh_quantization)")
    n = len(position)
    if n > MOST_VERTICES:
        raise fail(a_path, f"{n} vertices in one primitive is beyond what this import reads")
    position = position.astype(np.float64)
    if "targets" in prim:
        position = morphed(st, prim, position, where, node, mesh)
    if node is not None and "skin" in r.item("nodes", node):
        position = skinned(st, attributes, position, node, where)
    material = material_of(st, prim, where)
    uv = texcoords(st, attributes, material, n, where)
    if "COLOR_0" in attributes:
        material = coloured(st, vertex_colours(attributes, n, where), material, where)
    tris = triangles(st, attributes.indices(), n, mode, where)
    if not len(tris):
        return None
    if node is not None and INSTANCING in (r.get(r.item("nodes", node), "extensions", dict,
                                                 f"nodes[{node}].extensions", {}) or {}):
        position, tris, uv = instanced(st, node, position, tris, uv, where)
    sod_index = None
    if INDEX_ATTRIBUTE in attributes and len(position) == n:
        raw = attributes.get(INDEX_ATTRIBUTE)
        if raw.shape == (n, 2) and raw.dtype == np.dtype("<u2"):
            sod_index = raw.astype(np.int64)
    sod_pos = position * _MIRROR_X  # the export's mirror, undone
    if affine is not None:
        sod_pos = sod_pos @ affine[:3] + affine[3]
        if not (np.abs(sod_pos) <= FLOAT32_MAX).all():
            raise fail(a_path, "the node's transform takes these positions beyond float32")
        if np.linalg.det(affine[:3]) < 0:
            tris = tris[:, [0, 2, 1]]
    if carried is not IDENTITY:
        sod_pos = sod_pos @ carried
        if not (np.abs(sod_pos) <= FLOAT32_MAX).all():
            raise fail(a_path, "the node's scale takes these positions beyond float32")
        if np.linalg.det(carried) < 0:
            tris = tris[:, [0, 2, 1]]
    if not (np.abs(sod_pos) <= FLOAT32_MAX).all():
        raise fail(a_path, "positions beyond float32")
    return Part(where=where, positions=sod_pos.astype("<f4"), texcoords=uv, triangles=tris, sod_index=sod_index,
                material=material, key=material.key)


def triangles(st: ImportState, idx: np.ndarray | None, n: int, mode: int, where: str) -> np.ndarray:
    """The ``(t, 3)`` triangles of a primitive's indices (all vertices in order without them)."""
    if idx is None:
        idx = np.arange(n, dtype=np.int64)
    else:
        idx = idx.astype(np.int64)
        if len(idx) and int(idx.max()) >= n:
            raise fail(where + ".indices", f"index {int(idx.max())} is beyond the {words.count(n, 'vertex', 'vertices')}")
    if mode == TRIANGLES:
        return idx[: len(idx) - len(idx) % 3].reshape(-1, 3)
    if mode == TRIANGLE_STRIP:
        k = np.arange(max(0, len(idx) - 2))
        tris = np.stack([idx[k], idx[k + 1], idx[k + 2]], axis=1)
        odd = (k % 2) == 1
        tris[odd] = tris[odd][:, [1, 0, 2]]
    else:
        assert mode == TRIANGLE_FAN
        k = np.arange(1, max(1, len(idx) - 1))
        tris = np.stack([np.full(len(k), idx[0] if len(idx) else 0), idx[k], idx[k + 1]], axis=1)
    keep = (tris[:, 0] != tris[:, 1]) & (tris[:, 1] != tris[:, 2]) & (tris[:, 0] != tris[:, 2])
    st.notes.append(f"{where}: triangle {'strip' if mode == TRIANGLE_STRIP else 'fan'} made triangles")
    return tris[keep]


def texcoords(st: ImportState, attributes: Attributes, material: Material, n: int, where: str) -> np.ndarray | None:
    """The texture coordinates the base colour reads (``TEXCOORD_n``, through its
    ``KHR_texture_transform``), float32 ``(n, 2)``; ``None`` where the primitive has none."""
    name = f"TEXCOORD_{material.texcoord}"
    if name not in attributes:
        if material.texcoord and material.texture:
            st.notes.append(f"{where}: the base colour reads {name}, which the primitive does not have: "
                            "the texture is drawn with one corner of the picture")
        return None
    t_path = f"{where}.attributes.{name}"
    uv = attributes.get(name)
    if uv.shape != (n, 2):
        raise fail(t_path, f"{name} must be VEC2 with the {words.count(n, 'element')} of POSITION")
    if uv.dtype == np.dtype("<u4"):
        raise fail(t_path, f"{name} cannot be unsigned ints")
    if material.uv_transform is not None:
        m = material.uv_transform
        uv = uv.astype(np.float64) @ m[:2, :2].T + m[:2, 2]
        if not (np.abs(uv) <= FLOAT32_MAX).all():
            raise fail(t_path, "KHR_texture_transform takes these texture coordinates beyond float32")
    return uv.astype("<f4")


def morphed(st: ImportState, prim: dict, position: np.ndarray, where: str, node: int | None,
            mesh: int | None) -> np.ndarray:
    """``position`` with the morph targets at the default weights (the node's ``weights``, else
    the mesh's, else 0), as a viewer shows the default scene."""
    r = st.doc
    targets = r.get(prim, "targets", list, where + ".targets")
    weights = None
    for owner, table, at in ((node, "nodes", "nodes"), (mesh, "meshes", "meshes")):
        if weights is None and owner is not None:
            weights = r.numbers(r.item(table, owner), "weights", len(targets), f"{at}[{owner}].weights")
    if weights is None or not weights.any():
        st.notes.append(f"{where}: {words.count(len(targets), 'morph target')} at weight 0: the base shape kept")
        return position
    out = position.copy()
    for k, (target, w) in enumerate(zip(targets, weights)):
        tw = f"{where}.targets[{k}]"
        if not isinstance(target, dict):
            raise fail(tw, "expected an object")
        if w == 0 or "POSITION" not in target:
            continue
        path = tw + ".POSITION"
        delta = r.accessor(r.index(target, "POSITION", "accessors", path), path)
        if delta.shape != position.shape:
            raise fail(path, f"a morph target's POSITION must be VEC3 with the {len(position)} elements of POSITION")
        out += w * delta.astype(np.float64)
    st.notes.append(f"{where}: {words.count(len(targets), 'morph target')} applied at the default weights "
                    f"({', '.join(f'{w:g}' for w in weights)}); SOD has no morph targets")
    return out


def skinned(st: ImportState, attributes: Attributes, position: np.ndarray, node: int, where: str) -> np.ndarray:
    """``position`` posed by the node's skin as the default scene shows it: each vertex moved by
    its joints' world matrices times their inverse bind matrices, weighted, then expressed in
    the node's own frame (the SOD node keeps its transform)."""
    from .transforms import world_of

    r = st.doc
    gn = r.item("nodes", node)
    s = r.index(gn, "skin", "skins", f"nodes[{node}].skin")
    sw = f"skins[{s}]"
    skin = r.item("skins", s)
    joints = r.get(skin, "joints", list, sw + ".joints")
    if not joints:
        raise fail(sw + ".joints", "a skin has at least one joint")
    for k, j in enumerate(joints):
        if isinstance(j, bool) or not isinstance(j, int) or not 0 <= j < len(r.items("nodes")):
            raise fail(f"{sw}.joints[{k}]", f"{j!r} is not a node index")
    if "inverseBindMatrices" in skin:
        path = sw + ".inverseBindMatrices"
        ibm = r.accessor(r.index(skin, "inverseBindMatrices", "accessors", path), path)
        if ibm.shape != (len(joints), 16):
            raise fail(path, f"expected {words.count(len(joints), 'MAT4')}, one per joint")
        inverse_bind = ibm.astype(np.float64).reshape(-1, 4, 4).transpose(0, 2, 1)  # column-major
    else:
        inverse_bind = np.tile(np.eye(4), (len(joints), 1, 1))
    joint_matrices = np.stack([world_of(st, j) for j in joints]) @ inverse_bind
    n = len(position)
    homogeneous = np.hstack([position, np.ones((n, 1))])
    posed = np.zeros((n, 4))
    total = np.zeros(n)
    sets = 0
    while f"JOINTS_{sets}" in attributes and f"WEIGHTS_{sets}" in attributes:
        jw, ww = f"{where}.attributes.JOINTS_{sets}", f"{where}.attributes.WEIGHTS_{sets}"
        index = attributes.get(f"JOINTS_{sets}", normalised_ok=False)
        weight = attributes.get(f"WEIGHTS_{sets}").astype(np.float64)
        if index.shape != (n, 4) or index.dtype.kind != "u":
            raise fail(jw, f"JOINTS_{sets} must be VEC4 unsigned bytes or shorts with the {n} elements of POSITION")
        if weight.shape != (n, 4):
            raise fail(ww, f"WEIGHTS_{sets} must be VEC4 with the {n} elements of POSITION")
        if int(index.max(initial=0)) >= len(joints):
            raise fail(jw, f"joint {int(index.max())} is beyond the skin's {words.count(len(joints), 'joint')}")
        for c in range(4):
            w = weight[:, c]
            used = w != 0
            if used.any():
                m = joint_matrices[index[used, c].astype(np.int64)]
                posed[used] += w[used, None] * np.einsum("nij,nj->ni", m, homogeneous[used])
                total[used] += w[used]
        sets += 1
    if sets == 0:
        st.notes.append(f"{where}: the node's skin has no JOINTS_0 and WEIGHTS_0 here: the mesh left unposed")
        return position
    unweighted = total <= 0
    posed[~unweighted] /= total[~unweighted, None]  # weights should sum to 1; a tool's rounding is undone
    posed[unweighted] = homogeneous[unweighted]
    world = world_of(st, node)
    if abs(np.linalg.det(world[:3, :3])) < 1e-12:
        raise fail(f"nodes[{node}]", "a skinned node's world matrix is singular: its mesh cannot be placed")
    local = (np.linalg.inv(world) @ posed.T).T[:, :3]
    st.notes.append(f"{where}: posed by its skin's {words.count(len(joints), 'joint')} as the default scene "
                    "shows it, then the skin dropped (SOD has no skinning)")
    return local


def vertex_colours(attributes: Attributes, n: int, where: str) -> np.ndarray:
    """``COLOR_0`` as the specification allows it: VEC3 or VEC4 with the count of POSITION,
    floats or normalised unsigned bytes or shorts (read as fractions)."""
    c_path = f"{where}.attributes.COLOR_0"
    colours = attributes.get("COLOR_0")
    if colours.shape[0] != n or colours.shape[1] not in (3, 4):
        raise fail(c_path, f"COLOR_0 must be VEC3 or VEC4 with the {words.count(n, 'element')} of POSITION")
    if colours.dtype.kind != "f":
        raise fail(c_path, "COLOR_0 must be floats or normalised unsigned bytes or shorts")
    return colours


def coloured(st: ImportState, colours: np.ndarray, material: Material, where: str) -> Material:
    """What the game can hold of ``COLOR_0``: SOD has no vertex colours, so their mean (RGB)
    multiplies the material's diffuse colour, as a lighting material of its own; a note says
    so, and whether the colours varied (which the game cannot show)."""
    rgb = np.clip(colours[:, :3].astype(np.float64), 0.0, 1.0)  # colours are from 0 to 1 (integers normalised)
    mean = rgb.mean(axis=0)
    varied = float(np.max(np.abs(rgb - mean))) > 1 / 255
    base = material.colour if material.colour is not None else np.ones(4)
    colour = np.concatenate([base[:3] * mean, base[3:]])
    word = "{:02x}{:02x}{:02x}".format(*(int(round(float(c) * 255)) for c in np.clip(mean, 0, 1)))
    if np.allclose(mean, 1.0, atol=1 / 255):
        if varied:
            st.notes.append(f"{where}: vertex colours (COLOR_0) dropped: their mean is white, and SOD has no "
                            "vertex colours")
        return material
    lighting = f"{material.lighting}_{word}"
    st.notes.append(f"{where}: vertex colours (COLOR_0) " + (
        f"vary: their mean #{word} taken as the diffuse colour of lighting material {lighting!r} "
        "(SOD has no vertex colours)" if varied else
        f"are one colour #{word}: taken as the diffuse colour of lighting material {lighting!r}"))
    made = dataclasses.replace(material, lighting=lighting, colour=colour)
    st.used_lighting.setdefault(lighting, made)
    return made


def instanced(st: ImportState, node: int, position: np.ndarray, tris: np.ndarray, uv: np.ndarray | None,
              where: str) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """The node's ``EXT_mesh_gpu_instancing`` copies baked into one mesh: each instance's
    TRANSLATION, ROTATION and SCALE applied in the node's frame, as a viewer draws them."""
    from .transforms import rotation_of

    r = st.doc
    ew = f"nodes[{node}].extensions.{INSTANCING}"
    ext = r.get(r.get(r.item("nodes", node), "extensions", dict, f"nodes[{node}].extensions"), INSTANCING, dict, ew)
    listed = r.get(ext, "attributes", dict, ew + ".attributes")
    parts = {}
    for name, width in (("TRANSLATION", 3), ("ROTATION", 4), ("SCALE", 3)):
        if name in listed:
            path = f"{ew}.attributes.{name}"
            values = r.accessor(r.index(listed, name, "accessors", path), path).astype(np.float64)
            if values.shape[1] != width:
                raise fail(path, f"{name} must have {width} components")
            parts[name] = values
    counts = {len(v) for v in parts.values()}
    if len(counts) != 1:
        raise fail(ew + ".attributes", "the instance attributes must be there and have one count")
    copies = counts.pop()
    if copies * len(position) > MOST_VERTICES:
        raise fail(ew, f"{copies} instances of {len(position)} vertices is beyond what this import reads")
    out = []
    for k in range(copies):
        m = np.eye(3)
        if "ROTATION" in parts:
            m = rotation_of(parts["ROTATION"][k])
        if "SCALE" in parts:
            m = m * parts["SCALE"][k]
        moved = position @ m.T
        if "TRANSLATION" in parts:
            moved = moved + parts["TRANSLATION"][k]
        flipped = np.linalg.det(m) < 0
        out.append((moved, (tris[:, [0, 2, 1]] if flipped else tris) + k * len(position)))
    st.notes.append(f"{where}: {words.count(copies, 'instance')} of {INSTANCING} baked into the mesh")
    return (np.concatenate([o[0] for o in out]), np.concatenate([o[1] for o in out]),
            None if uv is None else np.tile(uv, (copies, 1)))
