"""``sod info``: version, counts, textures, lighting materials and the node tree of SOD files.

Each node of the tree shows its role as the game's naming conventions give it (hardpoint,
damage point, lod, sprite, emitter, mesh; :func:`sodschema.semantics.scene.node_role`), so the parts of
a ship are recognisable at a glance. ``--json`` prints one JSON document instead:
``{"files": [{"file", "version", "magic", "counts", "roles", "textures",
"lighting_materials", "tree"}]}``, where ``tree`` lists the nodes, each
``{"index", "name", "type", "role", "depth", "parent", ...}`` in depth-first order. An input
that failed is listed in its place as ``{"file", "error"}``, so every input is there.
"""

from __future__ import annotations

import argparse
from typing import Any

from ...base.words import count
from ...codec import parse
from ...format.model import NodeType, Sod
from ...semantics.outline import NodeOutline, model_textures, outline, role_counts
from ...semantics.scene import Role, counts
from ...format.meshtables import holds_texture_table, table_mismatches
from ._batch import Task, add_batch_arguments, run_listing

HELP = "print the version, counts, textures, materials and node tree (with node roles) of SOD files"

MAX_INDENT = 24
"""Deeper nodes are indented no further and say their depth (a hostile file can nest 65,535 deep)."""

_ROLE_COUNTS = (
    (Role.HARDPOINT, "hardpoints"),
    (Role.DAMAGE_POINT, "damage points"),
    (Role.SPRITE, "sprites"),
    (Role.EMITTER, "emitters"),
    (Role.LOD, "LODs"),
    (Role.LOD_CONTROL, "LOD controls"),
)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """``FILE... [--json]`` and the batch options."""
    add_batch_arguments(parser)
    parser.add_argument("--json", action="store_true", help="print one JSON document for all files")


def info_file(task: Task) -> Any:
    """One file's description: its text lines, or (``task.options`` true) a JSON-ready dict."""
    sod = parse(task.path.read_bytes())
    return summary(sod, str(task.path)) if task.options else describe(sod, str(task.path))


def run(args: argparse.Namespace) -> int:
    """Describe every input; exit status 1 when any failed."""
    return run_listing("info", args, info_file, "files")


# --------------------------------------------------------------------------------------------
# what is shown


def _type_word(node_type: NodeType | int) -> str | int:
    """A node type's name as ``--json`` writes it (``lod-control``); an unknown type its number."""
    return node_type.name.lower().replace("_", "-") if isinstance(node_type, NodeType) else int(node_type)


def describe(sod: Sod, title: str) -> list[str]:
    """The lines ``sod info`` prints for one file."""
    numbers = counts(sod)
    walk = outline(sod)
    roles = role_counts(walk)
    lines = [
        f"{title}: SOD {sod.version} ({sod.magic})",
        f"  nodes {numbers['nodes']}, meshes {numbers['meshes']}, vertices {numbers['vertices']}, "
        f"triangles {numbers['triangles']}",
        f"  lighting materials {numbers['lighting_materials']}, animation channels "
        + _number(numbers["animation_channels"]) + ", animation references "
        + _number(numbers["animation_references"]),
    ]
    shown = [f"{words} {roles[role]}" for role, words in _ROLE_COUNTS if roles[role]]
    if shown:
        lines.append("  " + ", ".join(shown))
    if numbers["legacy_entries"] is not None:
        table = "texture table" if holds_texture_table(sod.version) else "legacy table"
        lines.append(f"  {table} entries {numbers['legacy_entries']}")
        lines.extend(f"  {m.path}: {m.message}" for m in table_mismatches(sod))
    textures = model_textures(sod)
    if textures:
        lines.append(f"  textures: {', '.join(textures)}")
    if sod.lighting_materials:
        lines.append(f"  lighting materials: {', '.join(m.name for m in sod.lighting_materials)}")
    lines.append("  node tree:")
    for entry in walk:
        depth = entry.depth
        indent = "  " * min(depth, MAX_INDENT) + (f"(depth {depth}) " if depth > MAX_INDENT else "")
        lines.append("    " + indent + _node_line(entry))
    return lines


def _number(value: int | None) -> str:
    """A count, or ``-`` where the version has no such list."""
    return "-" if value is None else str(value)


def _node_line(entry: NodeOutline) -> str:
    tree_node, role = entry.tree_node, entry.role
    node = tree_node.node
    extra = ""
    if entry.mesh_counts is not None:
        textures = entry.textures
        numbers = entry.mesh_counts
        named = f"mesh {node.mesh_name!r}: " if node.mesh_name else ""
        polygons = f"{count(entry.polygons, 'polygon')}, " if entry.polygons is not None else ""
        extra = (f" ({named}{count(numbers['vertices'], 'vertex', 'vertices')}, {polygons}"
                 f"{count(numbers['triangles'], 'triangle')}"
                 + (f", {' + '.join(textures)}" if textures else "") + ")")
    elif entry.mesh_missing:
        extra = f" (mesh {node.mesh_name!r}, which the mesh list does not hold)"
    elif node.emitter is not None:
        extra = f" (@{node.emitter})"
    flags = " [parent not found]" if tree_node.orphan else " [cycle cut]" if tree_node.cycle else ""
    return f"{node.name or '(unnamed)'} [{role}]{extra}{flags}"


def summary(sod: Sod, title: str) -> dict[str, Any]:
    """What ``sod info --json`` prints for one file.

    The tree is flat (a hostile file can nest 65,535 levels deep, beyond what JSON readers
    recurse into): the nodes in depth-first order, each with its ``depth`` and the ``parent``
    index it is attached to (``null`` for a root).
    """
    walk = outline(sod)
    tree: list[dict[str, Any]] = []
    for entry in walk:
        tree_node = entry.tree_node
        node = tree_node.node
        item: dict[str, Any] = {
            "index": tree_node.index,
            "name": node.name,
            "type": _type_word(node.node_type),
            "role": entry.role,
            "depth": entry.depth,
            "parent": None if tree_node.parent is None else tree_node.parent.index,
        }
        mesh = entry.mesh
        if node.mesh_name is not None:
            item["mesh_name"] = node.mesh_name
        if mesh is not None:
            item.update(entry.mesh_counts or {}, textures=entry.textures, texture_material=mesh.texture_material)
            if entry.polygons is not None:
                item.update(polygons=entry.polygons, lighting_material=mesh.lighting_material)
        if node.emitter is not None:
            item["emitter"] = node.emitter
        if tree_node.orphan:
            item["parent_not_found"] = node.parent
        if tree_node.cycle:
            item["cycle_cut"] = True
        tree.append(item)
    roles = role_counts(walk)
    return {
        "file": title,
        "version": sod.version,
        "magic": sod.magic,
        "counts": counts(sod),
        "roles": dict(sorted(roles.items())),
        "textures": model_textures(sod),
        "lighting_materials": [m.name for m in sod.lighting_materials],
        "table_mismatches": [{"path": m.path, "message": m.message} for m in table_mismatches(sod)],
        "tree": tree,
    }
