"""Benchmark: parse, build and sizeof of the whole corpus, against three baselines; glTF export and import.

Usage (from the repository root)::

    SOD_CORPUS=../shared/corpus python3 bench/bench.py            # the full run (a few minutes)
    SOD_CORPUS=../shared/corpus python3 bench/bench.py --quick    # a correctness smoke run
    SOD_CORPUS=../shared/corpus python3 bench/bench.py --gltf     # only glTF export and import

Approaches, each checked for correct output on every file before it is timed:

* ``sodschema``: the library as users call it (the generated fast path, with the
  interpreted schema behind it);
* ``interpreted``: the library with the fast path switched off (``fastpath.ENABLED``);
* (a) ``handwritten``: ``bench/handwritten.py``, one ``struct`` call per field and per vertex;
* (b) ``plain construct``: ``bench/plain_construct.py``, the schema derived into stock
  construct with no bulk arrays and no compilation;
* (c) ``floor``: copying the file's bytes plus ``numpy.frombuffer`` over its arrays (parse),
  joining the file's pieces and its arrays' buffers (build): the least a full decode or
  encode must cost;
* ``size-only (exp.)``: ``bench/size_only.py``, a size program that checks nothing (an
  experiment beside sizeof, which must check what build checks).

Each sample is one pass over the whole corpus with garbage collection paused, timed as the
CPU time of the process (a shared machine's wall clock also counts waits for a core); samples
of the approaches are interleaved round by round; the table shows the median and the spread
(min to max). Ratios are medians of the same run. Also measured: import time of
``sodschema`` and start-up of ``sod info`` (fresh processes, median, interleaved; as this
environment runs them and with bytecode cached as from an installed package), and the peak
memory (tracemalloc) of parsing the largest corpus file.

glTF (when the ``gltf`` extra is installed): export (``to_gltf``, objects -> one GLB in
memory) and import (``from_gltf``, GLB -> objects) over the same files, beside parse and
build, as MB of SOD per second; each file's import is checked to build back to the file
before it is timed. Also the CPU time of importing the largest file alone (median of many).
The exit status is 0 when every approach's output was correct; the targets are reported,
never enforced.
"""

from __future__ import annotations

import argparse
import contextlib
import csv
import gc
import importlib.util
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
import tracemalloc
from pathlib import Path
from typing import Any, Callable, Iterator

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(HERE))
sys.path.insert(0, str(ROOT))

import sodschema  # noqa: E402
from sodschema.derived import hexview  # noqa: E402
from sodschema.codec import fastpath  # noqa: E402

import handwritten  # noqa: E402
from plain_construct import PLAIN_SOD  # noqa: E402
from size_only import size_only  # noqa: E402

UNSUPPORTED = {"1.0", "1.2"}


# --------------------------------------------------------------------------------------------
# the corpus


def load_corpus(root: Path, every: int = 1) -> list[tuple[str, bytes]]:
    """(name, bytes) of the supported corpus files, every ``every``-th one."""
    with (root / "MANIFEST.tsv").open(newline="") as f:
        rows = [r for r in csv.DictReader(f, delimiter="\t") if r["version"] not in UNSUPPORTED]
    return [(r["file"], (root / r["file"]).read_bytes()) for r in rows[::every]]


def interpreted(call: Callable, *args: Any) -> Any:
    saved = fastpath.ENABLED
    fastpath.ENABLED = False
    try:
        return call(*args)
    finally:
        fastpath.ENABLED = saved


# --------------------------------------------------------------------------------------------
# the floor: where the arrays are, from the schema walk of sodschema.derived.hexview (untimed)


def array_regions(data: bytes) -> list[tuple[int, np.dtype, int]]:
    """(offset, dtype, element count) of every array of a file: bulk arrays and fixed items."""
    regions: list[tuple[int, np.dtype, int]] = []
    last_path = None
    for span in hexview.explain(data).spans:
        if not isinstance(span.value, np.ndarray):
            last_path = None
            continue
        path = span.path.rsplit("[", 1)[0] if span.path.endswith("]") else span.path
        count = span.value.size
        if regions and path == last_path and regions[-1][0] + regions[-1][2] * span.value.itemsize == span.start:
            start, dtype, n = regions[-1]
            regions[-1] = (start, dtype, n + count)
        else:
            regions.append((span.start, span.value.dtype, count))
        last_path = path
    return regions


def floor_parse(item: tuple[bytes, list]) -> list[np.ndarray]:
    data, regions = item
    copy = bytes(bytearray(data))
    return [np.frombuffer(copy, dtype, count, offset) for offset, dtype, count in regions]


def floor_pieces(data: bytes, regions: list) -> list:
    """The file as pieces: the bytes between arrays, and each array (as numpy, to be joined)."""
    pieces: list = []
    at = 0
    for offset, dtype, count in regions:
        if offset > at:
            pieces.append(data[at:offset])
        array = np.frombuffer(data, dtype, count, offset).copy()
        pieces.append(array)
        at = offset + array.nbytes
    if at < len(data):
        pieces.append(data[at:])
    return pieces


def floor_build(pieces: list) -> bytes:
    return b"".join(pieces)


# --------------------------------------------------------------------------------------------
# correctness checks (before timing)


def check_sod(name: str, data: bytes) -> Any:
    sod = sodschema.parse(data)
    slow = interpreted(sodschema.parse, data)
    assert sod == slow, f"{name}: fast and interpreted parse differ"
    assert sodschema.build(sod) == data, f"{name}: build is not the file"
    assert interpreted(sodschema.build, sod) == data, f"{name}: interpreted build is not the file"
    assert sodschema.sizeof(sod) == len(data) == interpreted(sodschema.sizeof, sod), f"{name}: sizeof"
    assert size_only(sod) == len(data), f"{name}: size-only experiment"
    return sod


def _mesh_arrays(sod) -> list[bytes]:
    return [n.mesh.vertices.tobytes() for n in sod.nodes if n.mesh is not None]


def check_handwritten(name: str, data: bytes, sod) -> dict:
    obj = handwritten.read_sod(data)
    assert handwritten.write_sod(obj) == data, f"{name}: handwritten round trip"
    assert [n["name"].decode("latin-1") for n in obj["nodes"]] == [n.name for n in sod.nodes], name
    got = [np.array(n["mesh"]["vertices"], "<f4").reshape(-1, 3).tobytes() for n in obj["nodes"] if "mesh" in n]
    assert got == _mesh_arrays(sod), f"{name}: handwritten vertices"
    return obj


def check_plain(name: str, data: bytes, sod) -> Any:
    obj = PLAIN_SOD.parse(data)
    assert PLAIN_SOD.build(obj) == data, f"{name}: plain construct round trip"
    assert [n.name for n in obj.nodes] == [n.name for n in sod.nodes], name
    got = [np.array(n.mesh.vertices, "<f4").reshape(-1, 3).tobytes() for n in obj.nodes if n.mesh is not None]
    assert got == _mesh_arrays(sod), f"{name}: plain construct vertices"
    return obj


def check_floor(name: str, data: bytes, sod, regions: list, pieces: list) -> None:
    arrays = floor_parse((data, regions))
    vertex_bytes = {a.tobytes() for a in arrays}
    for expected in _mesh_arrays(sod):
        assert not expected or expected in vertex_bytes, f"{name}: floor misses a vertex array"
    assert floor_build(pieces) == data, f"{name}: floor pieces are not the file"


# --------------------------------------------------------------------------------------------
# timing


def sample(call: Callable, items: list) -> float:
    """CPU seconds of one pass of ``call`` over ``items``, garbage collection paused.

    CPU time of this process (``time.process_time``), not the wall clock: on a shared
    machine the wall clock also counts the time spent waiting for a core, which varies from
    one second to the next and blurs the ratios.
    """
    gc.collect()
    gc.disable()
    try:
        start = time.process_time()
        for item in items:
            call(item)
        return time.process_time() - start
    finally:
        gc.enable()


def interleaved(approaches: dict[str, tuple[Callable, list]], repeats: int) -> dict[str, list[float]]:
    """``repeats`` rounds after a warm-up; each round times every approach once, in a rotating order."""
    times: dict[str, list[float]] = {name: [] for name in approaches}
    names = list(approaches)
    for call, items in approaches.values():  # one untimed pass each: caches and code warm
        for item in items:
            call(item)
    for r in range(repeats):
        order = names[r % len(names):] + names[: r % len(names)]
        for name in order:
            call, items = approaches[name]
            times[name].append(sample(call, items))
    return times


def fresh_processes(commands: dict[Any, tuple[list[str], dict[str, str | None]]],
                    repeats: int) -> dict[Any, tuple[list[float], list[float]]]:
    """Wall-clock and CPU (user + system) seconds of ``repeats`` runs of a fresh process for
    each command ``label: (args, env)``, after one untimed round; the rounds are interleaved,
    so that a change in the machine's load falls on every command alike.

    ``env``: variables to set (``None``: to unset) beside ``PYTHONPATH``. The CPU time is what
    the process itself costs, its threads included; on a busy machine the wall time also
    holds the time it waited for a core.
    """
    envs = {}
    for label, (_, env) in commands.items():
        full = dict(os.environ, PYTHONPATH=str(ROOT))
        for name, value in env.items():
            if value is None:
                full.pop(name, None)
            else:
                full[name] = value
        envs[label] = full
    times: dict[Any, tuple[list[float], list[float]]] = {label: ([], []) for label in commands}
    for r in range(repeats + 1):
        for label, (args, _) in commands.items():
            before = resource.getrusage(resource.RUSAGE_CHILDREN)
            start = time.perf_counter()
            subprocess.run(args, check=True, stdout=subprocess.DEVNULL, env=envs[label], cwd=ROOT)
            wall = time.perf_counter() - start
            after = resource.getrusage(resource.RUSAGE_CHILDREN)
            if r:  # the first round warms the caches (files, and the bytecode of cached_bytecode)
                times[label][0].append(wall)
                times[label][1].append(after.ru_utime - before.ru_utime + after.ru_stime - before.ru_stime)
    return times


@contextlib.contextmanager
def cached_bytecode() -> Iterator[dict[str, str | None]]:
    """The ``env`` of :func:`fresh_processes` under which Python reads compiled bytecode, as
    it does from an installed package (pip compiles the modules when it installs them), even
    where ``PYTHONDONTWRITEBYTECODE`` is set and the checkout has no ``__pycache__``: a
    temporary ``PYTHONPYCACHEPREFIX`` that the untimed first round fills. Nothing is written
    into the checkout or the installed packages."""
    with tempfile.TemporaryDirectory(prefix="sod-bench-pycache-") as folder:
        yield {"PYTHONDONTWRITEBYTECODE": None, "PYTHONPYCACHEPREFIX": folder}


def bytecode_note() -> str:
    """Whether this environment's processes compile sodschema from source at every start."""
    cached = Path(importlib.util.cache_from_source(str(ROOT / "sodschema" / "__init__.py"))).is_file()
    if os.environ.get("PYTHONDONTWRITEBYTECODE") and not cached:
        return "PYTHONDONTWRITEBYTECODE is set and sodschema has no __pycache__: compiled from source at every start"
    return "bytecode cached" if cached else "bytecode written on the first run"


def startup_table(commands: dict[str, list[str]], repeats: int) -> dict[str, tuple[float, float, float, float]]:
    """Time fresh processes of ``commands`` as this environment runs them and with bytecode
    cached (:func:`cached_bytecode`), print the table, and return, for each label, the
    medians ``(wall, CPU, wall cached, CPU cached)`` in seconds."""
    med = statistics.median
    with cached_bytecode() as env:
        runs = fresh_processes({(label, cached): (args, env if cached else {})
                                for label, args in commands.items() for cached in (False, True)}, repeats)
    out = {label: (med(runs[label, False][0]), med(runs[label, False][1]),
                   med(runs[label, True][0]), med(runs[label, True][1])) for label in commands}
    print(f"\nstart-up (fresh processes, median of {repeats}, interleaved; wall clock, and CPU time of the process)")
    print(f"  {'':<38} {'as run here':>25}   {'bytecode cached':>25}")
    for label, (wall, cpu, cwall, ccpu) in out.items():
        print(f"  {label:<38} {wall * 1000:6.0f} ms wall {cpu * 1000:5.0f} ms CPU"
              f"   {cwall * 1000:6.0f} ms wall {ccpu * 1000:5.0f} ms CPU")
    print(f"  (as run here: {bytecode_note()}; bytecode cached: as from an installed package)")
    return out


def peak_memory(data: bytes) -> tuple[int, int]:
    """(peak, kept) bytes traced while parsing ``data`` (code generation done beforehand)."""
    sodschema.parse(data)
    gc.collect()
    tracemalloc.start()
    try:
        sod = sodschema.parse(data)
        kept, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    del sod
    return peak, kept


# --------------------------------------------------------------------------------------------
# report


def spread(times: list[float]) -> str:
    return f"{statistics.median(times) * 1000:9.1f} ms  ({min(times) * 1000:.1f} to {max(times) * 1000:.1f})"


def table(title: str, times: dict[str, list[float]], mbytes: float, files: int, ours: str) -> None:
    print(f"\n{title}")
    print(f"  {'approach':<18} {'median (min to max)':<34} {'MB/s':>8} {'files/s':>9} {'x ' + ours:>10}")
    mine = statistics.median(times[ours])
    for name, t in times.items():
        m = statistics.median(t)
        print(f"  {name:<18} {spread(t):<34} {mbytes / m:8.1f} {files / m:9.0f} {m / mine:10.2f}")


def round_ratio(slow: list[float], fast: list[float]) -> float:
    """The median over rounds of ``slow / fast`` measured in the same round: the two samples
    of a round are seconds apart, so a change of machine load cancels out."""
    return statistics.median(s / f for s, f in zip(slow, fast))


def target(label: str, slow: list[float], fast: list[float], want: float, at_most: bool = False) -> bool:
    """Print ``slow / fast`` (the median over rounds of the ratio within a round) beside its
    target: at least ``want``, or with ``at_most`` at most ``want``."""
    ratio = round_ratio(slow, fast)
    ok = ratio <= want if at_most else ratio >= want
    print(f"  {label:<50} {ratio:7.2f}x  (of medians {statistics.median(slow) / statistics.median(fast):5.2f}x)"
          f"  target {'<=' if at_most else '>='} {want:g}x: {'met' if ok else 'NOT met'}")
    return ok


def met(ok: bool) -> str:
    return "met" if ok else "NOT met"


def gltf_section(files: list, sods: list, mbytes: float, repeats: int,
                 quick: bool) -> tuple[list[float], dict[str, list[float]]] | None:
    """Export and import throughput beside parse and build: the largest file's import CPU
    times, and the samples of each stage."""
    try:
        from sodschema.gltf import from_gltf, to_gltf
    except ImportError:
        print("\nglTF: skipped (the gltf extra, pygltflib, is not installed)")
        return None
    glbs = []
    for (name, data), sod in zip(files, sods):
        glb = to_gltf(sod, binary=True).files["model.glb"]
        assert sodschema.build(from_gltf(glb).sod) == data, f"{name}: glTF import of the export is not the file"
        glbs.append(glb)
    export = lambda s: to_gltf(s, binary=True)  # noqa: E731
    times = interleaved({
        "sodschema parse": (sodschema.parse, [d for _, d in files]),
        "sodschema build": (sodschema.build, sods),
        "glTF export": (export, sods),
        "glTF import": (from_gltf, glbs),
    }, repeats)
    table("glTF (MB of SOD per second; export: objects -> GLB, import: GLB -> objects)", times, mbytes,
          len(files), "sodschema parse")
    print(f"  export / build {round_ratio(times['glTF export'], times['sodschema build']):.1f}x, "
          f"import / parse {round_ratio(times['glTF import'], times['sodschema parse']):.1f}x (medians over rounds)")
    k = max(range(len(files)), key=lambda i: len(files[i][1]))
    largest = []
    for _ in range(5 if quick else 21):
        largest.append(sample(from_gltf, [glbs[k]]))
    print(f"  import of the largest file ({files[k][0]}, {len(files[k][1]):,} bytes of SOD, {len(glbs[k]):,} of GLB): "
          f"median {statistics.median(largest) * 1000:.1f} ms CPU ({min(largest) * 1000:.1f} to {max(largest) * 1000:.1f})")
    return largest, times


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="a smoke run: every 10th file, one sample, correctness first")
    ap.add_argument("--repeats", type=int, default=None, help="samples per approach (default 7, --quick 1)")
    ap.add_argument("--gltf", action="store_true", help="only the glTF export and import, beside parse and build")
    args = ap.parse_args(argv)
    corpus = os.environ.get("SOD_CORPUS")
    if not corpus or not (Path(corpus) / "MANIFEST.tsv").is_file():
        print("SOD_CORPUS must name the corpus folder (with MANIFEST.tsv)", file=sys.stderr)
        return 2
    repeats = args.repeats or (1 if args.quick else 7)
    files = load_corpus(Path(corpus), every=10 if args.quick else 1)
    total = sum(len(d) for _, d in files)
    mbytes = total / 1e6

    if args.gltf:
        sods = [check_sod(name, data) for name, data in files]
        print(f"corpus: {len(files)} files, {total:,} bytes; python {sys.version.split()[0]}, {os.cpu_count()} CPUs; "
              f"{repeats} interleaved samples each; times are CPU time of the process")
        gltf = gltf_section(files, sods, mbytes, repeats, quick=args.quick)
        if gltf is not None:
            largest = gltf[0]
            print(f"  {'glTF import of the largest file (CPU time)':<50} {statistics.median(largest):6.3f} s   "
                  f"target < 0.2 s: {'met' if statistics.median(largest) < 0.2 else 'NOT met'}")
        return 0

    # correctness of every approach on every file, before any timing
    sods, hand, plains, floor_items, pieces = [], [], [], [], []
    for name, data in files:
        sod = check_sod(name, data)
        regions = array_regions(data)
        sods.append(sod)
        hand.append(check_handwritten(name, data, sod))
        plains.append(check_plain(name, data, sod))
        floor_items.append((data, regions))
        pieces.append(floor_pieces(data, regions))
        check_floor(name, data, sod, regions, pieces[-1])
    datas = [d for _, d in files]
    print(f"corpus: {len(files)} files, {total:,} bytes; every approach checked correct on every file")
    print(f"python {sys.version.split()[0]}, {os.cpu_count()} CPUs; {repeats} interleaved samples each, gc paused per sample;"
          " times are CPU time of the process")

    slow_parse = lambda d: interpreted(sodschema.parse, d)  # noqa: E731
    slow_build = lambda s: interpreted(sodschema.build, s)  # noqa: E731
    slow_size = lambda s: interpreted(sodschema.sizeof, s)  # noqa: E731
    parse = interleaved({
        "sodschema": (sodschema.parse, datas),
        "interpreted": (slow_parse, datas),
        "(a) handwritten": (handwritten.read_sod, datas),
        "(b) plain construct": (PLAIN_SOD.parse, datas),
        "(c) floor": (floor_parse, floor_items),
    }, repeats)
    build = interleaved({
        "sodschema": (sodschema.build, sods),
        "interpreted": (slow_build, sods),
        "(a) handwritten": (handwritten.write_sod, hand),
        "(b) plain construct": (PLAIN_SOD.build, plains),
        "(c) floor": (floor_build, pieces),
    }, repeats)
    size = interleaved({
        "sodschema": (sodschema.sizeof, sods),
        "interpreted": (slow_size, sods),
        "sodschema build": (sodschema.build, sods),
        "size-only (exp.)": (size_only, sods),
    }, repeats)
    table("parse (bytes -> objects)", parse, mbytes, len(files), "sodschema")
    table("build (objects -> bytes)", build, mbytes, len(files), "sodschema")
    table("sizeof (objects -> size)", size, mbytes, len(files), "sodschema")

    gltf = gltf_section(files, sods, mbytes, repeats, quick=args.quick)

    n = 3 if args.quick else 9
    script = Path(sys.executable).with_name("sod")  # the console script, as users start it
    sod_cmd = [str(script)] if script.is_file() else [sys.executable, "-m", "sodschema"]
    started = startup_table({
        "python -c pass": [sys.executable, "-c", "pass"],
        "python -c 'import sodschema'": [sys.executable, "-c", "import sodschema"],
        "sod info examples/shuttle.sod": [*sod_cmd, "info", "examples/shuttle.sod"],
    }, n)
    info = started["sod info examples/shuttle.sod"]
    bare, imp = started["python -c pass"], started["python -c 'import sodschema'"]
    print(f"  the import itself: ~{(imp[0] - bare[0]) * 1000:.0f} ms wall as run here, "
          f"~{(imp[2] - bare[2]) * 1000:.0f} ms with bytecode cached")

    name, largest = max(files, key=lambda f: len(f[1]))
    peak, kept = peak_memory(largest)
    print(f"\nmemory: parsing the largest file ({name}, {len(largest):,} bytes)")
    print(f"  peak traced {peak:,} bytes = {peak / len(largest):.2f}x the file; result holds {kept:,} bytes;"
          f" peak beyond the result {(peak - kept) / len(largest):.2f}x the file")

    print(f"\ntargets of issue 28 (median over rounds of the ratio within a round; ratio of the medians in brackets;"
          f" load average {os.getloadavg()[0]:.1f} at the end of the run)")
    target("parse: sodschema / floor (c)", parse["sodschema"], parse["(c) floor"], 2, at_most=True)
    target("build: sodschema / floor (c)", build["sodschema"], build["(c) floor"], 3, at_most=True)
    target("sizeof: sodschema sizeof / sodschema build", size["sodschema"], size["sodschema build"], 0.5, at_most=True)
    beyond = (peak - kept) / len(largest)
    print(f"  {'memory: parse peak beyond the result / the file':<50} {beyond:7.2f}x"
          f"{'':27}target < 2x: {met(beyond < 2)}")
    if gltf is not None:
        for stage in ("glTF export", "glTF import"):
            rate = mbytes / statistics.median(gltf[1][stage])
            print(f"  {stage + ' (MB of SOD per CPU second)':<50} {rate:7.2f}{'':28}target >= 10: {met(rate >= 10)}")
    print(f"  {'sod info start-up (wall clock)':<50} {info[0]:7.2f} s{'':26}target < 0.2 s: {met(info[0] < 0.2)}"
          f" (CPU {info[1]:.2f} s); with bytecode cached {info[2]:.2f} s: {met(info[2] < 0.2)} (CPU {info[3]:.2f} s)")

    print("\nearlier targets (issue 7; the same ratios)")
    target("parse: handwritten (a) / sodschema", parse["(a) handwritten"], parse["sodschema"], 3)
    target("build: handwritten (a) / sodschema", build["(a) handwritten"], build["sodschema"], 3)
    target("sizeof: sodschema build / sodschema sizeof", size["sodschema build"], size["sodschema"], 10)
    ratio = round_ratio(size["sodschema build"], size["size-only (exp.)"])
    print(f"  {'  (experiment: build / unchecked size-only program)':<50} {ratio:7.1f}x  (not what sizeof runs: bench/size_only.py)")
    target("parse: plain construct (b) / sodschema", parse["(b) plain construct"], parse["sodschema"], 20)
    target("build: plain construct (b) / sodschema", build["(b) plain construct"], build["sodschema"], 20)
    if gltf is not None:
        largest_import = statistics.median(gltf[0])
        print(f"  {'glTF import of the largest file (CPU time)':<50} {largest_import:6.3f} s   target < 0.2 s: "
              f"{'met' if largest_import < 0.2 else 'NOT met'}")
    print(f"  {'sod info start-up (wall clock)':<50} {info[0]:6.2f} s   target < 0.3 s: "
          f"{'met' if info[0] < 0.3 else 'NOT met'} (CPU {info[1]:.2f} s); with bytecode cached {info[2]:.2f} s: "
          f"{'met' if info[2] < 0.3 else 'NOT met'} (CPU {info[3]:.2f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
