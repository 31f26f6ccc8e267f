"""Benchmark: ``sod ready``'s levels of detail against Blender's Decimate, and its CPU per stage.

Usage (from the repository root)::

    SOD_CORPUS=../shared/corpus python3 bench/ready.py            # every shared model, the 184,000-triangle ship
    SOD_CORPUS=../shared/corpus python3 bench/ready.py --quick    # the shared models only, fewer samples

For each shared glTF model over Armada I's budget (``$SOD_CORPUS/gltf``) and the generated
184,000-triangle ship of ``tests/test_ready.py``, the model is made ready for Armada I
(:func:`sodschema.ready.pipeline.make_ready`: 1,000 triangles, 3 levels). The baseline in the
same run is the modder's way: Blender's Decimate modifier (collapse, triangulated) applied to
the same source surface (the game view's triangles in the world, welded by position) at the
ratio that gives each level's triangle count, in Blender 3.4 run headless (``blender -b
--factory-startup``). Both are measured against the source by
:func:`sodschema.ready.quality.surface_error` (two-sided mean distance and Hausdorff distance
over points sampled evenly by area, the same samples for both), as a fraction of the source's
bounding-box diagonal. The ratios are ours over Decimate's (below 1: ours is closer to the
source). Our levels keep UV seams and material borders and Decimate is given the bare surface,
which can only favour Decimate. CPU time per stage is ``Ready.cpu`` (this process), the
check included. The exit status is 0 when every model was made ready and measured.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests"))

import sodschema  # noqa: E402
from sodschema.gltf import load_gltf  # noqa: E402
from sodschema.ready.pipeline import check_folder, make_ready  # noqa: E402
from sodschema.ready.quality import surface_error, world_triangles  # noqa: E402

SAME_COUNT = 1.05
"""Decimate's triangles may exceed ours by this factor for a level to count as compared."""

BLENDER_SCRIPT = r'''
import sys, json
import bpy, numpy as np
args = sys.argv[sys.argv.index("--") + 1:]
source, out, ratios = args[0], args[1], json.loads(args[2])
data = np.load(source)
positions, triangles = data["positions"], data["triangles"]
results = {}
for k, ratio in enumerate(ratios):
    mesh = bpy.data.meshes.new(f"m{k}")
    mesh.from_pydata(positions.tolist(), [], triangles.tolist())
    obj = bpy.data.objects.new(f"o{k}", mesh)
    bpy.context.scene.collection.objects.link(obj)
    mod = obj.modifiers.new("decimate", "DECIMATE")
    mod.decimate_type = "COLLAPSE"
    mod.ratio = ratio
    mod.use_collapse_triangulate = True
    graph = bpy.context.evaluated_depsgraph_get()
    evaluated = obj.evaluated_get(graph).to_mesh()
    verts = np.array([v.co[:] for v in evaluated.vertices], float)
    evaluated.calc_loop_triangles()
    tris = np.array([t.vertices[:] for t in evaluated.loop_triangles], int)
    results[f"positions{k}"] = verts
    results[f"triangles{k}"] = tris
np.savez(out, **results)
'''


def decimated(positions: np.ndarray, triangles: np.ndarray, counts: list[int], work: Path) -> list[tuple[np.ndarray, np.ndarray]]:
    """The source surface decimated by Blender to each triangle count (one Blender run)."""
    source, out, script = work / "source.npz", work / "decimated.npz", work / "decimate.py"
    np.savez(source, positions=positions, triangles=triangles)
    script.write_text(BLENDER_SCRIPT)
    ratios = [c / len(triangles) for c in counts]
    blender = shutil.which("blender")
    if blender is None:
        raise SystemExit("bench/ready.py: no blender on PATH (Blender 3.4, run headless)")
    subprocess.run([blender, "-b", "--factory-startup", "--python", str(script), "--", str(source), str(out),
                    json.dumps(ratios)], check=True, capture_output=True, timeout=900)
    data = np.load(out)
    return [(data[f"positions{k}"], data[f"triangles{k}"]) for k in range(len(counts))]


def welded(positions: np.ndarray, triangles: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The surface with vertices at one position made one (as a modder's mesh in Blender is)."""
    unique, inverse = np.unique(np.round(positions, 7), axis=0, return_inverse=True)
    return unique, inverse.reshape(-1)[triangles]


def measure(name: str, model: Path, samples: int) -> dict:
    with tempfile.TemporaryDirectory() as folder:
        work = Path(folder)
        ready = make_ready(model, work / "mod", game="armada1")
        check_folder(ready)
        source = welded(*world_triangles(load_gltf(model, version="1.8").sod))
        diagonal = float(np.linalg.norm(np.ptp(source[0], axis=0)))
        levels = sorted(ready.levels.levels, key=lambda lv: -lv.number)
        ours = [world_triangles(ready.sod, lod=lv.number) for lv in levels]
        theirs = decimated(*source, [len(t) for _, t in ours], work)
        rows = []
        for level, mine, blender in zip(levels, ours, theirs):
            a = surface_error(source, mine, samples)
            b = surface_error(source, blender, samples)
            rows.append({"level": f"lod{level.number}", "ours": len(mine[1]), "decimate": len(blender[1]),
                         "mean": a.mean / diagonal, "mean_decimate": b.mean / diagonal,
                         "hausdorff": a.hausdorff / diagonal, "hausdorff_decimate": b.hausdorff / diagonal})
        return {"model": name, "source": len(source[1]), "levels": rows, "cpu": dict(ready.cpu)}


SAMPLES = 30_000
"""Points sampled on each surface. The Hausdorff distance is the largest over them, so it is
found only where a sample falls near the worst point: with 3,000, Duck's ``lod2`` ratio to
Decimate's was anywhere from 1.10 to 1.40 over four seeds, and Decimate's own distance there
0.00493 of the diagonal, where 30,000 find 0.00650 (``bench/README.md``)."""


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="the shared models only, 500 samples a surface")
    parser.add_argument("--samples", type=int, default=SAMPLES, metavar="N",
                        help=f"points sampled on each surface, both ways (default {SAMPLES:,})")
    args = parser.parse_args()
    root = Path(os.environ.get("SOD_CORPUS", ""))
    if not os.environ.get("SOD_CORPUS") or not (root / "gltf").is_dir():
        print("bench/ready.py: set SOD_CORPUS to the corpus folder (its gltf/ models are measured)", file=sys.stderr)
        return 2
    if args.samples < 1:
        parser.error(f"--samples {args.samples}: at least 1 point a surface")
    samples = 500 if args.quick else args.samples
    models = []
    for path in sorted((root / "gltf").rglob("*")):
        if path.suffix.lower() in (".glb", ".gltf"):
            sod = load_gltf(path, version="1.8").sod
            if sum(len(t) for t in [world_triangles(sod)[1]]) > 1000:
                models.append((path.relative_to(root / "gltf").as_posix(), path))
    work = Path(tempfile.mkdtemp())
    if not args.quick:
        from test_ready import ship_glb

        ship = work / "ship184k.glb"
        ship.write_bytes(ship_glb())
        models.append(("generated ship (184,000)", ship))
    results = []
    for name, path in models:
        start = time.process_time()
        results.append(measure(name, path, samples))
        print(f"measured {name} in {time.process_time() - start:.1f} s CPU", file=sys.stderr)
    shutil.rmtree(work, ignore_errors=True)
    print(f"sodschema {sodschema.__version__}; {samples} samples a surface; errors as a fraction of the source's "
          "bounding-box diagonal; ratio = ours / Blender 3.4 Decimate (collapse) at the same triangle count")
    ratios_mean, ratios_h = [], []
    for result in results:
        print(f"\n{result['model']}: {result['source']:,} source triangles")
        print(f"  {'level':6} {'ours':>6} {'decim.':>6} {'mean':>9} {'decim.':>9} {'ratio':>6} {'Hausdorff':>10} "
              f"{'decim.':>9} {'ratio':>6}")
        for row in result["levels"]:
            rm = row["mean"] / row["mean_decimate"] if row["mean_decimate"] else float("nan")
            rh = row["hausdorff"] / row["hausdorff_decimate"] if row["hausdorff_decimate"] else float("nan")
            equal = row["decimate"] <= SAME_COUNT * row["ours"]
            if equal:  # a level Decimate could not bring to our count is no comparison
                ratios_mean.append(rm)
                ratios_h.append(rh)
            print(f"  {row['level']:6} {row['ours']:6d} {row['decimate']:6d} {row['mean']:9.5f} {row['mean_decimate']:9.5f} "
                  f"{rm:6.2f} {row['hausdorff']:10.5f} {row['hausdorff_decimate']:9.5f} {rh:6.2f}"
                  + ("" if equal else "  (Decimate stopped above our count: left out of the medians)"))
        cpu = result["cpu"]
        print("  CPU: " + ", ".join(f"{stage} {seconds:.2f} s" for stage, seconds in cpu.items())
              + f"; total {sum(cpu.values()):.2f} s")
    print(f"\nmedian ratio over {len(ratios_mean)} levels: mean distance {statistics.median(ratios_mean):.2f}, "
          f"Hausdorff {statistics.median(ratios_h):.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
