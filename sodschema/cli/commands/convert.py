"""``sod convert``: SOD files to glTF 2.0 (``--to gltf|glb``) or to another SOD version
(``--version``), and glTF 2.0 files to SOD (``--to sod [--version V]``).

glTF: see :mod:`sodschema.gltf` for what goes where and the coordinate conversion. A
``.gltf`` gets its ``.bin`` (and, with ``--textures DIR``, PNG textures) beside it; a ``.glb``
holds everything. ``--textures`` is repeatable (the first folder that has a name wins; within
a folder the true-colour copy of the game's ``RGB/`` over an ``Index8/`` palette copy), and
``-v`` lists the file each texture was read from. ``--lod N`` on a model without level ``N``
fails that file, naming the levels it has. Versions: see :mod:`sodschema.semantics.versionconv`; what the target version cannot
hold fails that file with the list of values, unless ``--lossy`` drops them (and says which).
Import (:mod:`sodschema.gltf.importer`): ``.glb`` and ``.gltf`` inputs (folders are searched for
both) become ``.sod`` of ``--version``, else of the version the file's extras record, else 1.8;
``--animation NAME`` takes that glTF animation where a file has several (default: the first);
``--textures-out DIR`` writes each base-colour image as ``NAME.tga`` with its half-size copies
(``--texture-size N``: halved until its longest side is at most N), never replacing a
``NAME.tga`` there that holds a different picture unless ``--force``.

Outputs follow the batch runner (:mod:`sodschema.cli.commands._batch`): beside each input by
default, ``-o FILE`` for one input, ``-o DIR`` for many. A version conversion keeps the file
name (``-o DIR``), so without ``-o`` it would replace its input and is refused unless ``--force``.
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import dataclass
from pathlib import Path

from ..exits import EXIT_USAGE
from ...codec import build, load
from ...base.errors import SodError
from ...format.versions import supported
from ._batch import Task, add_batch_arguments, run_batch, write_output
from ._inputs import SOD_SUFFIXES
from ._view_options import add_lod_arguments, require_level
from ...base.words import count

GLTF_SUFFIXES = (".glb", ".gltf")
"""Files a folder input gives ``--to sod``."""

HELP = ("convert SOD files to glTF 2.0 (--to gltf|glb) or to another SOD version (--version), "
        "and glTF 2.0 files to SOD (--to sod)")

FORMATS = {"gltf": ".gltf", "glb": ".glb", "sod": ".sod"}
"""``--to`` choices and the suffix of the file each writes."""

NOTES_SHOWN = 5
"""The most notes a file's line lists without ``-v``; with more, the line counts them and
says that ``-v`` lists them."""


@dataclass(frozen=True)
class ConvertOptions:
    """What every file of one ``sod convert`` run is converted to (picklable for the workers)."""

    to: str | None = None
    """``gltf``, ``glb`` or ``sod`` (an import), or ``None`` for a version conversion."""
    version: str | None = None
    """The target SOD version, or ``None`` for a glTF export (and an import of the file's own)."""
    lossy: bool = False
    textures: tuple[str, ...] = ()
    verbose: bool = False
    textures_out: str | None = None
    texture_size: int | None = None
    """With ``--textures-out``: the longest side of a written texture."""
    animation: str | None = None
    """With ``--to sod``: the glTF animation to import (by name or index) where a file has several."""
    force: bool = False
    """Replace textures already in ``--textures-out`` that hold a different picture."""
    lod: str | int | None = None
    """With ``--to gltf|glb``: the view written alone (``--lod``/``--overlays`` given), or
    ``None`` for the whole model with the game view as the default scene."""
    overlays: bool = False


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """``FILE... (--to gltf|glb | --version V | --to sod [--version V] [--textures-out DIR]) [--lossy]
    [--textures DIR]... [-o PATH] [--force]``."""
    parser.add_argument("--to", choices=sorted(FORMATS),
                        help="gltf, glb: write glTF 2.0 (.gltf + .bin, or one .glb); sod: import .glb/.gltf files")
    parser.add_argument("--version", dest="target_version", metavar="VERSION",
                        help=f"write SOD of this version ({', '.join(supported())}); with --to sod the default is "
                             "the version the glTF's extras record, else 1.8")
    parser.add_argument("--textures-out", metavar="DIR",
                        help="with --to sod: write each image as DIR/NAME.tga, with half-size copies NAME.1 to NAME.4")
    parser.add_argument("--texture-size", type=int, metavar="N",
                        help="with --textures-out: halve each picture until its longest side is at most N pixels "
                             "(the game's stock textures are at most 256)")
    parser.add_argument("--animation", metavar="NAME",
                        help="with --to sod: import the glTF animation of this name (or index) where a file has "
                             "several (a SOD file plays one; default: the first, and a note lists the others)")
    parser.add_argument("--lossy", action="store_true",
                        help="with --version: drop what the target version cannot hold, and list it")
    parser.add_argument("--textures", action="append", default=[], metavar="DIR",
                        help="with --to: find NAME.tga for each texture in DIR (any case, subfolders too; the "
                             "24/32-bit copy over an 8-bit one) and write it as PNG; repeatable, the first "
                             "folder that has it wins")
    parser.add_argument("-v", "--verbose", action="store_true",
                        help="print every note (what the glTF export or import changed or skipped, which texture "
                             "file it read); without it a file's notes are listed when there are at most "
                             f"{NOTES_SHOWN}, else counted (what --lossy dropped is always listed)")
    add_lod_arguments(parser, default=None,
                      note="with --to gltf|glb: write that view alone (for Blender, which shows every scene); "
                           "without either the default scene is the game view and the file holds every node")
    add_batch_arguments(parser, outputs=".gltf, .glb or .sod")


def convert_file(task: Task) -> str:
    """Convert one file to the task's output; the lines to print. Runs in a worker process."""
    options: ConvertOptions = task.options
    assert task.output is not None, "the runner plans an output for every file"
    if options.to == "sod":
        return _import_file(task)
    sod = load(task.path)
    if options.to is not None:
        require_level(sod, options.lod)
        from ...gltf import save_gltf

        view_only = options.lod is not None or options.overlays
        result = save_gltf(sod, task.output, textures=options.textures or None, binary=options.to == "glb",
                           lod="best" if options.lod is None else options.lod, overlays=options.overlays,
                           view_only=view_only)
        lines = [f"{task.path} -> {task.output} ({'view only, ' if view_only else ''}"
                 f"{count(result.vertices, 'vertex', 'vertices')}, {count(result.triangles, 'triangle')}"
                 + (f", {count(len(result.files) - 1, 'file')} beside it" if len(result.files) > 1 else "")
                 + _notes_counted(result.notes, options.verbose) + ")"]
        lines.extend(_notes_listed(result.notes, options.verbose))
        if options.verbose:  # which texture file each was
            lines.extend(f"  {source}" for source in result.sources)
    else:
        from ...semantics.versionconv import convert_version, summarise_losses

        assert options.version is not None, "run() sets --to or --version"
        merged: list[str] = []
        converted, dropped = convert_version(sod, options.version, lossy=True, notes=merged)
        if dropped and not options.lossy:
            raise SodError(f"version {options.version} cannot hold {count(len(dropped), 'value')} of this "
                           f"{sod.version} model; --lossy drops them:\n  " + "\n  ".join(summarise_losses(dropped)))
        written = write_output(task, build(converted))
        lines = [f"{task.path} -> {task.output} (SOD {sod.version} -> {converted.version}, {count(written, 'byte')}"
                 + (f", dropped {count(len(dropped), 'value')}" if dropped else "")
                 + _notes_counted(merged, options.verbose) + ")"]
        lines.extend(f"  dropped {d}" for d in dropped)  # what --lossy dropped is always listed
        lines.extend(_notes_listed(merged, options.verbose))
    return "\n".join(lines)


def _notes_counted(notes: list[str], verbose: bool) -> str:
    """The count of a file's notes for its line, saying how to see them when they are not listed."""
    if not notes:
        return ""
    shown = verbose or len(notes) <= NOTES_SHOWN
    return f", {count(len(notes), 'note')}" + ("" if shown else ": -v lists them")


def _notes_listed(notes: list[str], verbose: bool) -> list[str]:
    """The notes listed under a file's line: all with ``-v``, else up to :data:`NOTES_SHOWN`."""
    return [f"  {note}" for note in notes] if verbose or len(notes) <= NOTES_SHOWN else []


def _import_file(task: Task) -> str:
    from ...gltf import load_gltf, save_textures

    options: ConvertOptions = task.options
    result = load_gltf(task.path, version=options.version, animation=options.animation)
    notes = list(result.notes)
    if options.textures_out is not None:
        notes.extend(save_textures(result, options.textures_out, size=options.texture_size, force=options.force))
    written = write_output(task, build(result.sod))
    lines = [f"{task.path} -> {task.output} (SOD {result.sod.version}, {count(len(result.sod.nodes), 'node')}, "
             f"{count(written, 'byte')}"
             + (f", {count(len(result.images), 'texture')}" if options.textures_out is not None and result.images else "")
             + _notes_counted(notes, options.verbose) + ")"]
    lines.extend(_notes_listed(notes, options.verbose))
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    """Convert every input; exit status 1 when any failed, 2 for a bad command line."""
    to, version = args.to, args.target_version
    if to in ("gltf", "glb") and version is not None:
        print("sod convert: --to and --version: say one (--version goes with --to sod)", file=sys.stderr)
        return EXIT_USAGE
    if args.textures_out is not None and to != "sod":
        print("sod convert: --textures-out only goes with --to sod", file=sys.stderr)
        return EXIT_USAGE
    if args.animation is not None and to != "sod":
        print("sod convert: --animation only goes with --to sod", file=sys.stderr)
        return EXIT_USAGE
    if args.texture_size is not None and (args.textures_out is None or args.texture_size < 1):
        print("sod convert: --texture-size N goes with --textures-out, N at least 1", file=sys.stderr)
        return EXIT_USAGE
    if to is None and version is None and args.output:
        to = {".gltf": "gltf", ".glb": "glb"}.get(Path(args.output).suffix.lower())
    named = Path(args.output).suffix.lower() if args.output else ""
    if to is not None and named in (".gltf", ".glb") and named != FORMATS[to]:
        print(f"sod convert: -o {args.output} does not match --to {to}", file=sys.stderr)
        return EXIT_USAGE
    if to is None and version is None:
        print("sod convert: say what to convert to: --to gltf|glb|sod or --version VERSION", file=sys.stderr)
        return EXIT_USAGE
    if version is not None and version not in supported():
        print(f"sod convert: --version {version}: not a version that can be written ({', '.join(supported())})",
              file=sys.stderr)
        return EXIT_USAGE
    if args.lossy and (version is None or to == "sod"):
        print("sod convert: --lossy only goes with --version", file=sys.stderr)
        return EXIT_USAGE
    if args.textures and to in (None, "sod"):
        print("sod convert: --textures only goes with --to", file=sys.stderr)
        return EXIT_USAGE
    if (args.lod is not None or args.overlays) and to not in ("gltf", "glb"):
        print("sod convert: --lod and --overlays only go with --to gltf|glb", file=sys.stderr)
        return EXIT_USAGE
    if to is not None and to != "sod":
        for folder in args.textures:
            if not Path(folder).is_dir():
                print(f"sod convert: --textures {folder}: not a folder", file=sys.stderr)
                return EXIT_USAGE
    if to == "sod":  # the other direction: said before an input's output plan speaks of overwriting it
        sod_input = next((item for item in args.files
                          if Path(item).suffix.lower() in SOD_SUFFIXES and Path(item).is_file()), None)
        if sod_input is not None:
            print(f"sod convert: {sod_input}: --to sod imports glTF files ({', '.join(GLTF_SUFFIXES)}); a SOD file "
                  "becomes glTF with --to glb|gltf, or another SOD version with --version", file=sys.stderr)
            return EXIT_USAGE
    options = ConvertOptions(to=to, version=version, lossy=args.lossy, textures=tuple(args.textures),
                             verbose=args.verbose, textures_out=args.textures_out, texture_size=args.texture_size,
                             force=getattr(args, "force", False), lod=args.lod, overlays=args.overlays,
                             animation=args.animation)
    suffix = FORMATS[to] if to is not None else ".sod"
    inputs = GLTF_SUFFIXES if to == "sod" else SOD_SUFFIXES
    stdout = ("a .gltf has its .bin beside it, two files (--to glb writes one, binary)" if to == "gltf" else False)
    return run_batch("convert", args, convert_file, options=options, suffix=suffix, inputs=inputs, stdout=stdout)
