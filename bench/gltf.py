"""Benchmark: glTF export and import of the whole corpus, beside parse and build.

    SOD_CORPUS=../shared/corpus python3 bench/gltf.py [--rounds 7] [--against REV] [--quick]

Each code under test runs in a worker process of its own: this checkout, and with
``--against REV`` the git revision ``REV`` of it as well (its files written out by
``git archive`` into a temporary folder and imported from there, with this environment's
libraries), so that a change is judged by the ratio of the two in the same run rather than by
two runs minutes apart. A worker reads every corpus file, parses it, exports it to one GLB in
memory (``to_gltf(sod, binary=True)``) and checks that the import of that GLB builds the file
back byte for byte; then, once per round, it times four passes over the whole corpus:

* parse (bytes -> objects) and build (objects -> bytes), the codec's own speed;
* glTF export (objects -> GLB bytes, ``to_gltf``) and glTF import (GLB bytes -> objects,
  ``from_gltf``), each counted in MB of SOD.

Rounds alternate between the workers (after one untimed round each). A sample is the CPU time
of the worker (``time.process_time``, garbage collection paused during the pass): on a shared
machine the wall clock of the same pass varies far more. The table gives the median over the
rounds, MB of SOD per second and the spread; the ratio is the median over rounds of the ratio
within a round (``REV`` time / this checkout's time: above 1 is faster now). Then the import
of the largest file (CPU time) and the targets of issue 28 (10 MB of SOD a second each way;
issue 20's were 5), with the load average at the end of the run.
``--quick`` (every 10th file, one round) is the smoke test of ``tests/test_bench.py``.
"""

from __future__ import annotations

import argparse
import csv
import gc
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any, Callable

TOP = Path(__file__).resolve().parent.parent
STAGES = ("parse", "build", "glTF export", "glTF import")
TARGET = 10.0
"""MB of SOD a second each way (issue 28; issue 20 asked for 5)."""


def load_corpus(root: Path, every: int = 1) -> list[tuple[str, bytes]]:
    """(name, bytes) of the corpus files the manifest lists, every ``every``-th one."""
    with (root / "MANIFEST.tsv").open(newline="") as f:
        rows = list(csv.DictReader(f, delimiter="\t"))
    return [(r["file"], (root / r["file"]).read_bytes()) for r in rows[::every]]


# --------------------------------------------------------------------------------------------
# the worker: one code under test, in a process of its own


def _timed(call: Callable[[Any], Any], items: list) -> float:
    gc.collect()
    gc.disable()
    try:
        start = time.process_time()
        for item in items:
            call(item)
        return time.process_time() - start
    finally:
        gc.enable()


def worker(source: Path, root: Path, every: int) -> int:
    """Check the round trip of every file, then time one round per line read from stdin and
    answer each with one JSON line of CPU times."""
    sys.path.insert(0, str(source))
    import sodschema
    from sodschema.gltf import from_gltf, to_gltf

    where = Path(sodschema.__file__).resolve()
    if source.resolve() not in where.parents:
        raise SystemExit(f"the worker for {source} imported sodschema from {where}")
    files = load_corpus(root, every)
    sods = [sodschema.parse(data) for _, data in files]
    glbs = []
    for (name, data), sod in zip(files, sods):
        glb = next(iter(to_gltf(sod, binary=True).files.values()))
        if sodschema.build(from_gltf(glb).sod) != data:
            raise SystemExit(f"{name}: the glTF import of the export does not build the file back")
        glbs.append(glb)
    largest = max(range(len(files)), key=lambda i: len(files[i][1]))
    stages: dict[str, tuple[Callable[[Any], Any], list]] = {
        "parse": (sodschema.parse, [data for _, data in files]),
        "build": (sodschema.build, sods),
        "glTF export": (lambda sod: to_gltf(sod, binary=True), sods),
        "glTF import": (from_gltf, glbs),
    }
    print(json.dumps({"files": len(files), "bytes": sum(len(d) for _, d in files), "glb_bytes": sum(map(len, glbs)),
                      "largest": [files[largest][0], len(files[largest][1])]}), flush=True)
    for _ in sys.stdin:
        times = {stage: _timed(call, items) for stage, (call, items) in stages.items()}
        times["largest import"] = _timed(from_gltf, [glbs[largest]])
        print(json.dumps(times), flush=True)
    return 0


# --------------------------------------------------------------------------------------------
# the driver


def _revision(rev: str, into: Path) -> Path:
    """The files of git revision ``rev`` of this checkout, written out under ``into``."""
    into.mkdir(parents=True, exist_ok=True)
    archive = subprocess.run(["git", "-C", str(TOP), "archive", "--format=tar", rev], capture_output=True)
    if archive.returncode != 0:
        raise SystemExit(f"git archive {rev}: {archive.stderr.decode(errors='replace').strip()}")
    subprocess.run(["tar", "-x", "-C", str(into)], input=archive.stdout, check=True)
    return into


class _Worker:
    def __init__(self, label: str, source: Path, root: Path, every: int) -> None:
        self.label = label
        env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
        env.setdefault("OPENBLAS_NUM_THREADS", "1")
        self.process = subprocess.Popen(
            [sys.executable, str(Path(__file__).resolve()), "--worker", str(source), "--corpus", str(root),
             "--every", str(every)], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True, env=env, cwd=source)
        self.facts = self._answer()

    def _answer(self) -> dict[str, Any]:
        assert self.process.stdout is not None
        line = self.process.stdout.readline()
        if not line:
            status = self.process.wait()
            raise SystemExit(f"the worker for {self.label} stopped (status {status})")
        return json.loads(line)

    def round(self) -> dict[str, float]:
        assert self.process.stdin is not None
        self.process.stdin.write("go\n")
        self.process.stdin.flush()
        return self._answer()

    def close(self) -> None:
        assert self.process.stdin is not None
        self.process.stdin.close()
        self.process.wait()


def _spread(times: list[float]) -> str:
    return f"({min(times):.3f} to {max(times):.3f})"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--rounds", type=int, default=7, help="timed rounds (default 7)")
    parser.add_argument("--against", metavar="REV", help="also time git revision REV of this checkout")
    parser.add_argument("--quick", action="store_true", help="every 10th file, one round (a smoke test)")
    parser.add_argument("--worker", type=Path, help=argparse.SUPPRESS)
    parser.add_argument("--corpus", type=Path, help=argparse.SUPPRESS)
    parser.add_argument("--every", type=int, default=1, help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.worker is not None:
        return worker(args.worker, args.corpus, args.every)
    corpus = os.environ.get("SOD_CORPUS")
    if not corpus:
        print("bench/gltf.py: set SOD_CORPUS to the corpus folder (../shared/corpus)", file=sys.stderr)
        return 2
    root = Path(corpus).resolve()
    every, rounds = (10, 1) if args.quick else (1, args.rounds)
    with tempfile.TemporaryDirectory(prefix="sod-bench-gltf-") as scratch:
        workers = [_Worker("this checkout", TOP, root, every)]
        if args.against:
            workers.append(_Worker(args.against, _revision(args.against, Path(scratch) / "revision"), root, every))
        load = os.getloadavg()[0]
        samples: dict[str, list[dict[str, float]]] = {w.label: [] for w in workers}
        for round_ in range(rounds + 1):
            for w in workers if round_ % 2 == 0 else workers[::-1]:
                times = w.round()
                if round_:
                    samples[w.label].append(times)
        load = max(load, os.getloadavg()[0])
        for w in workers:
            w.close()
    facts = workers[0].facts
    mbytes = facts["bytes"] / 1e6
    print(f"corpus: {facts['files']} files, {facts['bytes']:,} bytes of SOD ({facts['glb_bytes']:,} of GLB); "
          "the glTF round trip of every file checked exact by each worker")
    print(f"python {sys.version.split()[0]}, {os.cpu_count()} CPUs, load average {load:.1f}; {rounds} interleaved "
          "rounds; CPU time of each worker per pass over the corpus, gc paused")
    medians: dict[str, dict[str, float]] = {}
    for w in workers:
        print(f"\n{w.label}")
        print(f"  {'stage':<14} {'median CPU s':>12}  {'spread':<18} {'MB of SOD/s':>11}")
        medians[w.label] = {}
        for stage in STAGES:
            times = [s[stage] for s in samples[w.label]]
            median = medians[w.label][stage] = statistics.median(times)
            print(f"  {stage:<14} {median:12.3f}  {_spread(times):<18} {mbytes / median:11.2f}")
        largest = [s["largest import"] for s in samples[w.label]]
        name, size = w.facts["largest"]
        print(f"  the largest file ({name}, {size:,} bytes), glTF import: "
              f"{statistics.median(largest):.3f} s CPU {_spread(largest)}")
    ours = workers[0].label
    if args.against:
        print(f"\nspeed-up of this checkout over {args.against} (median over rounds of {args.against}'s time / "
              "this checkout's, within a round)")
        for stage in STAGES:
            ratios = [old[stage] / new[stage] for new, old in zip(samples[ours], samples[args.against])]
            print(f"  {stage:<14} {statistics.median(ratios):6.2f}x")
    print(f"\nload average at the end of the run: {os.getloadavg()[0]:.1f}")
    for stage in ("glTF export", "glTF import"):
        speed = mbytes / medians[ours][stage]
        print(f"target: {stage} >= {TARGET:g} MB of SOD a second (CPU time): {speed:.2f}, "
              f"{'met' if speed >= TARGET else 'NOT met'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
