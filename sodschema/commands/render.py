"""``sod render``: a PNG preview of each SOD file (see :mod:`sodschema.render`)."""

from __future__ import annotations

import argparse
import sys
from dataclasses import dataclass

from ..codec import load
from ._batch import Task, add_batch_arguments, run_batch, write_output

HELP = "draw a PNG preview of SOD files (shaded or wireframe, hardpoints marked)"

SUFFIX = ".png"


@dataclass(frozen=True)
class RenderOptions:
    """The picture every file of one ``sod render`` run gets (picklable for the workers)."""

    size: tuple[int, int]
    azimuth: float
    elevation: float
    wireframe: bool
    hardpoints: bool


def _size(text: str) -> tuple[int, int]:
    from ..render import parse_size

    try:
        return parse_size(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def _view(text: str):
    from ..render import parse_view

    try:
        return parse_view(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """``FILE... [-o PATH] [--wireframe] [--size WxH] [--view VIEW] [--no-hardpoints]``."""
    parser.add_argument("--wireframe", action="store_true", help="draw every triangle edge instead of shading")
    parser.add_argument("--size", type=_size, default=(800, 600), metavar="WxH",
                        help="picture size in pixels (default: 800x600)")
    parser.add_argument("--view", type=_view, default=None, metavar="VIEW",
                        help="three-quarter (default), front, back, left, right, top, bottom, or "
                             "AZIMUTH,ELEVATION in degrees (azimuth 0 = front, 90 = right side)")
    parser.add_argument("--no-hardpoints", action="store_true", help="do not mark the hardpoints")
    add_batch_arguments(parser, outputs=SUFFIX)


def render_file(task: Task) -> str:
    """Render one file to the task's output; the line to print. Runs in a worker process."""
    from ..render import View, render_png

    options: RenderOptions = task.options
    sod = load(task.path)
    png = render_png(sod, size=options.size, view=View(options.azimuth, options.elevation),
                     wireframe=options.wireframe, hardpoints=options.hardpoints)
    write_output(task, png)
    width, height = options.size
    return f"{task.path} -> {task.output} ({width}x{height})"


def run(args: argparse.Namespace) -> int:
    """Render every input; exit status 1 when any failed."""
    try:
        from ..render import DEFAULT_VIEW
    except ImportError as exc:
        print(f"sod render: {exc}", file=sys.stderr)
        return 1
    view = args.view or DEFAULT_VIEW
    options = RenderOptions(args.size, view.azimuth, view.elevation, args.wireframe, not args.no_hardpoints)
    return run_batch("render", args, render_file, options=options, suffix=SUFFIX)
