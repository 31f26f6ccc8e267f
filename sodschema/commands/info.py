"""``sod info``: version, counts and the node tree of SOD files."""

from __future__ import annotations

import argparse
import sys

from ..codec import load
from ..errors import SodError
from ..model import NodeType, Sod
from ..tree import TreeNode
from ._files import expand_inputs

HELP = "print the version, counts, textures, materials and node tree of SOD files"

_TYPE_WORDS = {
    NodeType.NULL: "null",
    NodeType.MESH: "mesh",
    NodeType.SPRITE: "sprite",
    NodeType.LOD_CONTROL: "lod-control",
    NodeType.EMITTER: "emitter",
}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("files", nargs="+", metavar="FILE", help="SOD files, folders or globs")


def run(args: argparse.Namespace) -> int:
    paths, missing = expand_inputs(args.files)
    failed = len(missing)
    for item in missing:
        print(f"sod info: {item}: no such file", file=sys.stderr)
    for n, path in enumerate(paths):
        try:
            sod = load(path)
        except (SodError, OSError) as exc:
            print(f"sod info: {exc}", file=sys.stderr)
            failed += 1
            continue
        if n:
            print()
        print("\n".join(describe(sod, str(path))))
    return 1 if failed else 0


def describe(sod: Sod, title: str) -> list[str]:
    """The lines ``sod info`` prints for one file."""
    meshes = [node.mesh for node in sod.nodes if node.mesh is not None]
    vertices = sum(len(m.vertices) for m in meshes)
    faces = sum(len(g.faces) for m in meshes for g in m.vertex_lighting_groups)
    lines = [
        f"{title}: SOD {sod.version} ({sod.magic})",
        f"  nodes {len(sod.nodes)}, meshes {len(meshes)}, vertices {vertices}, triangles {faces}",
        f"  lighting materials {len(sod.lighting_materials)}, animation channels "
        f"{len(sod.animation_channels)}, animation references "
        + (str(len(sod.animation_references)) if sod.animation_references is not None else "-"),
    ]
    if sod.legacy_table is not None:
        lines.append(f"  legacy table entries {len(sod.legacy_table)}")
    textures = sorted({t for m in meshes for t in _textures(m) if t})
    if textures:
        lines.append(f"  textures: {', '.join(textures)}")
    if sod.lighting_materials:
        lines.append(f"  lighting materials: {', '.join(m.name for m in sod.lighting_materials)}")
    lines.append("  node tree:")
    for root in sod.tree():
        for depth, tree_node in root.walk():
            lines.append("    " + "  " * depth + _node_line(tree_node))
    return lines


def _textures(mesh) -> list[str]:
    names = [mesh.texture] if mesh.texture is not None else [t.name for t in (mesh.textures or [])]
    if mesh.assimilation_texture:
        names.append(mesh.assimilation_texture)
    return names


def _node_line(tree_node: TreeNode) -> str:
    node = tree_node.node
    kind = _TYPE_WORDS.get(node.node_type, f"type {int(node.node_type)}")
    extra = ""
    if node.mesh is not None:
        groups = node.mesh.vertex_lighting_groups
        extra = f" ({len(node.mesh.vertices)} vertices, {sum(len(g.faces) for g in groups)} triangles)"
    elif node.emitter is not None:
        extra = f" (@{node.emitter})"
    elif node.node_type == NodeType.NULL and node.name.lower().startswith("hp"):
        kind = "hardpoint"
    flags = " [parent not found]" if tree_node.orphan else " [cycle cut]" if tree_node.cycle else ""
    return f"{node.name or '(unnamed)'} [{kind}]{extra}{flags}"
