"""Edits the add-on tests make in Blender, by name (run inside Blender; see sod_addon.py)."""

import bpy


def apply(steps):
    done = []
    for step in steps:
        done.append(globals()["_" + step["do"]](**{k: v for k, v in step.items() if k != "do"}))
    return done


def describe():
    return {o.name: {"type": o.type, "parent": o.parent.name if o.parent else None} for o in bpy.data.objects}
