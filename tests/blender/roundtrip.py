"""Blender side of the round trip: import each glb, optionally edit it, export it again.

Run headless::

    blender -b --factory-startup --python tests/blender/roundtrip.py -- JOBS.json

``JOBS.json`` is a list of ``{"in": PATH, "out": PATH, "edit": {...}}``; ``edit`` is optional:

* ``{"move_vertex": {"object": NAME, "by": [dx, dy, dz]}}`` moves the first vertex of that
  mesh object's data by the offset (in the object's local frame, Blender's axes) and reports
  where it was and is, locally and in the world;
* ``{"colour": {"material": NAME, "rgba": [r, g, b, a]}}`` sets the base colour of the
  Principled BSDF of that material.

Each job ends with a line ``ROUNDTRIP ok PATH`` or ``ROUNDTRIP error PATH: WHY`` on stdout,
and what Blender reported about each edit (``ROUNDTRIP edit ...``), so one broken file does
not stop the others. One Blender process runs every job: starting Blender is the slow part.
"""

import numpy

numpy.bool = bool  # Debian's numpy is newer than the glTF add-on of Blender 3.4 expects

import json  # noqa: E402
import sys  # noqa: E402
import traceback  # noqa: E402

import bpy  # noqa: E402


def clear_scene():
    bpy.ops.wm.read_factory_settings(use_empty=True)


def base_colour_node(material):
    if material is None or not material.use_nodes:
        return None
    return next((n for n in material.node_tree.nodes if n.type == "BSDF_PRINCIPLED"), None)


def edit(job_edit):
    """Apply the edits; returns what was done, for the log."""
    done = []
    move = job_edit.get("move_vertex")
    if move:
        obj = bpy.data.objects[move["object"]]
        vertex = obj.data.vertices[0]
        before = list(vertex.co)
        world_before = list(obj.matrix_world @ vertex.co)
        for axis in range(3):
            vertex.co[axis] += move["by"][axis]
        done.append({"moved": obj.name, "before": before, "after": list(vertex.co),
                     "world_before": world_before, "world_after": list(obj.matrix_world @ vertex.co)})
    colour = job_edit.get("colour")
    if colour:
        material = bpy.data.materials[colour["material"]]
        node = base_colour_node(material)
        node.inputs["Base Color"].default_value = colour["rgba"]
        done.append({"coloured": material.name})
    return done


def run(job):
    clear_scene()
    bpy.ops.import_scene.gltf(filepath=job["in"])
    done = edit(job.get("edit") or {})
    bpy.ops.export_scene.gltf(filepath=job["out"], export_format="GLB", export_extras=True,
                              export_apply=False, export_yup=True)
    return done


def main():
    jobs_file = sys.argv[sys.argv.index("--") + 1]
    with open(jobs_file) as f:
        jobs = json.load(f)
    for job in jobs:
        try:
            done = run(job)
        except Exception as exc:  # report and go on with the next file
            traceback.print_exc()
            print(f"ROUNDTRIP error {job['in']}: {type(exc).__name__}: {exc}", flush=True)
            continue
        for d in done:
            print(f"ROUNDTRIP edit {json.dumps(d)}", flush=True)
        print(f"ROUNDTRIP ok {job['out']}", flush=True)


main()
