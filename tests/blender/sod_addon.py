"""Blender side of the add-on tests: import SOD files, optionally edit the scene, export them.

Runs in Blender 3.4 (``blender -b --factory-startup --python sod_addon.py -- JOBS.json``) and
in Blender 4.5 as a module (``python sod_addon.py -- JOBS.json`` with ``bpy`` installed). The
add-on is registered from the folder in ``SOD_ADDON_PATH`` (a checkout, or the ``vendor``
folder of an installed add-on) unless ``SOD_ADDON_ENABLED`` names an add-on that must already
be installed and enabled in Blender's preferences (by ``sod blender install`` or Install from
disk), which is then only checked.

``JOBS.json`` is a list of jobs, each ``{"in": SOD or null, "out": SOD, "version": V or null,
"edit": [...], "report": PATH or null, "then": [...]}``; ``edit`` steps are in ``edits.py``
beside this file. ``then`` is a list of further ``{"edit": [...], "out": SOD, "report": ...}``
stages, each edited and exported after the one before, without importing again (starting
Blender and importing are the slow parts). Each job and stage prints ``SODJOB ok OUT SECONDS``
(the import's time) or ``SODJOB error OUT: WHY``, so one broken file does not stop the others;
where a job names a ``report``, the export's notes (or its error) are written there.
"""

import json
import os
import sys
import time
import traceback

import bpy

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

import edits  # noqa: E402


def enable():
    module = os.environ.get("SOD_ADDON_ENABLED")
    if module:  # installed and enabled before this Blender started: check, do not enable it here
        if module not in bpy.context.preferences.addons:
            raise SystemExit(f"the add-on {module} is not enabled in this Blender's preferences")
        return
    sys.path.insert(0, os.environ["SOD_ADDON_PATH"])
    import sodschema.blender

    sodschema.blender.register()


def clear():
    for objects in (bpy.data.objects, bpy.data.meshes, bpy.data.materials, bpy.data.actions,
                    bpy.data.collections, bpy.data.images):
        bpy.data.batch_remove(list(objects))
    scene = bpy.context.scene
    scene.sod.file_json = ""
    scene.sod.file_id = ""
    scene.sod.version = ""


def run(job):
    clear()
    seconds = 0.0
    if job.get("in"):
        started = time.perf_counter()
        result = bpy.ops.import_scene.sod(filepath=job["in"], **job.get("import", {}))
        seconds = time.perf_counter() - started
        if result != {"FINISHED"}:
            raise RuntimeError(f"import gave {result}")
    export(job)
    return seconds


def export(job):
    done = edits.apply(job.get("edit") or [])
    options = dict(job.get("export", {}))
    if job.get("version"):
        options["version"] = job["version"]
    try:
        result = bpy.ops.export_scene.sod(filepath=job["out"], **options)
    except RuntimeError:  # an error report (the export refused): its report still says why
        result = {"CANCELLED"}
        if not job.get("report"):
            raise
    if job.get("report"):
        from sodschema.base.errors import SodError
        from sodschema.blender.exporter import scene_to_sod

        try:  # the export's notes (Blender prints its reports, but not in order with Python's output)
            notes, error = scene_to_sod(bpy.context, options.get("version"))[1], None
        except SodError as exc:
            notes, error = [], str(exc)
        with open(job["report"], "w") as f:
            json.dump({"done": done, "result": sorted(result), "objects": edits.describe(), "notes": notes,
                       "error": error}, f)


def main():
    enable()
    jobs_file = sys.argv[sys.argv.index("--") + 1]
    with open(jobs_file) as f:
        jobs = json.load(f)
    for job in jobs:
        try:
            seconds = run(job)
        except Exception as exc:  # report and go on with the next file
            traceback.print_exc()
            print(f"SODJOB error {job['out']}: {type(exc).__name__}: {exc}", flush=True)
            continue
        print(f"SODJOB ok {job['out']} {seconds:.4f}", flush=True)
        for stage in job.get("then", []):
            try:
                export(stage)
            except Exception as exc:
                traceback.print_exc()
                print(f"SODJOB error {stage['out']}: {type(exc).__name__}: {exc}", flush=True)
            else:
                print(f"SODJOB ok {stage['out']} 0", flush=True)
    if not os.environ.get("SOD_ADDON_ENABLED"):  # unregister leaves nothing behind
        import sodschema.blender

        sodschema.blender.unregister()
        left = [name for name in ("IMPORT_SCENE_OT_sod", "EXPORT_SCENE_OT_sod", "SOD_PT_node") if hasattr(bpy.types, name)]
        left += ["Object.sod"] if hasattr(bpy.types.Object, "sod") else []
        print(f"SODUNREGISTER {'ok' if not left else 'left ' + ', '.join(left)}", flush=True)


main()
if os.environ.get("SOD_HARD_EXIT"):  # Blender as a Python module can hang on its way out
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(0)
