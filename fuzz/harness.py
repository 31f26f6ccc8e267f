"""Coverage-guided fuzzing of the whole reading pipeline with atheris (libFuzzer).

Every input goes through :func:`fuzz.oracle.check`: parse, build after parse, sizeof, the tree
view, the JSON form (to and from, text dump and load), validate and the glTF export where those
modules exist. A finding is any exception other than ``SodError`` (an ``AssertionError`` from
the oracle included), an input that takes over 1 s, or memory over 512 MB.

Seeds come from two places, both written to ``fuzz/work/seeds`` (git-ignored, never committed):

* the real files named by ``SOD_CORPUS`` (copied, so libFuzzer never writes beside them);
* files generated from the schema by :func:`sodschema.derived.strategies.sod_files`, of every
  supported version, both levels (plausible and structural), drawn deterministically.

Run (one core, stops after the given number of executions)::

    SOD_CORPUS=../shared/corpus python3 fuzz/harness.py -runs=1000000 -max_len=2048

Any libFuzzer flag may be added; ``-timeout=1 -rss_limit_mb=512`` and the artifact prefix are
set unless given. libFuzzer stops at the first finding; a campaign goes on past them, running
libFuzzer in chunks (each continues from the inputs the earlier ones kept) until the total
number of executions is reached, and prints the sum::

    SOD_CORPUS=../shared/corpus python3 fuzz/harness.py --campaign 1000000 -max_len=2048
 Inputs libFuzzer finds interesting go to ``fuzz/work/corpus``, findings to
``fuzz/work/artifacts``. ``python3 fuzz/harness.py --replay FILE...`` runs the oracle on files
without libFuzzer (what the regression test does).

``--target=json`` fuzzes the JSON reader instead (:func:`fuzz.oracle.check_json` on JSON text),
seeded with the JSON form of the same seeds, with a dictionary of the schema's field names as
keys, in ``fuzz/work/json-*``::

    SOD_CORPUS=../shared/corpus python3 fuzz/harness.py --campaign 200000 --target=json -max_len=8192

``--target=zfs`` fuzzes the game's archives (:func:`fuzz.oracle.check_zfs`), seeded with the
archives under ``SOD_CORPUS`` and archives drawn from the archive schema, in ``fuzz/work/zfs-*``::

    SOD_CORPUS=../shared/corpus python3 fuzz/harness.py --campaign 200000 --target=zfs -max_len=4096

``--target=gltf`` fuzzes the glTF import (:func:`fuzz.oracle.check_gltf`), seeded with our
GLB exports of the seeds (and each as ``.gltf`` JSON with ``data:`` URIs), up to 16 kB each,
with a dictionary of the glTF keys they use, in ``fuzz/work/gltf-*``::

    SOD_CORPUS=../shared/corpus python3 fuzz/harness.py --campaign 200000 --target=gltf -max_len=16384
"""

from __future__ import annotations

import hashlib
import os
import shutil
import sys
import time
import warnings
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
WORK = HERE / "work"
SEEDS = WORK / "seeds"
GENERATED_PER_KIND = 40
"""Generated seeds per (version, level): enough to reach every version's branches."""
DEFAULT_FLAGS = ("-timeout=1", "-rss_limit_mb=512")

if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))


def _store(folder: Path, data: bytes, prefix: str) -> None:
    name = f"{prefix}-{hashlib.sha1(data).hexdigest()[:16]}"
    (folder / name).write_bytes(data)


def generated_files(per_kind: int = GENERATED_PER_KIND) -> list[bytes]:
    """Files built from the schema's strategies: each version, plausible and structural."""
    from hypothesis import HealthCheck, given, settings

    from sodschema.derived.strategies import sod_files
    from sodschema.format.versions import SUPPORTED

    found: list[bytes] = []
    for version in SUPPORTED:
        for plausible in (True, False):
            @settings(max_examples=per_kind, database=None, derandomize=True, deadline=None,
                      suppress_health_check=list(HealthCheck))
            @given(sod_files(version=version, plausible=plausible))
            def collect(data: bytes) -> None:
                found.append(data)

            collect()
    return found


def prepare_seeds() -> Path:
    """Fill ``fuzz/work/seeds`` once (a marker file says it is done); returns the folder."""
    marker = SEEDS / ".complete"
    if marker.exists():
        return SEEDS
    if SEEDS.exists():
        shutil.rmtree(SEEDS)
    SEEDS.mkdir(parents=True)
    corpus = os.environ.get("SOD_CORPUS")
    if corpus:
        root = Path(corpus)
        if not root.is_dir():
            raise SystemExit(f"SOD_CORPUS={corpus!r} is not a folder")
        for path in sorted(root.rglob("*")):
            if path.is_file() and path.suffix.lower() == ".sod":
                _store(SEEDS, path.read_bytes(), "real")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for data in generated_files():
            _store(SEEDS, data, "gen")
    marker.write_text("")
    return SEEDS


def _derived_seeds(name: str, derive) -> Path:
    """``fuzz/work/<name>``, filled once (a marker file says it is done) with what
    ``derive(sod)`` makes of every seed that parses: ``(prefix, bytes)`` pairs."""
    folder = WORK / name
    marker = folder / ".complete"
    if marker.exists():
        return folder
    if folder.exists():
        shutil.rmtree(folder)
    folder.mkdir(parents=True)
    import sodschema

    for path in sorted(prepare_seeds().iterdir()):
        if path.name.startswith("."):
            continue
        try:
            sod = sodschema.parse(path.read_bytes())
        except sodschema.SodError:
            continue
        for prefix, data in derive(sod):
            _store(folder, data, prefix)
    marker.write_text("")
    return folder


def prepare_json_seeds(max_size: int = 8192) -> Path:
    """The JSON form of every seed that parses and is at most ``max_size`` bytes as JSON."""
    from sodschema.derived.jsonform import dumps

    def derive(sod):
        text = dumps(sod).encode()
        return [("json", text)] if len(text) <= max_size else []

    return _derived_seeds("json-seeds", derive)


def prepare_gltf_seeds(max_size: int = 16384) -> Path:
    """Our GLB export of every seed that parses (and the same as glTF JSON with ``data:``
    URIs), each at most ``max_size`` bytes."""
    import base64
    import json

    from sodschema.gltf import to_gltf

    def derive(sod):
        glb = to_gltf(sod, binary=True).files["model.glb"]
        gltf = to_gltf(sod, binary=False).files
        doc = json.loads(gltf["model.gltf"])
        for buffer in doc.get("buffers", []):
            buffer["uri"] = "data:application/octet-stream;base64," + base64.b64encode(gltf["model.bin"]).decode()
        text = json.dumps(doc, separators=(",", ":")).encode()
        return [(prefix, data) for prefix, data in (("glb", glb), ("gltf", text)) if len(data) <= max_size]

    return _derived_seeds("gltf-seeds", derive)


def gltf_dictionary() -> Path:
    """A libFuzzer dictionary for the glTF target: every key the seeds' JSON uses, and the
    numbers at the edges of what a count, an offset or a component type holds."""
    import json

    keys: set[str] = set()

    def walk(value) -> None:
        if isinstance(value, dict):
            keys.update(value)
            for v in value.values():
                walk(v)
        elif isinstance(value, list):
            for v in value:
                walk(v)

    for path in sorted(prepare_gltf_seeds().iterdir()):
        data = path.read_bytes()
        if data[:4] == b"glTF":
            size = int.from_bytes(data[12:16], "little")
            data = data[20:20 + size]
        try:
            walk(json.loads(data))
        except ValueError:
            continue
    tokens = [f'"{k}":' for k in sorted(keys)] + list(_JSON_TOKENS) + [
        "5120", "5121", "5122", "5123", "5125", "5126", "34962", "34963", "4294967295", "2147483648",
        '"SCALAR"', '"VEC2"', '"VEC3"', '"VEC4"', '"MAT4"', '"KHR_mesh_quantization"', '"data:"', '"../"',
        '"byteStride":', '"sparse":', '"normalized":true', '"matrix":', "glTF", "JSON"]
    path = WORK / "gltf.dict"
    path.write_text("".join(f"{json.dumps(t)}\n" for t in tokens))
    return path


_JSON_TOKENS = ("null", "true", "false", "[]", "{}", "0", "-1", "65535", "65536", "4294967296",
                "1e39", "-0.0", "0.5", '"f32"', '{"f32": "7fc00001"}', '{"f32": "ff800000"}',
                '"1.8"', '"1.93"', '"Storm3D_SW"', '"StarTrekDB"', '"\\u00ff"', '"\\ud800"')


def json_dictionary() -> Path:
    """A libFuzzer dictionary for the JSON target: every schema field name as a key (found
    by walking the schema) and the values that sit at the edges of what a field holds."""
    import json

    from fuzz.oracle import field_names

    path = WORK / "json.dict"
    tokens = [f'"{name}":' for name in sorted(field_names())] + list(_JSON_TOKENS)
    path.write_text("".join(f"{json.dumps(t)}\n" for t in tokens))
    return path


ZFS_PER_KIND = 60
"""Generated archive seeds per level (plausible, structural)."""


def prepare_zfs_seeds() -> Path:
    """``fuzz/work/zfs-seeds``, filled once: the archives under ``SOD_CORPUS`` (copied) and
    archives drawn from the archive schema (:func:`sodschema.derived.strategies.archive_files`,
    both levels, a few entries to a block so that the chain has several blocks)."""
    folder = WORK / "zfs-seeds"
    marker = folder / ".complete"
    if marker.exists():
        return folder
    if folder.exists():
        shutil.rmtree(folder)
    folder.mkdir(parents=True)
    corpus = os.environ.get("SOD_CORPUS")
    if corpus:
        for path in sorted(Path(corpus).rglob("*.zfs")):
            _store(folder, path.read_bytes(), "real")
    from sodschema.derived.strategies import archive_files, seeded_examples

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for plausible in (True, False):
            drawn = archive_files(plausible, max_entries=6, max_data=40, max_per_block=3)
            for data in seeded_examples(drawn, ZFS_PER_KIND, f"zfs-{plausible}", key=lambda b: b):
                _store(folder, data, "gen")
    marker.write_text("")
    return folder


def zfs_dictionary() -> Path:
    """A libFuzzer dictionary for the archive target: the magic, the stock header values and
    the names a hostile archive would try (libFuzzer's escapes: ``\x01`` a byte, ``\\`` a
    backslash)."""
    tokens = ["ZFSF", r"\x01\x00\x00\x00", r"\x10\x00\x00\x00", r"d\x00\x00\x00", r"\x1c\x00\x00\x00",
              r"\x00\x00\x00\x00", r"\xff\xff\xff\xff", "..", "/", r"\\", "c:", ".odf", ".tt"]
    path = WORK / "zfs.dict"
    path.write_text("".join(f'"{t}"\n' for t in tokens))
    return path


TARGETS = ("sod", "json", "gltf", "zfs")
_SEEDS = {"sod": prepare_seeds, "json": prepare_json_seeds, "gltf": prepare_gltf_seeds, "zfs": prepare_zfs_seeds}
_DICTIONARIES = {"json": json_dictionary, "gltf": gltf_dictionary, "zfs": zfs_dictionary}


SLOW_CPU = 1.0
"""Seconds of CPU an input of the glTF target may take; more is a finding, raised (so that
libFuzzer keeps the input) rather than left to its wall-clock timeout, which on a loaded
machine fires on inputs that are not slow and ends the process without saving the input."""
_TIMEOUTS = {"gltf": "-timeout=10"}
"""libFuzzer's own timeout per target where it differs from ``DEFAULT_FLAGS``."""


def test_one_input(data: bytes) -> None:
    """The libFuzzer entry point: the oracle, on bytes libFuzzer chose."""
    if _TARGET == "json":
        _ORACLE.check_json(data)
    elif _TARGET == "zfs":
        _ORACLE.check_zfs(data)
    elif _TARGET == "gltf":
        started = time.process_time()
        _ORACLE.check_gltf(data)
        spent = time.process_time() - started
        if spent > SLOW_CPU:
            raise AssertionError(f"the import took {spent:.2f} s of CPU on this input")
    else:
        _ORACLE.check(data)


CHUNK = 100_000
"""Executions per libFuzzer run of a campaign."""


def campaign(total: int, flags: list[str]) -> int:
    """Run libFuzzer in chunks until ``total`` executions are done; returns the number done.

    Each chunk is a fresh process (so a finding ends only its chunk); its executions are read
    from libFuzzer's final statistics. Findings stay in ``fuzz/work/artifacts``.
    """
    import re
    import subprocess
    import time

    target = next((f.split("=", 1)[1] for f in flags if f.startswith("--target=")), "sod")
    _SEEDS[target]()
    done = 0
    started = time.monotonic()
    env = dict(os.environ, OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1", MKL_NUM_THREADS="1")
    chunk = 0
    while done < total:
        chunk += 1
        runs = min(CHUNK, total - done)
        proc = subprocess.run(
            [sys.executable, str(Path(__file__).resolve()), f"-runs={runs}", "-print_final_stats=1", *flags],
            env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, errors="replace",
        )
        log = WORK / ("campaign.log" if target == "sod" else f"campaign-{target}.log")
        with log.open("a") as out:
            out.write(proc.stderr)
        counted = re.findall(r"stat::number_of_executed_units:\s*(\d+)", proc.stderr)
        ran = int(counted[-1]) if counted else 0
        done += ran
        elapsed = time.monotonic() - started
        print(f"chunk {chunk}: {ran} executions, exit {proc.returncode}; total {done} in {elapsed:.0f} s "
              f"({done / max(elapsed, 1e-9):.0f} exec/s)", flush=True)
        if ran == 0:
            raise SystemExit("a chunk ran no input (see fuzz/work/campaign.log)")
    return done


def main(argv: list[str]) -> None:
    """Prepare the seeds and run libFuzzer over them (or replay files with ``--replay``)."""
    global _ORACLE, _TARGET
    if len(argv) > 2 and argv[1] == "--campaign":
        campaign(int(argv[2]), argv[3:])
        return
    if len(argv) > 1 and argv[1] == "--replay":
        from fuzz import oracle

        for name in argv[2:]:
            data = Path(name).read_bytes()
            if name.lower().endswith((".glb", ".gltf")):
                oracle.check_gltf(data)
            elif name.lower().endswith(".zfs"):
                oracle.check_zfs(data)
            else:
                oracle.check(data)
        return

    import atheris

    with atheris.instrument_imports(include=["sodschema", "fuzz"]):
        import construct  # noqa: F401  (instrumented for coverage)

        import sodschema  # noqa: F401
        from fuzz import oracle
    _ORACLE = oracle

    _TARGET = next((a.split("=", 1)[1] for a in argv[1:] if a.startswith("--target=")), "sod")
    if _TARGET not in TARGETS:
        raise SystemExit(f"--target must be one of {TARGETS}")
    argv = [a for a in argv if not a.startswith("--target=")]
    flags = [a for a in argv[1:] if a.startswith("-")]
    folders = [a for a in argv[1:] if not a.startswith("-")]
    for default in (_TIMEOUTS.get(_TARGET, DEFAULT_FLAGS[0]), *DEFAULT_FLAGS[1:]):
        if not any(f.startswith(default.split("=")[0] + "=") for f in flags):
            flags.append(default)
    if not folders:  # the default run: our own corpus folder, then the seeds
        prefix = "" if _TARGET == "sod" else f"{_TARGET}-"
        corpus, artifacts = WORK / f"{prefix}corpus", WORK / f"{prefix}artifacts"
        corpus.mkdir(parents=True, exist_ok=True)
        artifacts.mkdir(parents=True, exist_ok=True)
        seeds = _SEEDS[_TARGET]()
        folders = [str(corpus), str(seeds)]
        if not any(f.startswith("-artifact_prefix=") for f in flags):
            flags.append(f"-artifact_prefix={artifacts}/")
        if _TARGET in _DICTIONARIES and not any(f.startswith("-dict=") for f in flags):
            flags.append(f"-dict={_DICTIONARIES[_TARGET]()}")
    atheris.Setup([argv[0], *flags, *folders], test_one_input)
    atheris.Fuzz()


_ORACLE = None
_TARGET = "sod"

if __name__ == "__main__":
    main(sys.argv)
