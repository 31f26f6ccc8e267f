"""``sod ready``: a detailed model (glTF or SOD) made game-ready in one command.

``sod ready MODEL --game armada1|armada2 -o MODDIR [--triangles N] [--levels N] [--texture-size N]
[--atlas] [--like STOCK.sod] [--odf PLACE]... [--name NAME] [--textures DIR]... [--base DIR]... [--force] [-v]``

Writes the mod folder (``SOD/NAME.sod``, ``Textures/RGB/NAME.tga`` with its distant copies,
``ODF/NAME.odf`` with ``--like``) as :func:`sodschema.ready.pipeline.make_ready` makes it, prints
what it made (each level's triangles and geometric error, the textures, with ``-v`` every
note, the CPU time of each stage), then checks the folder as ``sod check`` would
(:func:`sodschema.ready.pipeline.check_folder`: ``--textures`` and ``--base`` as there, the ODF
against ``--odf``) and prints the findings. On a terminal, a stage still running after a
second is said on stderr. Files already in the folder are replaced only with ``--force``.
``docs/ready.md`` describes each stage.

Exit status: 1 when a finding is an error or the model cannot be made ready, 0 otherwise; 2
for a bad command line.
"""

from __future__ import annotations

import argparse
import sys
import threading
from pathlib import Path
from typing import Callable, TextIO

from ..exits import EXIT_FAILED, EXIT_OK, EXIT_USAGE
from ...base.errors import SodError
from ...base.words import count
from ._findings import FindingsReport

HELP = "make a detailed model (glTF or SOD) game-ready: levels of detail, textures, hardpoints, a mod folder, checked"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """``MODEL --game G -o MODDIR [options]``."""
    from ...ready.pipeline import GAMES

    parser.add_argument("model", metavar="MODEL", help="a .glb, .gltf or .sod file")
    parser.add_argument("--game", required=True, choices=sorted(GAMES),
                        help="the game: its SOD version, triangle budget, levels and texture size")
    parser.add_argument("-o", "--output", required=True, metavar="MODDIR", help="the mod folder to write")
    defaults = "; ".join(f"{key} {g.triangles} triangles, {g.levels} level{'s' if g.levels > 1 else ''}, "
                         f"textures {g.texture_size}" for key, g in GAMES.items())
    parser.add_argument("--triangles", type=int, metavar="N",
                        help=f"the most detailed level's triangles (defaults: {defaults})")
    parser.add_argument("--levels", type=int, metavar="N", help="levels of detail, each about half the one above")
    parser.add_argument("--texture-size", type=int, metavar="N",
                        help="the longest side of a texture (a power of two at most N)")
    parser.add_argument("--atlas", action="store_true",
                        help="bake the textures of a model of more than 4 into one (xatlas lays out the charts)")
    parser.add_argument("--like", metavar="STOCK.sod",
                        help="take the hardpoints, damage points and emitters of this stock ship; its ODF is "
                             "read from the --odf places")
    parser.add_argument("--odf", action="append", default=[], metavar="PLACE",
                        help="the game's ODFs: a folder, an .odf file or a .zfs archive (repeatable)")
    parser.add_argument("--name", help="the mod's file name (default: the model's)")
    parser.add_argument("--textures", action="append", default=[], metavar="DIR",
                        help="texture folders: a SOD model's pictures, and the check's (repeatable)")
    parser.add_argument("--base", action="append", default=[], metavar="DIR",
                        help="the base game's SOD files for the check (lighting materials; repeatable)")
    parser.add_argument("--force", action="store_true", help="replace files already in the mod folder")
    parser.add_argument("-v", "--verbose", action="store_true", help="print every note")


PROGRESS_AFTER = 1.0
"""Seconds a stage runs before the progress line says it."""


class _Progress:
    """Says on ``stream`` (stderr), when it is a terminal, a stage still running after
    ``after`` seconds. ``timer`` makes the timer that says it (:class:`threading.Timer`'s
    signature): tests give one they fire themselves."""

    def __init__(self, stream: TextIO | None = None, *, after: float = PROGRESS_AFTER,
                 timer: Callable[..., threading.Timer] = threading.Timer) -> None:
        self.stream = sys.stderr if stream is None else stream
        self.after, self.make_timer = after, timer
        self.timer: threading.Timer | None = None
        self.on = bool(getattr(self.stream, "isatty", lambda: False)())

    def __call__(self, stage: str) -> None:
        self.stop()
        if self.on:
            self.timer = self.make_timer(self.after, self.say, args=(stage,))
            self.timer.daemon = True
            self.timer.start()

    def say(self, stage: str) -> None:
        print(f"sod ready: {stage} ...", file=self.stream, flush=True)

    def stop(self) -> None:
        if self.timer is not None:
            self.timer.cancel()
            self.timer = None


def run(args: argparse.Namespace) -> int:
    """Make the mod folder, print what was made and the check's findings; the exit status."""
    from ...ready.pipeline import check_folder, make_ready

    err = sys.stderr
    for option in ("triangles", "levels", "texture_size"):
        value = getattr(args, option)
        if value is not None and value < 1:
            print(f"sod ready: --{option.replace('_', '-')} {value}: at least 1", file=err)
            return EXIT_USAGE
    for place in [*args.textures, *args.base]:
        if not Path(place).exists():
            print(f"sod ready: {place}: no such folder", file=err)
            return EXIT_USAGE
    if not Path(args.model).is_file():
        print(f"sod ready: {args.model}: no such file", file=err)
        return EXIT_USAGE
    progress = _Progress()
    try:
        ready = make_ready(args.model, args.output, game=args.game, triangles=args.triangles, levels=args.levels,
                           texture_size=args.texture_size, name=args.name, textures=args.textures, like=args.like,
                           odf=args.odf, atlas=args.atlas, progress=progress, force=args.force)
        progress("check")
        found = check_folder(ready, textures=args.textures, base=args.base, odf=args.odf)
    except (SodError, OSError) as exc:
        print(f"sod ready: {args.model}: {exc}", file=err)
        return EXIT_FAILED
    finally:
        progress.stop()
    print(f"{args.model} -> {ready.sod_path} (SOD {ready.sod.version}, {count(len(ready.sod.nodes), 'node')}, "
          f"{count(len(ready.textures), 'texture file')}" + (f", {ready.odf_path}" if ready.odf_path else "") + ")")
    for line in ready.levels.summary:
        print(f"  {line}")
    if ready.builders:
        print(f"  built by: {', '.join(ready.builders)} (add {ready.name} to their buildItem lines)")
    rest = [n for n in ready.notes if n not in ready.levels.summary]
    shown = rest if args.verbose else [n for n in rest if n.startswith("texture ")
                                             and "material's colour" in n]
    for note in shown:
        print(f"  {note}")
    print("  CPU: " + ", ".join(f"{stage} {seconds:.2f} s" for stage, seconds in ready.cpu.items()))
    report = FindingsReport("ready", as_json=False, strict=False, quiet=False)
    for name, findings in found.items():
        report.add(name, None, findings)
    return EXIT_FAILED if report.finish() else EXIT_OK
