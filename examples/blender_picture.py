"""Draw examples/cruiser.sod as the Blender add-on imports it: examples/cruiser_blender.png.

Run with a Python that has Blender 4.5 as a module (``bpy``), from the repository root::

    .ci/bpy45/bin/python examples/blender_picture.py

It registers the add-on from this checkout (sodschema and construct must be importable: the
script puts the folder of ``sod blender package``'s vendored copy first, staged on the fly),
imports the cruiser with its texture folder, and renders the scene Blender made (the game
view: the most detailed level of detail, hardpoints as named arrows) with Cycles on the CPU
from the front left, above.
"""

import math
import os
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent


def main() -> None:
    import subprocess

    vendor = Path(tempfile.mkdtemp()) / "io_scene_sod" / "vendor"
    subprocess.run([os.environ.get("SOD_STAGE_PYTHON", "python3"), "-c",
                    f"from sodschema.cli.commands.blender import stage; stage({str(vendor.parent.parent)!r})"],
                   check=True, cwd=HERE.parent)
    sys.path.insert(0, str(vendor))
    import bpy
    from mathutils import Vector

    import sodschema.blender

    sodschema.blender.register()
    for ids in (bpy.data.objects, bpy.data.meshes, bpy.data.materials, bpy.data.collections, bpy.data.lights,
                bpy.data.cameras):
        bpy.data.batch_remove(list(ids))
    bpy.ops.import_scene.sod(filepath=str(HERE / "cruiser.sod"), textures=str(HERE / "textures"))
    scene = bpy.context.scene
    shown = [o for o in scene.objects if o.type == "MESH" and not any(c.hide_render for c in o.users_collection)]
    corners = [o.matrix_world @ Vector(c) for o in shown for c in o.bound_box]
    low = Vector([min(c[i] for c in corners) for i in range(3)])
    high = Vector([max(c[i] for c in corners) for i in range(3)])
    centre, size = (low + high) / 2, (high - low).length
    camera = bpy.data.objects.new("camera", bpy.data.cameras.new("camera"))
    scene.collection.objects.link(camera)
    direction = Vector((0.9, -1.0, 0.6)).normalized()  # the game's left is Blender's +x
    camera.location = centre + direction * size * 1.35
    camera.rotation_euler = (centre - camera.location).to_track_quat("-Z", "Y").to_euler()
    camera.data.lens = 50
    scene.camera = camera
    sun = bpy.data.objects.new("sun", bpy.data.lights.new("sun", "SUN"))
    sun.data.energy = 4.0
    sun.rotation_euler = (math.radians(50), 0.0, math.radians(-40))
    scene.collection.objects.link(sun)
    world = scene.world or bpy.data.worlds.new("world")
    scene.world = world
    world.use_nodes = True
    world.node_tree.nodes["Background"].inputs["Color"].default_value = (0.02, 0.025, 0.04, 1.0)
    world.node_tree.nodes["Background"].inputs["Strength"].default_value = 1.5
    scene.render.engine = "CYCLES"
    scene.cycles.device = "CPU"
    scene.cycles.samples = 64
    scene.cycles.use_denoising = False
    scene.render.resolution_x, scene.render.resolution_y = 640, 400
    scene.render.filepath = str(HERE / "cruiser_blender.png")
    scene.render.image_settings.file_format = "PNG"
    bpy.ops.render.render(write_still=True)
    print("wrote", scene.render.filepath, flush=True)
    os._exit(0)  # Blender as a module can hang on its way out


main()
