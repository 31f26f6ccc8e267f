"""Benchmark: ``sod render`` of the largest stock ship, and the start-up every command pays.

Usage (from the repository root)::

    SOD_CORPUS=../shared/corpus python3 bench/preview.py            # 7 samples each
    SOD_CORPUS=../shared/corpus python3 bench/preview.py --quick    # 2 samples, a smoke run

The ship: of the stock Armada files (``armada1/`` in the corpus) that have hardpoints, the one
whose game view (:func:`sodschema.semantics.scene.game_view`) holds the most triangles. It is drawn at
800x600 as ``sod render`` draws it (the picture encoded as PNG), untextured and with the stock
textures (``textures/armada1/``), each timed as CPU time of this process once the file is
parsed (start-up is measured apart). The baseline in the same run is the floor of any picture
of that size: a blank frame at the same supersampling, reduced and encoded as PNG. Samples
are interleaved and the ratios are medians of ratios within a round.

Start-up: fresh processes of ``python -c pass``, ``import numpy``, ``import numpy, construct``,
``import sodschema`` and ``sod info examples/shuttle.sod`` (wall clock and CPU time, median,
interleaved), as this environment runs them and with bytecode cached as from an installed
package (:func:`bench.cached_bytecode`: where ``PYTHONDONTWRITEBYTECODE`` is set, a checkout
compiles sodschema from source at every start).

The render targets (0.5 s CPU untextured, 1.5 s textured) are reported, never enforced. The
start-up here is this checkout's, whose interpreter also runs whatever the environment adds to
every process (an editable install's import hook, site ``.pth`` files); the ``sod info`` target
(0.25 s wall on a quiet machine) is judged by ``bench/startup.py`` on an install as the README's
first command makes it. The exit status is 0 when the pictures were made.
"""

from __future__ import annotations

import argparse
import csv
import gc
import os
import statistics
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(ROOT))

import sodschema  # noqa: E402
from sodschema.preview.picture import Image, TextureFolder, encode, render  # noqa: E402
from sodschema.semantics.scene import game_view  # noqa: E402

from bench import startup_table  # noqa: E402  (bench/bench.py)


def largest_ship(root: Path) -> tuple[str, sodschema.Sod, int]:
    """(name, model, triangles drawn) of the stock ship with the most triangles in its game view."""
    with (root / "MANIFEST.tsv").open(newline="") as f:
        names = [r["file"] for r in csv.DictReader(f, delimiter="\t") if r["file"].startswith("armada1/")]
    best: tuple[int, str, sodschema.Sod] | None = None
    for name in names:
        try:
            sod = sodschema.load(root / name)
        except sodschema.SodError:
            continue
        if not any(n.name.lower() == "hardpoints" for n in sod.nodes):
            continue
        triangles = sum(len(g.faces) for i in game_view(sod) if (mesh := sod.nodes[i].mesh) is not None
                        for g in mesh.vertex_lighting_groups)
        if best is None or triangles > best[0]:
            best = (triangles, name, sod)
    assert best is not None, "no stock ship with hardpoints in the corpus"
    return best[1], best[2], best[0]


def cpu(call) -> float:
    gc.collect()
    gc.disable()
    try:
        start = time.process_time()
        call()
        return time.process_time() - start
    finally:
        gc.enable()


def blank_frame(size: tuple[int, int], supersample: int = 2) -> bytes:
    """The floor: a background frame at the render's supersampling, reduced and encoded."""
    image = Image.new("RGB", (size[0] * supersample, size[1] * supersample), (246, 247, 249))
    return encode(image.reduce(supersample), ".png")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="2 samples each (a smoke run)")
    args = parser.parse_args(argv)
    value = os.environ.get("SOD_CORPUS")
    if not value or not (Path(value) / "MANIFEST.tsv").is_file():
        print("bench/preview.py: set SOD_CORPUS to the corpus folder (with MANIFEST.tsv)", file=sys.stderr)
        return 2
    root = Path(value)
    name, sod, triangles = largest_ship(root)
    textures = TextureFolder(root / "textures" / "armada1")
    size = (800, 600)
    approaches = {
        "untextured": lambda: encode(render(sod, size=size), ".png"),
        "textured": lambda: encode(render(sod, size=size, textures=textures), ".png"),
        "floor (blank frame)": lambda: blank_frame(size),
    }
    repeats = 2 if args.quick else 7
    for call in approaches.values():
        call()  # warm: the fast path's code, the texture files' pages
    times: dict[str, list[float]] = {label: [] for label in approaches}
    labels = list(approaches)
    for r in range(repeats):
        for label in labels[r % len(labels):] + labels[: r % len(labels)]:
            times[label].append(cpu(approaches[label]))
    med = statistics.median
    print(f"python {sys.version.split()[0]}, {os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.1f}; "
          f"{repeats} interleaved samples each, CPU time of the process")
    print(f"\nrender at {size[0]}x{size[1]}: {name} ({triangles:,} triangles in the game view)")
    for label, t in times.items():
        ratio = med(a / b for a, b in zip(t, times["floor (blank frame)"]))
        print(f"  {label:<22} {med(t) * 1000:8.1f} ms CPU  ({min(t) * 1000:.1f} to {max(t) * 1000:.1f})"
              f"  {ratio:6.1f}x the floor")
    textured_ratio = med(a / b for a, b in zip(times["textured"], times["untextured"]))
    print(f"  textured / untextured  {textured_ratio:.2f}x")

    n = 3 if args.quick else 9
    script = Path(sys.executable).with_name("sod")
    sod_cmd = [str(script)] if script.is_file() else [sys.executable, "-m", "sodschema"]
    runs = {
        "python -c pass": [sys.executable, "-c", "pass"],
        "python -c 'import numpy'": [sys.executable, "-c", "import numpy"],
        "python -c 'import numpy, construct'": [sys.executable, "-c", "import numpy, construct"],
        "python -c 'import sodschema'": [sys.executable, "-c", "import sodschema"],
        "sod info examples/shuttle.sod": [*sod_cmd, "info", "examples/shuttle.sod"],
    }
    started = startup_table(runs, n)
    info_wall, info_cpu, cached_wall, cached_cpu = started["sod info examples/shuttle.sod"]
    bare = started["python -c pass"]
    print(f"  sod info / python -c pass (CPU)        {info_cpu / bare[1]:6.1f}x as run here, "
          f"{cached_cpu / bare[3]:.1f}x with bytecode cached")

    print("\ntargets (CPU time once the file is parsed; start-up wall clock on a quiet machine)")
    for label, want in (("untextured", 0.5), ("textured", 1.5)):
        got = med(times[label])
        print(f"  render {label:<12} {got:6.2f} s CPU   target <= {want} s: {'met' if got <= want else 'NOT met'}")
    # this checkout's interpreter is not a user's: an editable install's import hook and whatever
    # the machine's site adds are paid by every process here, so the start-up target is judged
    # by bench/startup.py, on an install as the README's first command makes it
    print(f"  sod info start-up     {info_wall:6.2f} s wall here, {cached_wall:.2f} s with bytecode cached "
          f"(python -c pass: {bare[2]:.3f} s); target <= 0.25 s on a user's install: see bench/startup.py; "
          f"load average {os.getloadavg()[0]:.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
