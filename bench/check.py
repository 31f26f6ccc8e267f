"""How long ``sod check`` takes on the whole corpus against the stock textures and sprite tables.

    SOD_CORPUS=../shared/corpus python3 bench/check.py [--samples N] [--quick]

Each sample runs the command in a fresh process, as a user would (``python3 -m sodschema
check armada1 fleetops --textures ... --sprites ... -q``), with the default worker count (all
cores) and with ``-j 1``, and ``sod validate`` over the same files as the baseline of the same
run (the check includes validate's findings, so the ratio shows what the check adds). Samples
of the commands are interleaved, so load changes hit them alike. Times: the wall clock, and
the CPU time (user + system) of the process and its workers. Then the parts of the check in
one process: indexing the texture folder and reading the tables, reading the files (parse,
validate, the one-file checks) and the checks across files. No thresholds are asserted
anywhere; the target (issue: under 3 s on this machine) is judged on the median wall clock.
"""

from __future__ import annotations

import argparse
import os
import platform
import resource
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

TARGET_S = 3.0


def _children_cpu() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def _run(argv: list[str]) -> tuple[float, float, int]:
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    cpu0, wall0 = _children_cpu(), time.perf_counter()
    done = subprocess.run([sys.executable, "-m", "sodschema", *argv], cwd=ROOT, env=env,
                          stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return time.perf_counter() - wall0, _children_cpu() - cpu0, done.returncode


def interleaved(commands: dict[str, list[str]], samples: int) -> tuple[dict[str, list[tuple[float, float]]], dict[str, int]]:
    """Each ``sod`` command line run ``samples`` times in fresh processes, the commands taking
    turns so that load changes hit them alike: per command its (wall, CPU) seconds, and its
    last exit status."""
    results: dict[str, list[tuple[float, float]]] = {name: [] for name in commands}
    statuses: dict[str, int] = {}
    for _ in range(samples):
        for name, argv in commands.items():
            wall, cpu, status = _run(argv)
            results[name].append((wall, cpu))
            statuses[name] = status
    return results, statuses


def _in_process(inputs: list[Path], textures: Path, sprites: Path) -> dict[str, float]:
    from sodschema.game.modcheck import check, file_facts, load_resources
    from sodschema.codec import parse
    from sodschema.cli.commands._inputs import expand_inputs
    from sodschema.base.errors import SodError

    parts: dict[str, float] = {}
    t = time.process_time()
    resources = load_resources([textures], [sprites])
    parts["textures indexed, tables read"] = time.process_time() - t
    paths, _ = expand_inputs([str(p) for p in inputs])
    t = time.process_time()
    data = {p: p.read_bytes() for p in paths}
    facts = {}
    parse_time = 0.0
    for path, raw in data.items():
        start = time.process_time()
        try:
            sod = parse(raw)
        except SodError:
            continue
        parse_time += time.process_time() - start
        facts[path] = file_facts(sod)
    parts["files read (parse + validate + one-file checks)"] = time.process_time() - t
    parts["  of which parse"] = parse_time
    t = time.process_time()
    check(facts, resources)
    parts["checks across files (names, TGA headers, materials)"] = time.process_time() - t
    parts["files checked"] = len(facts)
    return parts


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=5, help="runs of each command (default 5)")
    parser.add_argument("--quick", action="store_true", help="one sample each (a smoke test)")
    args = parser.parse_args()
    corpus = os.environ.get("SOD_CORPUS")
    if not corpus:
        print("bench/check.py: set SOD_CORPUS to the corpus folder", file=sys.stderr)
        return 2
    root = Path(corpus)
    inputs = [root / "armada1", root / "fleetops"]
    textures, sprites = root / "textures" / "armada1", root / "sprites" / "armada1"
    for folder in (*inputs, textures, sprites):
        if not folder.is_dir():
            print(f"bench/check.py: {folder} is missing", file=sys.stderr)
            return 2
    samples = 1 if args.quick else args.samples
    files = [str(p) for p in inputs]
    resource_args = ["--textures", str(textures), "--sprites", str(sprites), "-q"]
    commands = {
        "sod check (all cores)": ["check", *files, *resource_args],
        "sod check -j 1": ["check", *files, *resource_args, "-j", "1"],
        "sod validate (all cores)": ["validate", *files, "-q"],
        "sod validate -j 1": ["validate", *files, "-q", "-j", "1"],
    }
    results, statuses = interleaved(commands, samples)
    load = os.getloadavg()[0]
    print(f"corpus: {', '.join(p.name for p in inputs)} against {textures.parent.name}/{textures.name} and "
          f"{sprites.parent.name}/{sprites.name}")
    print(f"python {platform.python_version()}, {os.cpu_count()} CPUs, load average {load:.1f}; "
          f"{samples} interleaved sample(s) per command, fresh processes")
    print(f"\n{'command':28} {'wall median (min to max)':>30} {'CPU median':>11}  exit")
    for name, values in results.items():
        walls, cpus = [w for w, _ in values], [c for _, c in values]
        print(f"{name:28} {statistics.median(walls):9.2f} s ({min(walls):.2f} to {max(walls):.2f})"
              f"{statistics.median(cpus):11.2f} s  {statuses[name]}")
    check_cpu = statistics.median(c for _, c in results["sod check -j 1"])
    validate_cpu = statistics.median(c for _, c in results["sod validate -j 1"])
    print(f"\ncheck / validate, CPU with -j 1: {check_cpu / validate_cpu:.2f}x")
    print("\nparts, in one process (CPU time)")
    for part, value in _in_process(inputs, textures, sprites).items():
        print(f"  {part:55} {value:8.3f} s" if isinstance(value, float) else f"  {part:55} {value:8d}")
    wall = statistics.median(w for w, _ in results["sod check (all cores)"])
    verdict = "met" if wall < TARGET_S else "NOT met"
    print(f"\ntarget: whole corpus checked in < {TARGET_S:.0f} s: {wall:.2f} s wall, "
          f"{statistics.median(c for _, c in results['sod check (all cores)']):.2f} s CPU: {verdict}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
