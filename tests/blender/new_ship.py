"""Build a small starship in Blender the way a modder does, and export it as glb.

Run headless::

    blender -b --factory-startup --python tests/blender/new_ship.py -- OUT.glb

What it builds: an empty ``root`` at the top of the hierarchy; a saucer (a cylinder with
n-gon caps, a bevel modifier applied in the script, a non-uniform object scale, the image
texture this script paints itself, and a second, team-coloured material on some faces);
an engineering hull (a cube of quads with a subdivision modifier left for the exporter to
apply, rotated); two nacelles (the second a linked-data copy moved and mirrored by a
negative scale); an empty ``hardpoints`` with hardpoint empties below it, and a ``damage``
empty with damage points. Nothing carries custom properties: the import must find what each
node is from the names and the objects' kinds alone.

Beside ``OUT.glb`` it writes ``OUT.json``: what Blender itself reports for every object
(type, parent, world position, triangles of the evaluated mesh, world bounds, materials),
in Blender's axes (Z up), and the texture it painted as ``OUT_hull.png``.
"""

import numpy

numpy.bool = bool  # Debian's numpy is newer than the glTF add-on of Blender 3.4 expects

import json  # noqa: E402
import math  # noqa: E402
import os  # noqa: E402
import sys  # noqa: E402

import bpy  # noqa: E402
from mathutils import Matrix  # noqa: E402


def material(name, rgba, image=None):
    mat = bpy.data.materials.new(name)
    mat.use_nodes = True
    bsdf = next(n for n in mat.node_tree.nodes if n.type == "BSDF_PRINCIPLED")
    bsdf.inputs["Base Color"].default_value = rgba
    bsdf.inputs["Roughness"].default_value = 0.4
    if image is not None:
        tex = mat.node_tree.nodes.new("ShaderNodeTexImage")
        tex.image = image
        mat.node_tree.links.new(tex.outputs["Color"], bsdf.inputs["Base Color"])
    return mat


def painted_image(path):
    """A 64 x 64 hull plating texture: grey panels with darker seams every 16 pixels."""
    size = 64
    image = bpy.data.images.new("fed_hull", size, size, alpha=False)
    pixels = []
    for y in range(size):
        for x in range(size):
            seam = x % 16 == 0 or y % 16 == 0
            shade = 0.35 if seam else 0.7 + 0.1 * ((x // 16 + y // 16) % 2)
            pixels.extend([shade, shade, shade * 1.05, 1.0])
    image.pixels = pixels
    image.filepath_raw = path
    image.file_format = "PNG"
    image.save()
    return image


def empty(name, location, parent=None):
    obj = bpy.data.objects.new(name, None)
    obj.empty_display_size = 0.5
    bpy.context.collection.objects.link(obj)
    obj.location = location
    if parent is not None:
        obj.parent = parent
    return obj


def active(obj):
    bpy.ops.object.select_all(action="DESELECT")
    obj.select_set(True)
    bpy.context.view_layer.objects.active = obj


def build(folder, stem):
    bpy.ops.wm.read_factory_settings(use_empty=True)
    hull_image = painted_image(os.path.join(folder, stem + "_hull.png"))
    hull = material("fed_hull", (1.0, 1.0, 1.0, 1.0), hull_image)
    team = material("team_stripe", (0.2, 0.3, 0.9, 1.0), hull_image)
    engine = material("engine_glow", (0.9, 0.5, 0.1, 1.0))
    plain = material("grey", (0.5, 0.5, 0.55, 1.0))

    root = empty("root", (0.0, 0.0, 0.0))

    # saucer: n-gon caps, a bevel applied here, squashed by a non-uniform scale
    bpy.ops.mesh.primitive_cylinder_add(vertices=24, radius=3.0, depth=0.6, end_fill_type="NGON",
                                        location=(0.0, 2.0, 1.0))
    saucer = bpy.context.active_object
    saucer.name = "saucer"
    saucer.data.name = "saucer"
    saucer.data.materials.append(hull)
    saucer.data.materials.append(team)
    for poly in saucer.data.polygons:  # the team colour on every fourth side panel
        if len(poly.vertices) == 4 and poly.index % 4 == 0:
            poly.material_index = 1
    bevel = saucer.modifiers.new("bevel", "BEVEL")
    bevel.width = 0.1
    bevel.segments = 2
    active(saucer)
    bpy.ops.object.modifier_apply(modifier="bevel")
    bpy.ops.object.mode_set(mode="EDIT")
    bpy.ops.mesh.select_all(action="SELECT")
    bpy.ops.uv.cube_project(cube_size=6.0)
    bpy.ops.object.mode_set(mode="OBJECT")
    saucer.scale = (1.0, 1.3, 0.5)
    saucer.parent = root

    # engineering hull: quads, a subdivision modifier the exporter applies, a scale applied
    # to the mesh (a modder's Ctrl+A), a rotation
    bpy.ops.mesh.primitive_cube_add(size=1.0, location=(0.0, -1.5, 0.2))
    engineering = bpy.context.active_object
    engineering.name = "engineering"
    engineering.data.name = "engineering"
    engineering.data.materials.append(plain)
    engineering.scale = (1.0, 3.0, 1.2)
    active(engineering)
    bpy.ops.object.transform_apply(location=False, rotation=False, scale=True)
    engineering.rotation_euler = (math.radians(8.0), 0.0, 0.0)
    engineering.modifiers.new("subdivide", "SUBSURF").levels = 1
    engineering.parent = root

    # nacelles: one mesh shared by two objects, the second mirrored by a negative X scale,
    # both below the engineering hull
    bpy.ops.mesh.primitive_cylinder_add(vertices=8, radius=0.35, depth=4.0, end_fill_type="NGON")
    port = bpy.context.active_object
    port.name = "nacelle_port"
    port.data.name = "nacelle"
    port.data.materials.append(plain)
    port.data.materials.append(engine)
    for poly in port.data.polygons:  # the n-gon caps glow
        if len(poly.vertices) > 4:
            poly.material_index = 1
    starboard = port.copy()  # linked data: a modder's Alt+D
    starboard.name = "nacelle_starboard"
    bpy.context.collection.objects.link(starboard)
    bpy.context.view_layer.update()
    lying = Matrix.Rotation(math.radians(90.0), 4, "X")
    for nacelle, x, mirror in ((port, 1.8, 1.0), (starboard, -1.8, -1.0)):
        nacelle.parent = engineering
        nacelle.matrix_world = (Matrix.Translation((x, -2.0, 1.4)) @ lying
                                @ Matrix.Diagonal((mirror, 1.0, 1.0, 1.0)))

    hardpoints = empty("hardpoints", (0.0, 0.0, 0.0), root)
    empty("hp01", (0.0, 4.5, 1.4), hardpoints)
    empty("hp02", (2.5, 2.0, 1.2), hardpoints)
    empty("hp03", (-2.5, 2.0, 1.2), hardpoints)
    damage = empty("damage", (0.0, 0.0, 0.0), root)
    empty("life", (0.0, 2.0, 1.5), damage)
    empty("engines", (0.0, -4.0, 1.4), damage)
    bpy.context.view_layer.update()


def report():
    """What Blender says about every object, in its own axes."""
    depsgraph = bpy.context.evaluated_depsgraph_get()
    objects = {}
    for obj in bpy.data.objects:
        entry = {
            "type": obj.type,
            "parent": obj.parent.name if obj.parent else None,
            "world_position": list(obj.matrix_world.translation),
        }
        if obj.type == "MESH":
            evaluated = obj.evaluated_get(depsgraph)
            mesh = evaluated.to_mesh()
            mesh.calc_loop_triangles()
            world = [obj.matrix_world @ v.co for v in mesh.vertices]
            entry["triangles"] = len(mesh.loop_triangles)
            entry["polygons"] = len(mesh.polygons)
            entry["largest_polygon"] = max(len(p.vertices) for p in mesh.polygons)
            entry["bounds"] = [[min(p[i] for p in world) for i in range(3)],
                               [max(p[i] for p in world) for i in range(3)]]
            entry["materials"] = sorted({mesh.materials[p.material_index].name for p in mesh.polygons})
            evaluated.to_mesh_clear()
        objects[obj.name] = entry
    return objects


def main():
    out = os.path.abspath(sys.argv[sys.argv.index("--") + 1])
    folder, name = os.path.split(out)
    stem = os.path.splitext(name)[0]
    build(folder, stem)
    bpy.ops.export_scene.gltf(filepath=out, export_format="GLB", export_apply=True, export_yup=True,
                              export_extras=True)
    with open(os.path.join(folder, stem + ".json"), "w") as f:
        json.dump({"axes": "Blender: X right, Y back to front, Z up", "objects": report()}, f, indent=1)
    print(f"NEWSHIP ok {out}", flush=True)


main()
