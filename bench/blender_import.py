"""Benchmark: the Blender add-on's import of the largest corpus ship, in Blender 4.5.

Usage (from the repository root, with Blender 4.5 as a Python module in its own environment)::

    SOD_CORPUS=../shared/corpus python3 bench/blender_import.py --python .ci/bpy45/bin/python
    SOD_CORPUS=../shared/corpus python3 bench/blender_import.py --python ... --quick   # 2 samples

The ship: the corpus file with the most vertices and triangles together. One process of that
Python registers the add-on (staged as ``sod blender package`` stages it) and then, 7 times,
clears the scene and runs ``bpy.ops.import_scene.sod`` on the file (all the import does: read,
parse, objects, meshes, materials, collections, keyframes) and ``bpy.ops.export_scene.sod``
(the scene back to a file, validated). Each sample is timed as CPU time of the process and wall
clock; the baseline in the same run, interleaved, is ``sodschema.load`` of the same file, so the
ratio says what building Blender's data costs beyond parsing. The target (an import under a
second) is reported, never enforced.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

TOP = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(TOP))

_INNER = r"""
import json, os, statistics, sys, time
sys.path.insert(0, sys.argv[1])
import bpy
import sodschema, sodschema.blender
sodschema.blender.register()
path, out, samples = sys.argv[2], sys.argv[3], int(sys.argv[4])
rows = {"load": [], "import": [], "export": []}
def timed(key, call):
    c, w = time.process_time(), time.perf_counter()
    call()
    rows[key].append((time.process_time() - c, time.perf_counter() - w))
for _ in range(samples):
    for ids in (bpy.data.objects, bpy.data.meshes, bpy.data.materials, bpy.data.collections, bpy.data.actions):
        bpy.data.batch_remove(list(ids))
    timed("load", lambda: sodschema.load(path))
    timed("import", lambda: bpy.ops.import_scene.sod(filepath=path))
    timed("export", lambda: bpy.ops.export_scene.sod(filepath=out))
same = open(out, "rb").read() == open(path, "rb").read()
print("BENCH " + json.dumps({"rows": rows, "same": same, "blender": bpy.app.version_string}), flush=True)
os._exit(0)
"""


def _largest(root: Path) -> Path:
    import sodschema
    from sodschema.semantics.scene import counts

    best, size = None, -1
    for path in sorted(root.rglob("*")):
        if path.suffix.lower() != ".sod":
            continue
        c = counts(sodschema.load(path))
        total = (c["vertices"] or 0) + (c["triangles"] or 0)
        if total > size:
            best, size = path, total
    assert best is not None, f"no SOD files under {root}"
    return best


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--python", required=True, help="a Python with bpy 4.5")
    parser.add_argument("--quick", action="store_true")
    args = parser.parse_args()
    corpus = os.environ.get("SOD_CORPUS")
    if not corpus:
        print("set SOD_CORPUS to the corpus folder", file=sys.stderr)
        return 2
    from sodschema.cli.commands.blender import stage

    ship = _largest(Path(corpus))
    samples = 2 if args.quick else 7
    with tempfile.TemporaryDirectory() as tmp:
        vendor = stage(tmp) / "vendor"
        env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME", "VIRTUAL_ENV")}
        proc = subprocess.run([args.python, "-c", _INNER, str(vendor), str(ship), str(Path(tmp) / "out.sod"), str(samples)],
                              capture_output=True, text=True, env=env, stdin=subprocess.DEVNULL, timeout=900)
    line = next((x for x in proc.stdout.splitlines() if x.startswith("BENCH ")), None)
    if line is None:
        print(proc.stdout[-2000:], proc.stderr[-2000:], file=sys.stderr)
        return 1
    result = json.loads(line[6:])
    rows = result["rows"]

    def median(values: list[float]) -> float:
        return sorted(values)[len(values) // 2]

    print(f"ship: {ship.relative_to(corpus)}; Blender {result['blender']}; {samples} samples, CPU time of the process "
          f"(wall clock beside it)")
    for key in ("load", "import", "export"):
        cpu = [c for c, _ in rows[key]]
        wall = [w for _, w in rows[key]]
        ratios = [c / b for (c, _), (b, _) in zip(rows[key], rows["load"])]
        print(f"  {key:<7} {median(cpu):6.3f} s CPU ({min(cpu):.3f} to {max(cpu):.3f}), wall {median(wall):6.3f} s;"
              f" x load {median(ratios):5.1f}")
    print(f"target: import under 1 s: {'met' if median([w for _, w in rows['import']]) < 1.0 else 'NOT met'} (wall clock);"
          f" export gives the same bytes: {result['same']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
