"""Stage 4 of the import, the meshes: each mesh node's glTF mesh as SOD meshes. Its primitives
(:mod:`.primitives`) are the vertex-lighting groups of their materials; primitives that need a
different texture, texture material or cull type (or, in 1.0 and 1.2, lighting material) are
sibling mesh nodes; a group over the SOD limits is split. The contract's exact mesh is taken
while it agrees with the glTF; 1.0 and 1.2 meshes get their polygons back."""

from __future__ import annotations

from typing import Any, cast

import numpy as np

from ...base import words
from ...format.model import CullType, Mesh, Node, NodeType, Polygon, Texture, VertexLightingGroup
from ..contract import Key, alpha_mode, rows_of
from .primitives import primitive
from .state import ImportState, Material, NodeOut, Part
from .readers import LIMIT, extras_of, hint_enum, hint_f32s, hint_text, hint_u16, hint_u32, sod_name


def read(st: ImportState) -> None:
    """Give each mesh node its mesh, and a sibling node after it for each further mesh."""
    r = st.doc
    for out in st.outs:
        if out.mesh_at is None:
            continue
        g = out.gltf
        assert g is not None
        where = f"nodes[{g}]"
        m = r.index(r.item("nodes", out.mesh_at), "mesh", "meshes", f"nodes[{out.mesh_at}].mesh")
        made = meshes_of(st, m, out.raw_name, out.carried, st.affine.get(g), node=g)
        out.gltf_mesh = m
        if not made:
            out.node.node_type = NodeType.NULL
            st.notes.append(f"{where} {out.raw_name!r}: its mesh has no triangles: made a null node")
        else:
            out.node.mesh = made[0]
            out.split = made[1:]
    if st.degenerate:
        first = next(iter(st.degenerate))
        st.notes.append(f"{words.count(sum(st.degenerate.values()), 'face')} that repeat a vertex (they draw nothing) "
                        f"dropped, in {words.count(len(st.degenerate), 'mesh', 'meshes')} (first: {first})")
    place_splits(st)


def place_splits(st: ImportState) -> None:
    """The sibling nodes of split meshes, each right after its node (and the ones before it),
    as children of the same parent."""
    if not any(o.split for o in st.outs):
        return
    placed: list[NodeOut] = []
    new_index: dict[int, int] = {}
    siblings: dict[int, list[int]] = {}
    for i, out in enumerate(st.outs):
        new_index[i] = len(placed)
        placed.append(out)
        siblings[i] = []
        for k, extra in enumerate(out.split, 1):
            where = f"nodes[{out.gltf}].name"
            node = Node(node_type=NodeType.MESH, name=sod_name(f"{out.node.name}_{k}", where, st.notes),
                        parent=out.node.parent, local_transform=np.array(out.node.local_transform, copy=True),
                        mesh=extra)
            siblings[i].append(len(placed))
            placed.append(NodeOut(None, node))
    for out in placed:
        children: list[int] = []
        for c in out.children:
            children.append(new_index[c])
            children.extend(siblings[c])
        out.children = children
    st.outs = placed
    st.index_of = {o.gltf: i for i, o in enumerate(placed) if o.gltf is not None}


def meshes_of(st: ImportState, m: int, node_name: str, carried: np.ndarray, affine: np.ndarray | None = None,
              node: int | None = None) -> list[Mesh]:
    """The SOD meshes of glTF mesh ``m`` as node ``node`` shows it (``None``: no node does)."""
    r = st.doc
    gm = r.item("meshes", m)
    where = f"meshes[{m}]"
    extras = extras_of(gm)
    prims = r.get(gm, "primitives", list, where + ".primitives")
    parts: list[Part] = []
    for p in range(len(prims)):
        part = primitive(st, prims[p], f"{where}.primitives[{p}]", carried, affine, node, m)
        if part is not None:
            parts.append(part)
    if not parts:
        return []
    if st.polygon_layout:  # one lighting material per mesh: a mesh holds one
        for part in parts:
            part.key = (*part.key, part.material.lighting)
    if st.contract is not None:
        exact = contract_mesh(st, parts, extras, where)
        if exact is not None:
            return [as_polygons(st, exact, extras, where, True)] if st.polygon_layout else [exact]
    # group primitives by what one SOD mesh holds once
    by_key: dict[tuple, list[Part]] = {}
    for part in parts:
        by_key.setdefault(part.key, []).append(part)
    if len(by_key) > 1:
        what = "lighting materials / textures" if st.polygon_layout else "textures / texture materials / cull types"
        st.notes.append(f"{where} ({node_name!r}): {len(by_key)} {what}: "
                          f"split into {len(by_key)} sibling mesh nodes")
    made: list[Mesh] = []
    for key, group in by_key.items():
        made.extend(welded(st, group, key, extras, where))
    if st.polygon_layout:
        made = [as_polygons(st, mesh, extras, where, False) for mesh in made]
    return made


def as_polygons(st: ImportState, mesh: Mesh, extras: dict, where: str, exact: bool) -> Mesh:
    """A mesh of vertex-lighting groups (of one lighting material) as the polygons of the
    oldest versions: the contract's polygons where the triangles are still their fans.
    ``exact``: the mesh has the exported index spaces (else it was welded anew)."""
    groups = mesh.vertex_lighting_groups or []
    faces = [np.asarray(g.faces, np.int64).reshape(-1, 3, 2) for g in groups]
    triangles = np.concatenate(faces) if faces else np.zeros((0, 3, 2), np.int64)
    mesh.lighting_material = groups[0].lighting_material if groups else ""
    mesh.polygons = polygons_of(st, triangles, extras, len(mesh.vertices) if exact else 0, len(mesh.texcoords),
                                     where)
    mesh.vertex_lighting_groups = mesh.cull_type = mesh.end_indices = None
    return mesh


def polygons_of(st: ImportState, triangles: np.ndarray, extras: dict, vertices: int, texcoords: int,
                where: str) -> list[Polygon]:
    """Polygons of triangles ``(n, 3, 2)``: the contract's corner counts (:data:`Key.POLYGONS`)
    taken where their fans from the first corner are still these triangles, in order (a
    polygon whose triangles no longer are a fan becomes 3-corner polygons); else, or without
    the hint, one 3-corner polygon per triangle. A polygon of fewer than three corners
    (:data:`Key.SHORT_POLYGONS`) comes back where its corners are below ``vertices`` and
    ``texcoords`` (``vertices`` 0: the index spaces are new, and it is left out)."""
    counts = extras.get(Key.POLYGONS) if st.contract is not None else None
    listed = [hint_u16(c) for c in counts] if isinstance(counts, list) else None
    if listed is None or any(c is None for c in listed):
        return [Polygon(corners=t) for t in triangles.astype("<u2")]
    sizes = cast(list[int], listed)
    short: dict[int, np.ndarray] = {}
    rows = rows_of(Key.SHORT_POLYGONS, extras.get(Key.SHORT_POLYGONS, []))
    for index, corners in rows or []:
        at, flat = hint_u16(index), [hint_u16(c) for c in corners] if isinstance(corners, list) else [None]
        if at is None or at >= len(sizes) or any(c is None for c in flat) or len(flat) != 2 * sizes[at]:
            continue
        pairs = np.asarray(flat, np.int64).reshape(-1, 2)
        if (pairs[:, 0] < vertices).all() and (pairs[:, 1] < max(texcoords, 1)).all():
            short[at] = pairs
    if sum(max(n - 2, 0) for n in sizes) != len(triangles):
        st.notes.append(f"{where}: the triangles are no longer the stored polygons' fans: "
                          "each triangle made a polygon")
        return [Polygon(corners=t) for t in triangles.astype("<u2")]
    out: list[Polygon] = []
    at = broken = lost = 0
    for i, n in enumerate(sizes):
        if n < 3:
            if i in short:
                out.append(Polygon(corners=short[i].astype("<u2")))
            else:
                lost += 1
            continue
        fan = triangles[at:at + n - 2]
        at += n - 2
        if n == 3 or ((fan[:, 0] == fan[0, 0]).all() and (fan[1:, 1] == fan[:-1, 2]).all()):
            out.append(Polygon(corners=np.concatenate([fan[0], fan[1:, 2]]).astype("<u2")))
        else:
            broken += 1
            out.extend(Polygon(corners=t) for t in fan.astype("<u2"))
    if broken:
        st.notes.append(f"{where}: {broken} stored polygons whose triangles are no longer their fan: "
                          "each of their triangles made a polygon")
    if lost:
        st.notes.append(f"{where}: {lost} stored polygons of fewer than three corners (in no triangle) "
                          "left out")
    return out


def contract_mesh(st: ImportState, parts: list[Part], extras: dict, where: str) -> Mesh | None:
    """The mesh exactly as exported, when every hint agrees with the glTF; else ``None``."""
    counts = (hint_u16(extras.get(Key.VERTEX_COUNT)), hint_u16(extras.get(Key.TEXCOORD_COUNT)))
    if counts[0] is None or counts[1] is None or any(p.sod_index is None for p in parts):
        return None
    if len({p.key for p in parts}) != 1:
        return None
    nv, nt = counts[0], counts[1]
    vertices = np.zeros((nv, 3), "<f4")
    texcoords = np.zeros((nt, 2), "<f4")
    have_v = np.zeros(nv, bool)
    have_t = np.zeros(nt, bool)
    for part in parts:
        index = cast(np.ndarray, part.sod_index)  # none is None (checked above)
        if index[:, 0].max() >= nv or (nt and index[:, 1].max() >= nt):
            return None
        if not scatter(vertices, have_v, index[:, 0], part.positions):
            return None
        if nt and (part.texcoords is None or not scatter(texcoords, have_t, index[:, 1], part.texcoords)):
            return None
    for key, array, have, width in ((Key.UNUSED_VERTICES, vertices, have_v, 3),
                                    (Key.UNUSED_TEXCOORDS, texcoords, have_t, 2)):
        rows = rows_of(key, extras[key]) if key in extras else []
        if rows is None:
            return None
        for index, listed in rows:
            at = hint_u16(index)
            value = hint_f32s(listed, width)
            if at is None or at >= len(array) or value is None or have[at]:
                return None
            array[at] = value
            have[at] = True
        if not have.all():
            return None
    names = extras.get(Key.GROUPS)
    if not isinstance(names, list) or any(hint_text(n) is None for n in names):
        return None
    groups: list[VertexLightingGroup] = []
    used = 0
    for name in names:  # the primitives are the groups with faces, in order
        group_part: Part | None = None
        if used < len(parts) and parts[used].material.lighting == name:
            group_part = parts[used]
            used += 1
        faces = (np.zeros((0, 3, 2), "<u2") if group_part is None
                 else cast(np.ndarray, group_part.sod_index)[group_part.triangles].astype("<u2"))
        groups.append(VertexLightingGroup(lighting_material=name, faces=faces))
    if used != len(parts):
        return None
    return new_mesh(st, parts[0].material, mesh_fields(st, parts[0].material, extras, where),
                    vertices=vertices, texcoords=texcoords, vertex_lighting_groups=groups)


def welded(st: ImportState, parts: list[Part], key: tuple, extras: dict, where: str) -> list[Mesh]:
    """Meshes of primitives that share one texture: vertices and texcoords welded by value. A
    primitive without texture coordinates gets (0, 0) at every corner, so every face indexes
    one; a group over the SOD limits is split into blocks of faces."""
    positions = np.concatenate([p.positions for p in parts])
    untextured = [p for p in parts if p.texcoords is None]
    if untextured and any(p.material.texture for p in untextured):
        st.notes.append(f"{where}: a textured primitive without texture coordinates: (0, 0) at every corner")
    vertices, vertex_of = weld(positions)
    texcoords, texcoord_of = weld(np.concatenate([p.texcoords if p.texcoords is not None
                                                  else np.zeros((len(p.positions), 2), "<f4") for p in parts]))
    faces_per_part = []
    base = 0
    for p in parts:
        tri = vertex_of[p.triangles + base]
        kept = (tri[:, 0] != tri[:, 1]) & (tri[:, 1] != tri[:, 2]) & (tri[:, 0] != tri[:, 2])
        if not kept.all():  # a face repeating a vertex (once welded) draws nothing
            st.degenerate[where] = st.degenerate.get(where, 0) + int((~kept).sum())
        faces_per_part.append((p, np.stack([tri, texcoord_of[p.triangles + base]], axis=-1)[kept]))
        base += len(p.positions)
    over = [what for what, n in ((words.count(len(vertices), "vertex", "vertices"), len(vertices)),
                                 (words.count(len(texcoords), "texture coordinate"), len(texcoords)),
                                 (words.count(max(len(f) for _, f in faces_per_part), "face") + " in one group",
                                  max(len(f) for _, f in faces_per_part)))
            if n > LIMIT]
    fields = mesh_fields(st, parts[0].material, extras, where)
    if not over:
        groups = [VertexLightingGroup(lighting_material=p.material.lighting, faces=f.astype("<u2"))
                  for p, f in faces_per_part]
        return [new_mesh(st, parts[0].material, fields, vertices=vertices, texcoords=texcoords,
                         vertex_lighting_groups=groups)]
    # too big for one SOD mesh: blocks of faces that cannot exceed the limits
    block = LIMIT // 3
    made = []
    for p, f in faces_per_part:
        for start in range(0, len(f), block):
            chunk = f[start:start + block]
            vs, vi = np.unique(chunk[:, :, 0], return_inverse=True)
            ts, ti = np.unique(chunk[:, :, 1], return_inverse=True)
            faces = np.stack([vi.reshape(-1, 3), ti.reshape(-1, 3)], -1)
            group = VertexLightingGroup(lighting_material=p.material.lighting, faces=faces.astype("<u2"))
            made.append(new_mesh(st, parts[0].material, mesh_fields(st, parts[0].material, extras, where),
                                 vertices=vertices[vs], texcoords=texcoords[ts], vertex_lighting_groups=[group]))
    st.notes.append(f"{where}: {' and '.join(over)}: more than a SOD mesh holds ({LIMIT:,}); "
                    f"split into {len(made)} mesh nodes")
    return made


def mesh_fields(st: ImportState, material: Material, extras: dict, where: str) -> dict[str, Any]:
    """The fields of a mesh besides its geometry: texture, texture material, cull type and the
    contract's other fields (:func:`new_mesh` makes the mesh of them)."""
    fields: dict[str, Any] = {}
    hinted = extras.get(Key.TEXTURE_MATERIAL, "") if st.contract is not None else ""
    if (hinted is None or hint_text(hinted) is not None) and alpha_mode(hinted) == material.alpha_mode:
        fields["texture_material"] = hinted if Key.TEXTURE_MATERIAL in extras else material.texture_material
    else:
        fields["texture_material"] = material.texture_material
    cull = hint_enum(extras.get(Key.CULL_TYPE), CullType) if st.contract is not None else None
    if cull is not None and (cull == CullType.NONE) == material.double:
        fields["cull_type"] = cull
    else:
        fields["cull_type"] = CullType.NONE if material.double else CullType.BACKFACE
    fields["texture"] = material.texture
    if st.contract is None:
        return fields
    contract_fields(st, material, fields, extras)
    return fields


def contract_fields(st: ImportState, material: Material, fields: dict[str, Any], extras: dict) -> None:
    """The contract's fields of a mesh beside its texture: its 1.93 texture list (the
    contract's while its first name is the material's texture, else the material's texture and
    bump map), mesh flags, assimilation texture, texture trailer and end indices."""
    from ...format.schema import MESH
    from ...semantics.versionconv import texture_list

    textures = rows_of(Key.TEXTURES, extras.get(Key.TEXTURES))
    if textures is not None and all(hint_text(name or "") is not None and hint_u32(flags or 0) is not None
                                    for name, flags in textures):
        listed = [Texture(name=name or "", flags=cast(int, hint_u32(flags or 0))) for name, flags in textures]
        if (listed[0].name if listed else "") == material.texture:
            fields["texture"], fields["textures"] = None, listed
            if material.bump and (len(listed) < 2 or listed[1].name != material.bump):
                fields["textures"] = listed[:1] + [Texture(name=material.bump, flags=0x200)]
    for key, attr, check in ((Key.MESH_FLAGS, "mesh_flags", hint_u32),
                             (Key.ASSIMILATION_TEXTURE, "assimilation_texture", hint_text),
                             (Key.TEXTURE_TRAILER, "texture_trailer", hint_u16)):
        if key in extras and check(extras[key]) is not None:
            fields[attr] = check(extras[key])
    if "textures" not in fields and MESH.has_in("textures", st.source_version):
        # the list edited away: the material's texture as the list (the untextured one where none)
        listed = texture_list(MESH, "textures", material.texture, st.source_version)
        if material.bump:
            listed = listed[:1] + [Texture(name=material.bump, flags=0x200)]
        fields["texture"], fields["textures"] = None, listed
    ends = extras.get(Key.END_INDICES)
    if isinstance(ends, list) and all(hint_u16(e) is not None for e in ends):
        fields["end_indices"] = np.asarray(ends, "<u2")


def new_mesh(st: ImportState, material: Material, fields: dict[str, Any], **geometry: Any) -> Mesh:
    """A mesh of ``fields`` and its geometry, made at once (a record is made faster with its
    values than given them one by one); the bump texture of a file without the contract is
    remembered for the finish."""
    mesh = Mesh(**fields, **geometry)
    if st.contract is None and material.bump:
        st.bumps[id(mesh)] = material.bump
    return mesh


def weld(values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The distinct rows of a float32 array in first-seen order, and each row's index among them
    (rows are equal when their numbers are: -0.0 is 0.0)."""
    values = values + np.float32(0.0)  # -0.0 + 0.0 is 0.0, so the bits compare as the numbers do
    keys = np.ascontiguousarray(values).view("<u4").reshape(len(values), -1)
    _, first, inverse = np.unique(keys, axis=0, return_index=True, return_inverse=True)
    order = np.argsort(first, kind="stable")
    rank = np.empty(len(order), np.int64)
    rank[order] = np.arange(len(order))
    return values[first[order]], rank[inverse.reshape(-1)]


def scatter(target: np.ndarray, have: np.ndarray, index: np.ndarray, values: np.ndarray) -> bool:
    """Put ``values`` at ``index`` of ``target``; False where two values for one index differ."""
    bits_t = target.view("<u4")
    bits_v = np.ascontiguousarray(values).view("<u4")
    seen = have[index]
    if seen.any() and (bits_t[index[seen]] != bits_v[seen]).any():  # (nothing to compare in a mesh's first part)
        return False
    target[index] = values
    if (target.view("<u4")[index] != bits_v).any():  # one index given two values within this part
        return False
    have[index] = True
    return True
