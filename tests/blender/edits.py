"""Edits the add-on tests make in Blender, one function per step (run inside Blender by
sod_addon.py): ``{"do": "move_vertex", "object": NAME, ...}`` calls ``_move_vertex(object=NAME, ...)``.
Objects are found by their SOD name and place in the file (``index``) where given, since
Blender's names may differ from the file's."""

import bmesh
import bpy
from mathutils import Matrix


def apply(steps):
    done = []
    for step in steps:
        done.append(globals()["_" + step["do"]](**{k: v for k, v in step.items() if k != "do"}))
    return done


def describe():
    out = {}
    for o in bpy.data.objects:
        images = sorted({n.image.name for s in o.material_slots if s.material and s.material.node_tree
                         for n in s.material.node_tree.nodes if n.type == "TEX_IMAGE" and n.image})
        entry = {"type": o.type, "parent": o.parent.name if o.parent else None, "sod_name": o.sod.name,
                 "index": o.sod.index, "images": images, "show_name": o.show_name,
                 "world_position": list(o.matrix_world.translation),
                 "collections": [c.name for c in o.users_collection],
                 "hidden": any(c.hide_viewport for c in o.users_collection),
                 "display": o.empty_display_type if o.type == "EMPTY" else None,
                 "materials": sorted({s.material.name for s in o.material_slots if s.material})}
        if o.type == "MESH":
            depsgraph = bpy.context.evaluated_depsgraph_get()
            mesh = o.evaluated_get(depsgraph).to_mesh()
            mesh.calc_loop_triangles()
            entry["triangles"] = len(mesh.loop_triangles)
            corners = [o.matrix_world @ v.co for v in mesh.vertices]
            entry["bounds"] = [[min(c[i] for c in corners) for i in range(3)], [max(c[i] for c in corners) for i in range(3)]] if corners else None
            o.evaluated_get(depsgraph).to_mesh_clear()
        out[o.name] = entry
    return out


def _object(index):
    return next(o for o in bpy.data.objects if o.sod.index == index)


def _move_vertex(index, vertex, by):
    o = _object(index)
    v = o.data.vertices[vertex]
    for axis in range(3):
        v.co[axis] += by[axis]
    return {"moved": o.name}


def _base_colour(material_index, rgb):
    m = next(m for m in bpy.data.materials if m.sod.index == material_index)
    node = next(n for n in m.node_tree.nodes if n.type == "BSDF_PRINCIPLED")
    node.inputs["Base Color"].default_value = [*rgb, 1.0]
    return {"coloured": m.name}


def _rename(index, to):
    o = _object(index)
    o.name = to
    return {"renamed": o.name}


def _set_node(index, **values):
    o = _object(index)
    for key, value in values.items():
        setattr(o.sod, key, value)
    return {"set": o.name}


def _set_material(material_index, **values):
    m = next(m for m in bpy.data.materials if m.sod.index == material_index)
    for key, value in values.items():
        setattr(m.sod, key, value)
    return {"set": m.name}


def _add_hardpoint(parent, name, location):
    o = bpy.data.objects.new(name, None)
    o.empty_display_type = "SINGLE_ARROW"
    bpy.context.scene.collection.objects.link(o)
    o.parent = _object(parent)
    o.location = location
    return {"added": o.name}


def _add_mesh(parent, name, size):
    mesh = bpy.data.meshes.new(name)
    bm = bmesh.new()
    bmesh.ops.create_cube(bm, size=size)
    bm.to_mesh(mesh)
    bm.free()
    o = bpy.data.objects.new(name, mesh)
    bpy.context.scene.collection.objects.link(o)
    o.parent = _object(parent)
    return {"added": o.name}


def _delete_tree(index):
    top = _object(index)
    gone = [top, *top.children_recursive] if hasattr(top, "children_recursive") else [top]
    names = [o.sod.index for o in gone]
    for o in gone:
        bpy.data.objects.remove(o)
    return {"deleted": names}


def _name_object(index, to):
    o = _object(index)
    o.name = to
    return {"named": o.name}


def _new_object(name, kind="EMPTY"):
    data = bpy.data.meshes.new(name) if kind == "MESH" else None
    o = bpy.data.objects.new(name, data)
    bpy.context.scene.collection.objects.link(o)
    return {"added": o.name}


def _new_ship(image):
    """A small ship made from nothing: a subdivided, non-uniformly scaled saucer with quads and
    an n-gon, a mirrored nacelle pair by a modifier, three materials (one with an image
    texture), hardpoint empties and a parent hierarchy."""
    scene = bpy.context.scene

    def material(name, rgb, texture=None):
        m = bpy.data.materials.new(name)
        m.use_nodes = True
        bsdf = next(n for n in m.node_tree.nodes if n.type == "BSDF_PRINCIPLED")
        bsdf.inputs["Base Color"].default_value = [*rgb, 1.0]
        if texture:
            img = bpy.data.images.new(texture, 8, 8)
            img.filepath_raw = image
            img.file_format = "PNG"
            img.pixels = [0.5, 0.5, 0.8, 1.0] * 64
            img.save()
            node = m.node_tree.nodes.new("ShaderNodeTexImage")
            node.image = img
            m.node_tree.links.new(node.outputs["Color"], bsdf.inputs["Base Color"])
        return m

    hull = material("fed_hull", (0.7, 0.7, 0.75), texture="ship_hull")
    stripe = material("team_stripe", (0.8, 0.1, 0.1))
    glow = material("engine_glow", (0.9, 0.5, 0.1))

    root = bpy.data.objects.new("ship", None)
    scene.collection.objects.link(root)

    mesh = bpy.data.meshes.new("saucer")
    bm = bmesh.new()
    bmesh.ops.create_circle(bm, cap_ends=True, radius=1.0, segments=12)  # one n-gon
    bmesh.ops.create_cube(bm, size=0.5)  # quads
    bm.to_mesh(mesh)
    bm.free()
    mesh.materials.append(hull)
    mesh.materials.append(stripe)
    for poly in mesh.polygons:
        poly.material_index = 1 if poly.loop_total == 4 and poly.index % 2 else 0
    mesh.uv_layers.new(name="UVMap")
    saucer = bpy.data.objects.new("saucer", mesh)
    scene.collection.objects.link(saucer)
    saucer.parent = root
    saucer.location = (0.0, 0.5, 0.2)
    saucer.scale = (2.0, 1.5, 0.5)
    saucer.modifiers.new("subdivide", "SUBSURF").levels = 1

    nmesh = bpy.data.meshes.new("nacelle")
    bm = bmesh.new()
    bmesh.ops.create_cube(bm, size=1.0, matrix=Matrix.Translation((0.8, 0.0, 0.0)))
    bm.to_mesh(nmesh)
    bm.free()
    nmesh.materials.append(glow)
    nacelle = bpy.data.objects.new("nacelles", nmesh)
    scene.collection.objects.link(nacelle)
    nacelle.parent = root
    nacelle.location = (0.0, -1.0, 0.0)
    nacelle.scale = (0.2, 1.0, 0.2)
    mirror = nacelle.modifiers.new("mirror", "MIRROR")
    mirror.use_axis = (True, False, False)
    nacelle.modifiers.new("offset", "DISPLACE").strength = 0.0  # a modifier that changes nothing

    hardpoints = bpy.data.objects.new("hardpoints", None)
    scene.collection.objects.link(hardpoints)
    hardpoints.parent = root
    for i, where in enumerate([(0.5, 1.5, 0.3), (-0.5, 1.5, 0.3), (0.0, -1.8, 0.1)]):
        hp = bpy.data.objects.new(f"hp{i + 1:02d}", None)
        hp.empty_display_type = "SINGLE_ARROW"
        scene.collection.objects.link(hp)
        hp.parent = hardpoints
        hp.location = where
    return {"built": "ship"}


def _move_key(index, path, axis, key, by):
    o = _object(index)
    fc = o.animation_data.action.fcurves.find(path, index=axis)
    point = fc.keyframe_points[key]
    point.co[1] += by
    point.handle_left[1] += by
    point.handle_right[1] += by
    fc.update()
    return {"keyed": o.name}


def _save_and_open(path):
    """Save the scene as a .blend file and open it again, as a user's session would."""
    bpy.ops.wm.save_as_mainfile(filepath=path)
    bpy.ops.wm.open_mainfile(filepath=path)
    return {"reopened": path}


def _edit_mode(index):
    """Enter edit mode on an object and leave it, changing nothing."""
    o = _object(index)
    bpy.context.view_layer.objects.active = o
    bpy.ops.object.mode_set(mode="EDIT")
    bpy.ops.object.mode_set(mode="OBJECT")
    return {"toggled": o.name}


def _new_grid(name, segments):
    """A mesh object of ``(segments + 1) ** 2`` vertices (more than a SOD mesh holds, from 256)."""
    mesh = bpy.data.meshes.new(name)
    bm = bmesh.new()
    bmesh.ops.create_grid(bm, x_segments=segments, y_segments=segments, size=1.0)
    bm.to_mesh(mesh)
    bm.free()
    o = bpy.data.objects.new(name, mesh)
    bpy.context.scene.collection.objects.link(o)
    return {"added": o.name, "vertices": len(mesh.vertices)}


# ------------------------------------------------------------------ one property at a time
# (the edits of the per-property tests: each on a fresh import, checked against the original
# through the JSON form)


def _move(index, by):
    """Move an object by ``by`` in its parent's frame (Blender's axes), as grabbing it does."""
    o = _object(index)
    o.location = [a + b for a, b in zip(o.location, by)]
    return {"moved": o.name}


def _turn(index, degrees, axis="Z"):
    """Turn an object about its parent's ``axis`` (its basis turned on the left)."""
    import math

    o = _object(index)
    o.matrix_basis = Matrix.Rotation(math.radians(degrees), 4, axis) @ o.matrix_basis
    return {"turned": o.name}


def _scale(index, by):
    o = _object(index)
    o.scale = [a * b for a, b in zip(o.scale, by)]
    return {"scaled": o.name}


def _reparent(index, to):
    """Give an object another parent (Blender's Object > Parent without keeping the world)."""
    o = _object(index)
    o.parent = _object(to) if to is not None else None
    return {"reparented": o.name}


def _hide(index, hidden=True):
    """Move an object out of its collections into a new one outside the ship, hidden or shown."""
    o = _object(index)
    target = bpy.data.collections.new("hidden elsewhere" if hidden else "shown elsewhere")
    bpy.context.scene.collection.children.link(target)
    target.hide_viewport = hidden
    for c in list(o.users_collection):
        c.objects.unlink(o)
    target.objects.link(o)
    return {"moved": o.name, "into": target.name}


def _delete_face(index, face):
    """Delete one face (its vertices kept), as Delete > Only Faces does."""
    o = _object(index)
    bm = bmesh.new()
    bm.from_mesh(o.data)
    bm.faces.ensure_lookup_table()
    bmesh.ops.delete(bm, geom=[bm.faces[face if face >= 0 else len(bm.faces) + face]], context="FACES_ONLY")
    bm.to_mesh(o.data)
    bm.free()
    o.data.update()
    return {"deleted face": face}


def _move_uv(index, corner, to):
    o = _object(index)
    o.data.uv_layers.active.data[corner].uv = to
    return {"uv": o.name}


def _assign_material(index, slot, name, rgb):
    """Put a new material (a Principled BSDF of colour ``rgb``) into a slot."""
    o = _object(index)
    m = bpy.data.materials.new(name)
    m.use_nodes = True
    bsdf = next(n for n in m.node_tree.nodes if n.type == "BSDF_PRINCIPLED")
    bsdf.inputs["Base Color"].default_value = [*rgb, 1.0]
    o.material_slots[slot].link = "DATA"
    o.data.materials[slot] = m
    return {"material": m.name}


def _material_of(index, **values):
    """Set panel values of the lighting material of an object's first slot."""
    m = _object(index).material_slots[0].material
    for key, value in values.items():
        setattr(m.sod, key, value)
    return {"set": m.name}


def _insert_keys(index, keys):
    """Location keyframes as Insert Keyframe makes them: ``keys`` is ``[[frame, [dx, dy, dz]], ...]``,
    each the object's location moved by that offset (Blender's axes); then the scene at frame 1."""
    o = _object(index) if isinstance(index, int) else bpy.data.objects[index]
    start = list(o.location)
    for frame, by in keys:
        o.location = [a + b for a, b in zip(start, by)]
        o.keyframe_insert(data_path="location", frame=frame)
    bpy.context.scene.frame_set(1)
    return {"keyed": o.name}


def _new_cube(name, parent=None, size=1.0):
    """A cube mesh object with no material and no texture, below the object named ``parent``."""
    mesh = bpy.data.meshes.new(name)
    bm = bmesh.new()
    bmesh.ops.create_cube(bm, size=size)
    bm.to_mesh(mesh)
    bm.free()
    o = bpy.data.objects.new(name, mesh)
    bpy.context.view_layer.active_layer_collection.collection.objects.link(o)  # as Add > Mesh does
    if parent is not None:
        o.parent = bpy.data.objects[parent]
    return {"added": o.name}


def _new_empty(name, parent=None, location=(0.0, 0.0, 0.0)):
    o = bpy.data.objects.new(name, None)
    bpy.context.view_layer.active_layer_collection.collection.objects.link(o)
    if parent is not None:
        o.parent = bpy.data.objects[parent]
    o.location = location
    return {"added": o.name}


def _clear_keys(index):
    """Take the object's keyframes away (its action unassigned), as Clear Keyframes does."""
    o = _object(index)
    o.animation_data.action = None
    return {"cleared": o.name}


def _copy(index, rename=None):
    """Duplicate an object (as Shift+D does, into the same collections); with ``rename``, give
    that other object the copy's name in capitals (Blender tells the cases apart, the game not)."""
    o = _object(index)
    c = o.copy()
    for collection in o.users_collection:
        collection.objects.link(c)
    done = {"copy": c.name}
    if rename is not None:
        other = _object(rename)
        other.name = c.name.upper()
        done["renamed"] = other.name
    return done


def _earlier_keys(index):
    """Key the object's matrix channel as the add-on's earlier imports did (Blender's own split
    of each key's matrix, in float32), recorded as imported: a scene imported then and saved."""
    import json

    from mathutils import Matrix

    from sodschema.blender.fingerprint import action_print
    from sodschema.blender.frame import blender_matrix
    from sodschema.derived.jsonform import from_json

    o = _object(index)
    sod = from_json(json.loads(bpy.context.scene.sod.file_json))
    channel = next(sod.animation_channels[int(c)] for c in o.sod.channels.split(",")
                   if int(sod.animation_channels[int(c)].channel_type) == 0)
    action = o.animation_data.action
    for k, key in enumerate(channel.keys):
        parts = Matrix(blender_matrix(key).tolist()).decompose()
        for path, values in zip(("location", "rotation_quaternion", "scale"), parts):
            for axis, value in enumerate(values):
                action.fcurves.find(path, index=axis).keyframe_points[k].co[1] = value
    for fc in action.fcurves:
        fc.update()
    o.sod.action_print = action_print(o)
    return {"rekeyed": o.name}
