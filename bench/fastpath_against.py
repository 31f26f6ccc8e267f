"""Benchmark: this checkout's generated parse, build and sizeof against a revision's, in one process.

Usage (from the repository root)::

    SOD_CORPUS=../shared/corpus python3 bench/fastpath_against.py --against e4b3897 [--rounds 7]

The revision's ``sodschema/codec/fastpath.py`` and the ``fast*.py`` modules beside it (from
``git show``) are loaded beside this checkout's, over this checkout's schema, so only the generator differs. Both must give the
same objects and bytes on every parseable corpus file (checked first). Then ``--rounds``
interleaved rounds (after a warm-up), each timing one pass over the corpus of: the revision's
and this checkout's generated parse, build and sizeof, and the floor of ``bench/bench.py``
(copy the bytes and ``numpy.frombuffer`` every array; build: join the pieces). Samples are CPU
time with garbage collection paused; ratios are the median over rounds of the ratio within a
round, so the machine's load cancels as far as it can. A revision whose generator does not
fit this checkout's schema modules fails to load: compare nearby revisions.
"""

from __future__ import annotations

import argparse
import importlib.util
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(HERE))
sys.path.insert(0, str(ROOT))

import bench  # noqa: E402
import sodschema  # noqa: E402
from sodschema.codec import fastpath  # noqa: E402
from sodschema.format.schema import SOD  # noqa: E402


def _generator(rev: str):
    """The fast path of git revision ``rev`` (its ``sodschema/codec/fastpath.py`` and the
    ``fast*.py`` modules beside it, which later revisions split it into), loaded beside ours
    as the package ``sodschema._codec_against``, so its relative imports find its own modules
    and this checkout's schema."""
    names = subprocess.run(["git", "-C", str(ROOT), "ls-tree", "--name-only", rev, "sodschema/codec/"],
                           capture_output=True, check=True, text=True).stdout.split()
    folder = Path(tempfile.mkdtemp(prefix="fastpath-against-"))
    try:
        (folder / "__init__.py").write_text("")
        for name in names:
            if Path(name).name.startswith("fast") and name.endswith(".py"):
                text = subprocess.run(["git", "-C", str(ROOT), "show", f"{rev}:{name}"],
                                      capture_output=True, check=True).stdout
                (folder / Path(name).name).write_bytes(text)
        package = "sodschema._codec_against"
        for key in [k for k in sys.modules if k == package or k.startswith(package + ".")]:
            del sys.modules[key]
        spec = importlib.util.spec_from_file_location(package, folder / "__init__.py",
                                                      submodule_search_locations=[str(folder)])
        assert spec is not None and spec.loader is not None
        sys.modules[package] = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(sys.modules[package])
        return importlib.import_module(package + ".fastpath")
    finally:
        shutil.rmtree(folder)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--against", required=True, help="the git revision whose generator is compared")
    ap.add_argument("--rounds", type=int, default=7)
    ap.add_argument("--every", type=int, default=1, help="every N-th corpus file (default: all)")
    args = ap.parse_args(argv)
    corpus = os.environ.get("SOD_CORPUS")
    if not corpus or not (Path(corpus) / "MANIFEST.tsv").is_file():
        print("SOD_CORPUS must name the corpus folder (with MANIFEST.tsv)", file=sys.stderr)
        return 2
    files = bench.load_corpus(Path(corpus), every=args.every)
    datas = [d for _, d in files]
    sods = [sodschema.parse(d) for d in datas]
    versions = sorted({s.version for s in sods})
    theirs = _generator(args.against)
    codecs = {"them": {v: theirs.FastCodec(SOD, v, {"trailing": "error"}) for v in versions},
              "us": {v: fastpath.FastCodec(SOD, v, {"trailing": "error"}) for v in versions}}
    for (name, data), sod in zip(files, sods):
        for label, by_version in codecs.items():
            codec = by_version[sod.version]
            got, end = codec.parse(data)
            assert end == len(data) and got == sod, f"{name}: {label} parse"
            assert bytes(codec.build(sod)) == data and codec.size(sod) == len(data), f"{name}: {label} build, size"
    regions = [bench.array_regions(d) for d in datas]
    pieces = [bench.floor_pieces(d, r) for d, r in zip(datas, regions)]
    by_file = list(zip(datas, sods))
    stages = {}
    for label, by_version in codecs.items():
        stages[f"parse {label}"] = (lambda x, c=by_version: c[x[1].version].parse(x[0]), by_file)
        stages[f"build {label}"] = (lambda x, c=by_version: bytes(c[x[1].version].build(x[1])), by_file)
        stages[f"sizeof {label}"] = (lambda x, c=by_version: c[x[1].version].size(x[1]), by_file)
    stages["parse floor"] = (bench.floor_parse, list(zip(datas, regions)))
    stages["build floor"] = (bench.floor_build, pieces)
    times = bench.interleaved(stages, args.rounds)

    ratio = bench.round_ratio
    print(f"corpus: {len(files)} files, {sum(map(len, datas)):,} bytes; both generators checked equal on every file")
    print(f"python {sys.version.split()[0]}, {os.cpu_count()} CPUs; {args.rounds} interleaved rounds, CPU time, "
          f"gc paused; load average {os.getloadavg()[0]:.1f} at the end")
    print(f"\n  {'stage':<16} {'median ms':>10}  (min to max)")
    for stage, samples in times.items():
        label = stage.replace("them", args.against).replace("us", "this checkout")
        print(f"  {label:<28} {statistics.median(samples) * 1000:8.1f}  ({min(samples) * 1000:.1f} to {max(samples) * 1000:.1f})")
    print(f"\n  {'':<10} {args.against + ' / floor':>16} {'this / floor':>14} {'speed-up':>10}")
    for op in ("parse", "build"):
        them, us, floor = times[f"{op} them"], times[f"{op} us"], times[f"{op} floor"]
        print(f"  {op:<10} {ratio(them, floor):15.2f}x {ratio(us, floor):13.2f}x {ratio(them, us):9.2f}x")
    print(f"  {'sizeof':<10} {'/ build ' + format(1 / ratio(times['build them'], times['sizeof them']), '.2f'):>16}"
          f" {'/ build ' + format(1 / ratio(times['build us'], times['sizeof us']), '.2f'):>14}"
          f" {ratio(times['sizeof them'], times['sizeof us']):9.2f}x")
    return 0


if __name__ == "__main__":
    sys.exit(main())
