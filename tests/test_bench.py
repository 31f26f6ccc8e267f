"""The benchmark runs in CI as a smoke test: correctness of every approach, no thresholds."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from conftest import corpus_root

ROOT = Path(__file__).resolve().parent.parent


def _quick(script: str) -> str:
    """The output of ``bench/SCRIPT --quick`` (skipped without the corpus, failed without its folder)."""
    root = corpus_root()
    if root is None:
        pytest.skip("SOD_CORPUS is not set: the benchmark needs the corpus")
    if not (root / "MANIFEST.tsv").is_file():
        pytest.fail(f"SOD_CORPUS={os.environ.get('SOD_CORPUS')!r} has no MANIFEST.tsv (folder missing?)")
    run = subprocess.run([sys.executable, str(ROOT / "bench" / script), "--quick"],
                         capture_output=True, text=True, cwd=ROOT, timeout=300)
    assert run.returncode == 0, run.stderr[-3000:]
    return run.stdout


def test_bench_quick_checks_every_approach_and_reports():
    out = _quick("bench.py")
    assert "every approach checked correct on every file" in out
    for section in ("parse (bytes -> objects)", "build (objects -> bytes)", "sizeof (objects -> size)",
                    "start-up", "memory: parsing the largest file", "targets", "glTF (MB of SOD per second",
                    "glTF import of the largest file"):
        assert section in out
    for approach in ("(a) handwritten", "(b) plain construct", "(c) floor", "interpreted"):
        assert approach in out


def test_bench_without_a_corpus_says_so():
    env = {k: v for k, v in os.environ.items() if k != "SOD_CORPUS"}
    run = subprocess.run([sys.executable, str(ROOT / "bench" / "bench.py"), "--quick"],
                         capture_output=True, text=True, cwd=ROOT, env=env, timeout=120)
    assert run.returncode == 2 and "SOD_CORPUS" in run.stderr


def test_ready_bench_without_a_corpus_says_so():
    env = {k: v for k, v in os.environ.items() if k != "SOD_CORPUS"}
    run = subprocess.run([sys.executable, str(ROOT / "bench" / "ready.py"), "--quick"],
                         capture_output=True, text=True, cwd=ROOT, env=env, timeout=120)
    assert run.returncode == 2 and "SOD_CORPUS" in run.stderr


def test_sod_info_imports_only_what_it_needs():
    # start-up of `sod info`: no test or export libraries, no other command's module, and of the
    # fast path's generated code only the parse (build and sizeof code is made on first use)
    code = (
        "import sys, io, contextlib, sodschema.cli\n"
        "with contextlib.redirect_stdout(io.StringIO()):\n"
        "    status = sodschema.cli.main(['info', 'examples/shuttle.sod'])\n"
        "heavy = sorted(m for m in sys.modules if m.split('.')[0] in {'hypothesis', 'pygltflib', 'PIL', 'trimesh'})\n"
        "commands = sorted(m for m in sys.modules if m.startswith('sodschema.cli.commands.') and not m.split('.')[-1].startswith('_'))\n"
        "from sodschema.codec import fastpath\n"
        "generated = sorted(fastpath.compiled('1.8', trailing='error').source)\n"
        "print(status, heavy, commands, generated)\n"
    )
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert run.returncode == 0, run.stderr
    assert run.stdout.split("\n")[0] == "0 [] ['sodschema.cli.commands.info'] ['parse']"  # no build or sizeof code


def test_preview_bench_quick_renders_and_reports():
    out = _quick("preview.py")
    for line in ("render at 800x600: armada1/", "untextured", "textured / untextured", "x the floor",
                 "sod info examples/shuttle.sod", "target <= 0.25 s"):
        assert line in out


@pytest.mark.slow
def test_startup_bench_installs_the_project_and_reports_every_line(tmp_path):
    """``bench/startup.py`` on a fresh environment (pip installs the checkout and its
    dependencies, as the README's first command does): it runs and reports each command, the
    ratios and the target with the load average; the numbers themselves are not judged."""
    run = subprocess.run([sys.executable, str(ROOT / "bench" / "startup.py"), "--runs", "1", "--venv",
                          str(tmp_path / "venv"), "--against", "HEAD"], capture_output=True, text=True, cwd=ROOT,
                         timeout=900)
    assert run.returncode == 0, run.stderr[-3000:]
    for line in ("python -c pass", "import numpy, construct", "sod info examples/shuttle.sod",
                 "sod info, as HEAD installs it", "sod info / python -c pass", "sodschema's own share",
                 "this checkout / HEAD", "target: sod info start-up", "load average"):
        assert line in run.stdout
    assert (tmp_path / "venv" / "bin" / "sod").is_file()
    assert (tmp_path / "venv-HEAD" / "bin" / "sod").is_file()


def test_gltf_bench_quick_checks_the_round_trips_and_reports_both_revisions():
    """``bench/gltf.py --quick --against HEAD``: a worker per revision (HEAD from git archive),
    each checking the exact round trip of its files, then every stage, the ratios and the
    targets; the numbers themselves are not judged."""
    root = corpus_root()
    if root is None:
        pytest.skip("SOD_CORPUS is not set: the benchmark needs the corpus")
    if subprocess.run(["git", "-C", str(ROOT), "rev-parse", "HEAD"], capture_output=True).returncode != 0:
        pytest.skip("not a git checkout: --against needs git")
    run = subprocess.run([sys.executable, str(ROOT / "bench" / "gltf.py"), "--quick", "--against", "HEAD"],
                         capture_output=True, text=True, cwd=ROOT, timeout=600)
    assert run.returncode == 0, run.stderr[-3000:]
    out = run.stdout
    assert "the glTF round trip of every file checked exact by each worker" in out
    assert "\nthis checkout\n" in out and "\nHEAD\n" in out and "speed-up of this checkout over HEAD" in out
    for stage in ("parse", "build", "glTF export", "glTF import"):
        assert out.count(f"\n  {stage} ") == 3, stage  # each revision's table, and the ratio
    assert "the largest file (" in out and "), glTF import: " in out
    assert "target: glTF export >= 10 MB of SOD a second (CPU time)" in out
    assert "target: glTF import >= 10 MB of SOD a second (CPU time)" in out


def test_gltf_bench_without_a_corpus_says_so():
    env = {k: v for k, v in os.environ.items() if k != "SOD_CORPUS"}
    run = subprocess.run([sys.executable, str(ROOT / "bench" / "gltf.py"), "--quick"],
                         capture_output=True, text=True, cwd=ROOT, env=env, timeout=120)
    assert run.returncode == 2 and "SOD_CORPUS" in run.stderr


def test_fastpath_against_a_revision_checks_both_generators_and_reports():
    """``bench/fastpath_against.py --against HEAD``: both generators give the same objects and
    bytes on every file, and each ratio is reported; the numbers themselves are not judged."""
    root = corpus_root()
    if root is None:
        pytest.skip("SOD_CORPUS is not set: the benchmark needs the corpus")
    run = subprocess.run([sys.executable, str(ROOT / "bench" / "fastpath_against.py"), "--against", "HEAD",
                          "--rounds", "1", "--every", "10"], capture_output=True, text=True, cwd=ROOT, timeout=600)
    assert run.returncode == 0, run.stderr[-3000:]
    out = run.stdout
    assert "both generators checked equal on every file" in out and "load average" in out
    for line in ("\n  parse ", "\n  build ", "\n  sizeof ", "parse floor", "build floor", "HEAD / floor"):
        assert line in out, line
