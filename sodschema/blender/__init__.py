"""The Blender add-on: File > Import and File > Export > Storm3D SOD (.sod).

Blender 3.x reads ``bl_info`` below; Blender 4.2 and later also read ``blender_manifest.toml``
beside it. Installed by ``sod blender install`` or from the zip of ``sod blender package``, the
add-on is a folder whose ``__init__.py`` is this file, with ``sodschema`` and the pure-Python
libraries it needs in its ``vendor`` folder (Blender brings numpy). From a checkout, a Python
that has ``bpy`` calls :func:`register` itself::

    import sodschema.blender
    sodschema.blender.register()
    bpy.ops.import_scene.sod(filepath="ship.sod")
    bpy.ops.export_scene.sod(filepath="copy.sod")   # the same bytes while nothing was edited

What the import makes and what the export writes back is in ``docs/blender.md``.
"""

import os
import sys

bl_info = {
    "name": "Storm3D SOD format",
    "author": "sodschema",
    "version": (1, 0, 0),
    "blender": (3, 4, 0),
    "location": "File > Import-Export",
    "description": "Import and export Storm3D SOD models (Star Trek: Armada, Armada II), byte for byte",
    "category": "Import-Export",
}

_VENDOR = os.path.join(os.path.dirname(os.path.abspath(__file__)), "vendor")


def _vendored() -> None:
    """Put the add-on's own copy of sodschema and its libraries first on the path."""
    if os.path.isdir(_VENDOR) and _VENDOR not in sys.path:
        sys.path.insert(0, _VENDOR)


def register() -> None:
    """Register the operators, panels, properties and menu entries with Blender."""
    _vendored()
    from sodschema.blender import ui

    ui.register(__name__)


def unregister() -> None:
    """Undo :func:`register`."""
    from sodschema.blender import ui

    ui.unregister()
