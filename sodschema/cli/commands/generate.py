"""``sod generate``: write SOD files drawn from the schema's Hypothesis strategies.

``sod generate -n 100 --seed 7 --version 1.8 [--plausible | --structural] OUTDIR`` writes
``n`` distinct files into ``OUTDIR`` (made if missing), for testing other tools:

* **plausible** (the default): files the game could load: one root, parents before their
  children, face indices within the counts, lighting materials defined, names in the game's
  character set. What a reader, importer or exporter should handle correctly.
* **structural**: anything the layout can hold (any bytes in names, any float bits, any
  index): what a reader should survive without crashing.

The same arguments (seed, count, version, level, size knobs) give the same bytes, with the
same sodschema and Hypothesis versions (:func:`sodschema.derived.strategies.seeded_examples` says
why an installed and a checked-out sodschema may differ in a few files). Files are named
``sod-<version>-<level>-seed<seed>-<index>.sod``, so a run's names depend only on its
arguments; each is written atomically, and the run refuses to start when any of its names
already exists in ``OUTDIR`` unless ``--force``. Every file is parsed back before it is
written. Needs Hypothesis (``python3 -m pip install '.[generate]'`` in the checkout).
"""

from __future__ import annotations

import argparse
import inspect
import sys
from pathlib import Path

from ..exits import EXIT_FAILED, EXIT_OK, EXIT_USAGE
from ...codec import build, parse
from ...base.errors import SodError
from ...base.install import install_hint
from ...base.outputs import FILE_FORMATS, atomic_write, path_inside
from ...format.versions import REFERENCE_VERSION, supported
from ...base.words import count

HELP = "write reproducible generated SOD files (plausible or structural) for testing other tools"

ANY_VERSION = "any"
"""``--version any``: each file of any supported version."""


def _knobs() -> dict[str, int]:
    """The size knobs of :func:`sodschema.derived.strategies.sods` and their defaults, read from its
    signature, so a knob added there is an option here; empty without Hypothesis."""
    try:
        from ...derived.strategies import sods
    except ImportError:
        return {}
    return {name: p.default for name, p in inspect.signature(sods).parameters.items()
            if name.startswith("max_") and p.kind is p.KEYWORD_ONLY}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("outdir", metavar="OUTDIR", help="folder to write into (made if missing)")
    parser.add_argument("-n", "--count", type=int, default=100, metavar="N",
                        help="number of files (default: 100)")
    parser.add_argument("--seed", type=int, default=0, help="seed; the same seed gives the same files (default: 0)")
    parser.add_argument("--version", dest="sod_version", default=REFERENCE_VERSION,
                        choices=[*supported(), ANY_VERSION],
                        help=f"SOD version of the files, or '{ANY_VERSION}' (default: {REFERENCE_VERSION})")
    level = parser.add_mutually_exclusive_group()
    level.add_argument("--plausible", dest="plausible", action="store_true", default=True,
                       help="files the game could load (the default)")
    level.add_argument("--structural", dest="plausible", action="store_false",
                       help="anything the layout can hold: any name bytes, float bits and indices")
    for name, default in _knobs().items():
        parser.add_argument(f"--{name.replace('_', '-')}", dest=name, type=int, default=default, metavar="N",
                            help=f"size knob of sodschema.derived.strategies.sods (default: {default})")
    parser.add_argument("--force", action="store_true", help="overwrite files of the same names in OUTDIR")


def file_name(version: str, plausible: bool, seed: int, index: int, count: int) -> str:
    """The stable name of file ``index`` of a run of ``count`` files."""
    width = max(4, len(str(count - 1)))
    level = "plausible" if plausible else "structural"
    return f"sod-{version}-{level}-seed{seed}-{index:0{width}d}.sod"


def run(args: argparse.Namespace) -> int:
    try:
        from ...derived.strategies import seeded_examples, sod_files
    except ImportError as exc:
        print(f"sod generate: needs Hypothesis ({exc}); install it with {install_hint('generate')}",
              file=sys.stderr)
        return EXIT_FAILED
    if args.count < 0:
        print("sod generate: -n must be 0 or more", file=sys.stderr)
        return EXIT_USAGE
    version = None if args.sod_version == ANY_VERSION else args.sod_version
    knobs = {name: getattr(args, name) for name in _knobs()}
    try:
        strategy = sod_files(version, args.plausible, **knobs)
    except ValueError as exc:  # a knob the level cannot meet
        print(f"sod generate: {exc}", file=sys.stderr)
        return EXIT_USAGE

    folder = Path(args.outdir)
    if args.outdir == "-":
        print("sod generate: -: OUTDIR is a folder: the generated files are several, and binary, not for standard "
              "output; name a folder (./- for one named -)", file=sys.stderr)
        return EXIT_USAGE
    if folder.suffix.lower() in FILE_FORMATS and not folder.is_dir():  # `sod generate -n 1 ship.sod`
        print(f"sod generate: {args.outdir}: names a file, but OUTDIR is the folder the generated files go into "
              f"({file_name(args.sod_version, args.plausible, args.seed, 0, args.count)} first)", file=sys.stderr)
        return EXIT_USAGE
    try:
        folder.mkdir(parents=True, exist_ok=True)
        targets = [path_inside(folder, file_name(args.sod_version, args.plausible, args.seed, i, args.count))
                   for i in range(args.count)]
    except OSError as exc:
        print(f"sod generate: {exc}", file=sys.stderr)
        return EXIT_FAILED
    existing = [t for t in targets if t.exists()]
    if existing and not args.force:
        print(f"sod generate: {existing[0]} exists ({len(existing)} of the {count(len(targets), 'name')}); "
              "refusing to overwrite (use --force)", file=sys.stderr)
        return EXIT_FAILED

    try:
        files = seeded_examples(strategy, args.count, args.seed, key=lambda data: data)
    except ValueError as exc:
        print(f"sod generate: {exc}", file=sys.stderr)
        return EXIT_FAILED
    total = 0
    for target, data in zip(targets, files):
        try:
            parsed = parse(data)
            if build(parsed) != data:
                raise SodError("does not build back to the same bytes")
        except SodError as exc:  # a bug in the strategies or the codec, not in the input
            print(f"sod generate: internal error: generated {target.name} does not round-trip: {exc}",
                  file=sys.stderr)
            return EXIT_FAILED
        try:
            total += atomic_write(target, data)
        except OSError as exc:
            print(f"sod generate: {exc}", file=sys.stderr)
            return EXIT_FAILED
    level = "plausible" if args.plausible else "structural"
    if version is None:  # each file of a version drawn for it
        kind = f"{count(len(files), f'{level} SOD file')} (any version, {count(total, 'byte')})"
    else:
        kind = f"{count(len(files), f'{level} SOD {args.sod_version} file')} ({count(total, 'byte')})"
    print(f"{folder}: wrote {kind}, seed {args.seed}")
    return EXIT_OK
