"""``sod render``: a preview picture of each SOD file (see :mod:`sodschema.preview.picture`).

The picture's format is the one its file suffix names (``-o ship.jpg`` writes JPEG; PNG
beside each input or into an ``-o`` folder); a suffix Pillow is not asked to write is a usage
error. ``--textures DIR`` is repeatable (the first folder that has a name wins; within a
folder the true-colour copy of the game's ``RGB/`` over an ``Index8/`` palette copy), and
``-v`` lists the file each texture was read from. A texture not found is a warning, and its
mesh is drawn untextured; a model with nothing to draw is a warning too (the picture is still
written). ``--lod N`` on a model without level ``N`` fails that file, naming the levels it has.
``--levels-sheet`` draws every level of detail side by side in one picture (each ``--size``,
most detailed first, labelled with its triangles), after the model they were made from where
``--source MODEL`` (SOD or glTF) names it.
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import dataclass
from pathlib import Path

from ..exits import EXIT_USAGE
from ...codec import load
from ._batch import STDOUT, Task, WithWarnings, add_batch_arguments, output_is_folder, run_batch, write_output
from ._view_options import add_lod_arguments, require_level
from ...base.words import count

HELP = "draw a preview picture of SOD files (the game's view, shaded or textured, hardpoints marked)"

SUFFIX = ".png"


@dataclass(frozen=True)
class RenderOptions:
    """The picture every file of one ``sod render`` run gets (picklable for the workers)."""

    size: tuple[int, int]
    azimuth: float
    elevation: float
    wireframe: bool
    hardpoints: bool
    textures: tuple[str, ...] = ()
    lod: str | int = "best"
    overlays: bool = False
    labels: bool = False
    verbose: bool = False
    levels_sheet: bool = False
    source: str | None = None
    """With ``levels_sheet``: the model (SOD or glTF) the levels were made from, drawn first."""


def _size(text: str) -> tuple[int, int]:
    from ...preview.picture import parse_size

    try:
        return parse_size(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def _view(text: str):
    from ...preview.picture import parse_view

    try:
        return parse_view(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """``FILE... [-o PATH] [--wireframe] [--size WxH] [--view VIEW] [--textures DIR]... [--labels] [-v] ...``."""
    parser.add_argument("--wireframe", action="store_true", help="draw every triangle edge instead of shading")
    parser.add_argument("--size", type=_size, default=(800, 600), metavar="WxH",
                        help="picture size in pixels (default: 800x600)")
    parser.add_argument("--view", type=_view, default=None, metavar="VIEW",
                        help="three-quarter (default), front, back, left, right, top, bottom, or "
                             "AZIMUTH,ELEVATION in degrees (azimuth 0 = front, 90 = right side)")
    parser.add_argument("--textures", action="append", default=[], metavar="DIR",
                        help="draw textures: NAME.tga for each texture, found in DIR and its subfolders (any case; "
                             "the 24/32-bit copy over an 8-bit one); repeatable, the first folder that has it wins")
    parser.add_argument("--labels", action="store_true",
                        help="name the hardpoints, show their facing, mark sprites and emitters")
    parser.add_argument("--no-hardpoints", action="store_true", help="do not mark the hardpoints")
    parser.add_argument("-v", "--verbose", action="store_true", help="say which .tga file each texture was read from")
    parser.add_argument("--levels-sheet", action="store_true",
                        help="one picture of every level of detail side by side, most detailed first, each --size")
    parser.add_argument("--source", metavar="MODEL",
                        help="with --levels-sheet: the model (SOD, .glb or .gltf) the levels were made from, drawn first")
    add_lod_arguments(parser)
    add_batch_arguments(parser, outputs=SUFFIX)


def render_file(task: Task) -> WithWarnings:
    """Render one file to the task's output; the line to print and the warnings. Runs in a
    worker process."""
    from ...preview.picture import TextureFolder, View, collect, encode, render

    options: RenderOptions = task.options
    assert task.output is not None, "the runner plans an output for every file"
    sod = load(task.path)
    require_level(sod, options.lod)
    folder = TextureFolder(options.textures) if options.textures else None
    if options.levels_sheet:
        return _sheet(task, sod, folder)
    scene = collect(sod, lod=options.lod, overlays=options.overlays, textures=folder)
    picture = render(sod, size=options.size, view=View(options.azimuth, options.elevation),
                     wireframe=options.wireframe, hardpoints=options.hardpoints, labels=options.labels, scene=scene)
    write_output(task, encode(picture, task.output.suffix))
    warnings = list(scene.notes)
    if not len(scene.triangles):
        warnings.append("nothing to draw: no mesh with triangles in the view"
                        + (" (try --lod all or --overlays)" if options.lod != "all" or not options.overlays else ""))
    width, height = options.size
    line = f"{task.path} -> {task.output} ({width}x{height}, {count(len(scene.triangles), 'triangle')})"
    if options.verbose and folder is not None:
        line += "".join(f"\n  {folder.describe(name)}" for name in folder.used)
    return WithWarnings(line, tuple(warnings))


def _sheet(task: Task, sod, folder) -> WithWarnings:
    """The levels sheet of one file (``--levels-sheet``)."""
    from ...preview.picture import View, encode, levels_sheet
    from ...semantics.scene import lod_levels

    options: RenderOptions = task.options
    assert task.output is not None, "the runner plans an output for every file"
    source = None
    if options.source is not None:
        if Path(options.source).suffix.lower() in (".glb", ".gltf"):
            from ...gltf import load_gltf

            source = load_gltf(options.source).sod
        else:
            source = load(options.source)
    width, height = options.size
    picture = levels_sheet(sod, source=source, size=options.size, view=View(options.azimuth, options.elevation),
                           textures=folder, hardpoints=options.hardpoints)
    write_output(task, encode(picture, task.output.suffix))
    panels = len(lod_levels(sod)) or 1
    return WithWarnings(f"{task.path} -> {task.output} ({picture.width}x{picture.height}, "
                        f"{count(panels + (source is not None), 'panel')})", ())


def run(args: argparse.Namespace) -> int:
    """Render every input; exit status 1 when any failed, 2 for a bad command line."""
    from ...preview.picture import DEFAULT_VIEW, PICTURE_FORMATS
    if args.output and args.output != STDOUT and not output_is_folder(args.output):  # the runner refuses -o -
        suffix = Path(args.output).suffix.lower()
        if suffix not in PICTURE_FORMATS:
            print(f"sod render: -o {args.output}: cannot write {suffix or 'suffix-less'} pictures; "
                  f"name it {' or '.join(PICTURE_FORMATS)}", file=sys.stderr)
            return EXIT_USAGE
    for folder in args.textures:
        if not Path(folder).is_dir():
            print(f"sod render: --textures {folder}: not a folder", file=sys.stderr)
            return EXIT_USAGE
    if args.source is not None and not args.levels_sheet:
        print("sod render: --source goes with --levels-sheet", file=sys.stderr)
        return EXIT_USAGE
    if args.source is not None and not Path(args.source).is_file():
        print(f"sod render: --source {args.source}: no such file", file=sys.stderr)
        return EXIT_USAGE
    view = args.view or DEFAULT_VIEW
    options = RenderOptions(args.size, view.azimuth, view.elevation, args.wireframe, not args.no_hardpoints,
                            textures=tuple(args.textures), lod=args.lod, overlays=args.overlays, labels=args.labels,
                            verbose=args.verbose, levels_sheet=args.levels_sheet, source=args.source)
    return run_batch("render", args, render_file, options=options, suffix=SUFFIX, writes=PICTURE_FORMATS)
