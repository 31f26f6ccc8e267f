"""Blender side of the posed-size check: import each glTF and say what its default scene shows.

Run headless::

    blender -b --factory-startup --python tests/blender/measure.py -- FILES.json

``FILES.json`` is a list of paths. For each file one line on stdout::

    MEASURE {"path": PATH, "triangles": N, "min": [x, y, z], "max": [x, y, z]}

(or ``MEASURE {"path": PATH, "error": WHY}``): the triangles of Blender's evaluated meshes
(``evaluated_get(depsgraph).to_mesh()``, modifiers such as the armature applied) and their
world bounds in Blender's axes. The default scene is what is measured, not an animation's
first frame: animations are removed and every pose bone reset, and the skins' rest pose is
the joints' node transforms (``guess_original_bind_pose=False``), as a glTF viewer shows a
skinned mesh before it plays anything.
"""

import numpy

numpy.bool = bool  # Debian's numpy is newer than the glTF add-on of Blender 3.4 expects

import json  # noqa: E402
import sys  # noqa: E402
import traceback  # noqa: E402

import bpy  # noqa: E402


def measure(path):
    bpy.ops.wm.read_factory_settings(use_empty=True)
    bpy.ops.import_scene.gltf(filepath=path, guess_original_bind_pose=False)
    for obj in bpy.data.objects:
        if obj.animation_data is not None:
            obj.animation_data_clear()
        if obj.pose is not None:
            for bone in obj.pose.bones:
                bone.location = (0.0, 0.0, 0.0)
                bone.rotation_quaternion = (1.0, 0.0, 0.0, 0.0)
                bone.rotation_euler = (0.0, 0.0, 0.0)
                bone.scale = (1.0, 1.0, 1.0)
    for shape_owner in bpy.data.shape_keys:
        if shape_owner.animation_data is not None:
            shape_owner.animation_data_clear()
    bpy.context.view_layer.update()
    depsgraph = bpy.context.evaluated_depsgraph_get()
    triangles = 0
    points = []
    for obj in bpy.data.objects:
        if obj.type != "MESH":
            continue
        evaluated = obj.evaluated_get(depsgraph)
        mesh = evaluated.to_mesh()
        mesh.calc_loop_triangles()
        triangles += len(mesh.loop_triangles)
        world = evaluated.matrix_world
        points.extend(list(world @ v.co) for v in mesh.vertices)
        evaluated.to_mesh_clear()
    low = [min(p[k] for p in points) for k in range(3)] if points else None
    high = [max(p[k] for p in points) for k in range(3)] if points else None
    return {"path": path, "triangles": triangles, "min": low, "max": high}


def main():
    files = json.loads(open(sys.argv[sys.argv.index("--") + 1]).read())
    for path in files:
        try:
            print("MEASURE " + json.dumps(measure(path)), flush=True)
        except Exception as exc:  # noqa: BLE001  (one broken file must not stop the others)
            traceback.print_exc()
            print("MEASURE " + json.dumps({"path": path, "error": f"{type(exc).__name__}: {exc}"}), flush=True)


main()
