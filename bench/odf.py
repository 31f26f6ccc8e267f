"""How much ``sod check --odf`` costs: the stock archive's ODFs against the whole corpus.

    SOD_CORPUS=../shared/corpus python3 bench/odf.py [--samples N] [--quick]

Each sample runs, in a fresh process as a user would, ``sod check armada1 fleetops --odf
assets.zfs --sprites ... -q -j 1`` and, as the baseline of the same run, the same command
without ``--odf`` (so the ratio shows what the ODFs add to a check of the same SOD files);
samples of the two are interleaved, so load changes hit both alike. Times: the CPU time (user +
system) of the process, and the wall clock. Then the ODF part alone, in one process (CPU time):
reading the archive and indexing its ODFs, and the checks of all 489 (includes resolved,
hardpoints against the models' node names). No thresholds are asserted anywhere; the target
(issue 21: under 3 s of CPU) is judged on the median CPU time of the whole command with --odf.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from check import interleaved  # noqa: E402  (bench/check.py: the same fresh-process runs)

TARGET_CPU_S = 3.0


def _in_process(inputs: list[Path], archive: Path, sprites: Path) -> dict[str, float | int]:
    from sodschema.base.errors import SodError
    from sodschema.cli.commands._inputs import expand_inputs
    from sodschema.codec import parse
    from sodschema.game.modcheck import file_facts, model_index, odf_findings
    from sodschema.game.odf import Places
    from sodschema.game.spr import load_tables

    paths, _ = expand_inputs([str(p) for p in inputs])
    facts = {}
    for path in paths:
        try:
            facts[path] = file_facts(parse(path.read_bytes()), validated=False)
        except SodError:
            continue
    tables = load_tables([sprites])
    parts: dict[str, float | int] = {}
    t = time.process_time()
    places = Places([archive])
    parts["archive read, ODFs indexed"] = time.process_time() - t
    t = time.process_time()
    found = odf_findings(places, places.names(), model_index(facts), tables)
    parts["489 ODFs read, resolved and checked"] = time.process_time() - t
    parts["ODFs checked"] = len(found)
    parts["their findings"] = sum(len(v) for v in found.values())
    return parts


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=5, help="runs of each command (default 5)")
    parser.add_argument("--quick", action="store_true", help="one sample each (a smoke test)")
    args = parser.parse_args()
    corpus = os.environ.get("SOD_CORPUS")
    if not corpus:
        print("bench/odf.py: set SOD_CORPUS to the corpus folder", file=sys.stderr)
        return 2
    root = Path(corpus)
    inputs = [root / "armada1", root / "fleetops"]
    archive, sprites = root / "archives" / "armada1" / "assets.zfs", root / "sprites" / "armada1"
    for place in (*inputs, archive, sprites):
        if not place.exists():
            print(f"bench/odf.py: {place} is missing", file=sys.stderr)
            return 2
    samples = 1 if args.quick else args.samples
    common = ["check", *map(str, inputs), "--sprites", str(sprites), "-q", "-j", "1"]
    commands = {"sod check --odf (-j 1)": [*common, "--odf", str(archive)], "sod check, no --odf (-j 1)": common}
    results, statuses = interleaved(commands, samples)
    print(f"corpus: {', '.join(p.name for p in inputs)}; ODFs: {archive.parent.name}/{archive.name}")
    print(f"python {platform.python_version()}, {os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.1f}; "
          f"{samples} interleaved sample(s) per command, fresh processes")
    print(f"\n{'command':30} {'CPU median (min to max)':>28} {'wall median':>12}  exit")
    for name, values in results.items():
        walls, cpus = [w for w, _ in values], [c for _, c in values]
        print(f"{name:30} {statistics.median(cpus):9.2f} s ({min(cpus):.2f} to {max(cpus):.2f})"
              f"{statistics.median(walls):11.2f} s  {statuses[name]}")
    with_odf = statistics.median(c for _, c in results["sod check --odf (-j 1)"])
    without = statistics.median(c for _, c in results["sod check, no --odf (-j 1)"])
    ratios = [a[1] / b[1] for a, b in zip(*results.values())]
    print(f"\nwith / without --odf, CPU: {statistics.median(ratios):.2f}x within samples "
          f"(of medians {with_odf / without:.2f}x); the ODFs add {with_odf - without:.2f} s")
    print("\nthe ODF part alone, in one process (CPU time)")
    for part, value in _in_process(inputs, archive, sprites).items():
        print(f"  {part:45} {value:8.3f} s" if isinstance(value, float) else f"  {part:45} {value:8d}")
    verdict = "met" if with_odf < TARGET_CPU_S else "NOT met"
    print(f"\ntarget: the stock ODFs against the whole corpus in < {TARGET_CPU_S:.0f} s of CPU: "
          f"{with_odf:.2f} s CPU for the whole command: {verdict}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
