"""How fast the Hypothesis strategies generate SOD files, with the round trip cost beside it.

For each version and level (plausible, structural) at the default size knobs, this draws
``--examples`` examples through Hypothesis's own engine (a ``@given`` test with a fixed seed,
generate phase only, so the numbers are Hypothesis's real per-example cost, not a shortcut),
then times ``build`` + ``parse`` of the same objects. It prints examples per second, the mean
file size, the round-trip time per example and the ratio generate : round trip. No threshold:
a benchmark, not a test.

Usage: python3 bench/strategies.py [--examples N] [--versions 1.8,1.93] [--seed S]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from hypothesis import HealthCheck, Phase, given, seed, settings  # noqa: E402

from sodschema import build, parse  # noqa: E402
from sodschema.derived.strategies import DEFAULT_SIZES, sods  # noqa: E402
from sodschema.format.versions import SUPPORTED  # noqa: E402


def draw(version: str, plausible: bool, n: int, start: int) -> tuple[list, float]:
    """``n`` examples (fewer only if Hypothesis runs out) and the seconds it took."""
    out: list = []

    @seed(start)
    @settings(max_examples=n, database=None, deadline=None, phases=[Phase.generate],
              suppress_health_check=list(HealthCheck))
    @given(sods(version, plausible))
    def collect(sod):
        out.append(sod)

    began = time.perf_counter()
    collect()
    return out, time.perf_counter() - began


def round_trip(examples: list) -> tuple[float, int]:
    """Seconds for build + parse of every example, and the total bytes built."""
    began = time.perf_counter()
    total = 0
    for sod in examples:
        data = build(sod)
        total += len(data)
        if parse(data) != sod:
            raise SystemExit(f"round trip failed for a {sod.version} example")
    return time.perf_counter() - began, total


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--examples", type=int, default=200, help="examples per version and level (default 200)")
    parser.add_argument("--versions", default=",".join(SUPPORTED), help="comma-separated versions (default: all)")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    versions = [v.strip() for v in args.versions.split(",") if v.strip()]
    unknown = [v for v in versions if v not in SUPPORTED]
    if unknown:
        parser.error(f"unsupported versions {unknown}; choose from {', '.join(SUPPORTED)}")

    print(f"default sizes {DEFAULT_SIZES}, {args.examples} examples per row")
    print(f"{'version':8} {'level':11} {'examples/s':>11} {'mean bytes':>11} {'gen ms/ex':>10} "
          f"{'build+parse ms/ex':>18} {'gen:rt':>8}")
    totals = {True: [0, 0.0, 0.0], False: [0, 0.0, 0.0]}
    for version in versions:
        for plausible in (True, False):
            examples, generate = draw(version, plausible, args.examples, args.seed)
            rt, size = round_trip(examples)
            n = len(examples)
            totals[plausible][0] += n
            totals[plausible][1] += generate
            totals[plausible][2] += rt
            level = "plausible" if plausible else "structural"
            print(f"{version:8} {level:11} {n / generate:11.1f} {size / n:11.0f} {1e3 * generate / n:10.2f} "
                  f"{1e3 * rt / n:18.3f} {generate / rt:7.0f}x")
    for plausible, (n, generate, rt) in totals.items():
        level = "plausible" if plausible else "structural"
        print(f"all      {level:11} {n / generate:11.1f} {'':11} {1e3 * generate / n:10.2f} "
              f"{1e3 * rt / n:18.3f} {generate / rt:7.0f}x")
    return 0


if __name__ == "__main__":
    sys.exit(main())
