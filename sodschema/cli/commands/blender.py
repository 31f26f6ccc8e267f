"""``sod blender``: put the Blender add-on into a Blender (``install``) or into a zip that
Blender's Install-from-disk takes (``package``).

The add-on is the folder ``io_scene_sod``: ``sodschema/blender/__init__.py`` as its
``__init__.py``, ``blender_manifest.toml`` beside it (Blender 4.2 and later), and in
``vendor/`` this sodschema and the pure-Python libraries it needs that Blender's Python lacks
(construct; Blender brings numpy). The add-on puts ``vendor/`` on Blender's path when enabled.
"""

from __future__ import annotations

import argparse
import importlib.metadata
import io
import os
import shutil
import subprocess
import sys
import tempfile
import zipfile
from pathlib import Path

from ..exits import EXIT_FAILED, EXIT_OK, EXIT_USAGE
from ...base.errors import SodError
from ...base.outputs import atomic_write

HELP = "install the Blender add-on into a Blender, or write it as a zip for Blender's Install-from-disk"

ADDON = "io_scene_sod"
"""The add-on's module name in Blender."""
VENDORED = ("construct",)
"""Pure-Python libraries sodschema needs that Blender's Python does not bring."""
_PACKAGE = Path(__file__).resolve().parents[2]
_SKIP = shutil.ignore_patterns("__pycache__", "*.pyc", "*.pyo")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    sub = parser.add_subparsers(dest="action", metavar="ACTION", required=True)
    install = sub.add_parser("install", help="copy the add-on where a Blender finds it (its user add-ons "
                             "folder) and enable it", description="copy the add-on into Blender's user add-ons folder "
                             "(BLENDER_USER_SCRIPTS where set) and enable it in Blender's preferences")
    install.add_argument("--blender", metavar="EXE", help="the Blender program (default: blender on PATH)")
    package = sub.add_parser("package", help="write the add-on as a zip for Blender's Install-from-disk",
                             description="write the add-on, with sodschema and construct inside, as a zip that "
                             "Blender's Preferences > Add-ons > Install from disk takes")
    package.add_argument("-o", "--output", metavar="FILE.zip", required=True, help="the zip to write")


def run(args: argparse.Namespace) -> int:
    try:
        if args.action == "package":
            if args.output == "-":
                print("sod blender package: -o -: a zip is binary, not for standard output; name a file (./- for "
                      "one named -)", file=sys.stderr)
                return EXIT_USAGE
            size = atomic_write(args.output, package_bytes())
            print(f"{args.output}: wrote the add-on {ADDON} ({size:,} bytes)")
            return EXIT_OK
        return _install(args.blender)
    except (OSError, AddonError) as exc:
        print(f"sod blender {args.action}: {exc}", file=sys.stderr)
        return EXIT_FAILED


class AddonError(SodError):
    """The add-on cannot be staged or installed (a library is missing, Blender failed)."""


def stage(folder: str | os.PathLike[str]) -> Path:
    """Write the add-on folder ``io_scene_sod`` into ``folder``; the path of the add-on folder.
    Its ``vendor`` subfolder alone is what a Python with ``bpy`` needs on its path to import
    ``sodschema.blender``."""
    addon = Path(folder) / ADDON
    if addon.exists():
        shutil.rmtree(addon)
    vendor = addon / "vendor"
    vendor.mkdir(parents=True)
    source = _PACKAGE / "blender"
    shutil.copy2(source / "__init__.py", addon / "__init__.py")
    shutil.copy2(source / "blender_manifest.toml", addon / "blender_manifest.toml")
    shutil.copytree(_PACKAGE, vendor / "sodschema", ignore=_SKIP)
    for name in VENDORED:
        try:
            module = __import__(name)
        except ImportError:
            raise AddonError(f"{name} is not installed in this Python ({sys.executable}), so it cannot go into "
                             "the add-on: pip install sodschema first") from None
        shutil.copytree(Path(str(module.__file__)).parent, vendor / name, ignore=_SKIP)
        licence = _licence(name)
        if licence is not None:
            (vendor / f"{name}-LICENSE").write_text(licence, encoding="utf-8")
    return addon


def _licence(name: str) -> str | None:
    try:
        files = importlib.metadata.files(name) or []
    except importlib.metadata.PackageNotFoundError:
        return None
    for f in files:
        if f.name.upper().startswith(("LICENSE", "LICENCE", "COPYING")):
            try:
                return f.read_text()
            except OSError:
                return None
    return None


def package_bytes() -> bytes:
    """The add-on as a zip: the folder ``io_scene_sod`` at its top, as Install-from-disk wants."""
    with tempfile.TemporaryDirectory() as tmp:
        addon = stage(tmp)
        out = io.BytesIO()
        with zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as z:
            for path in sorted(addon.rglob("*")):
                if path.is_file():
                    z.write(path, path.relative_to(tmp).as_posix())
        return out.getvalue()


_INSTALL_SCRIPT = """
import os, shutil, sys, traceback
import bpy, addon_utils
try:
    target = bpy.utils.user_resource("SCRIPTS", path="addons", create=True)
    where = os.path.join(target, {addon!r})
    if os.path.isdir(where):
        shutil.rmtree(where)
    shutil.copytree({staged!r}, where)
    bpy.utils.refresh_script_paths()  # a folder made just now is not on the path yet
    if target not in sys.path:
        sys.path.append(target)
    addon_utils.modules_refresh()
    module = addon_utils.enable({addon!r}, default_set=True, handle_error=None)
    if module is None or not hasattr(bpy.ops.import_scene, "sod"):
        raise RuntimeError("Blender did not enable the add-on")
    bpy.ops.wm.save_userpref()
    print("SODINSTALL ok " + where, flush=True)
except Exception as exc:
    traceback.print_exc()
    print("SODINSTALL error " + type(exc).__name__ + ": " + str(exc), flush=True)
    sys.exit(1)
"""


def blender_environment(blender: str) -> dict[str, str]:
    """The environment to run ``blender`` in: ours without a virtual environment's Python
    settings, and Blender's own folder first on PATH (Debian's Blender finds its Python's
    standard library from the first python3 there)."""
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME", "VIRTUAL_ENV")}
    env["PATH"] = os.path.dirname(os.path.realpath(blender)) + os.pathsep + env.get("PATH", "")
    return env


def find_blender(given: str | None) -> str:
    """The Blender program: ``given`` (a path or a name on PATH), else ``blender`` on PATH."""
    found = shutil.which(given or "blender")
    if found is None:
        if given:
            raise AddonError(f"no Blender at {given}: give the Blender program's path")
        raise AddonError("no Blender found: blender is not on PATH; give the program with --blender EXE")
    return found


def install(blender: str | None = None) -> str:
    """Install and enable the add-on in ``blender`` (default: on PATH); where it went."""
    exe = find_blender(blender)
    with tempfile.TemporaryDirectory() as tmp:
        addon = stage(tmp)
        script = _INSTALL_SCRIPT.format(addon=ADDON, staged=str(addon))
        try:
            proc = subprocess.run([exe, "-b", "--python-exit-code", "1", "--python-expr", script],
                                  capture_output=True, text=True, env=blender_environment(exe), timeout=600)
        except (OSError, subprocess.TimeoutExpired) as exc:
            raise AddonError(f"{exe} did not run: {exc}") from None
    for line in proc.stdout.splitlines():
        if line.startswith("SODINSTALL ok "):
            return line[len("SODINSTALL ok "):]
    detail = [line for line in (proc.stdout + proc.stderr).splitlines() if line.strip()][-8:]
    raise AddonError(f"{exe} did not install the add-on (exit status {proc.returncode}):\n  " + "\n  ".join(detail))


def _install(blender: str | None) -> int:
    where = install(blender)
    print(f"installed and enabled the add-on {ADDON} in {where}")
    return EXIT_OK
