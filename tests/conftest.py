"""Shared fixtures: the real-file corpus, read only through SOD_CORPUS.

Without SOD_CORPUS the corpus tests skip, saying why; with SOD_CORPUS set to a folder that
does not exist (or has no MANIFEST.tsv) they fail, since that is a broken setup, not an
absent one.
"""

from __future__ import annotations

import csv
import fcntl
import json
import os
import shlex
import shutil
import subprocess
from dataclasses import dataclass
from pathlib import Path

import pytest
from hypothesis import HealthCheck, settings

# Hypothesis in CI: few examples (CI time is shared), the same ones every run, no example
# database, no deadlines (a slow machine is not a bug). HYPOTHESIS_PROFILE=fuzz runs every
# property that does not set its own max_examples 200 times longer, randomly.
settings.register_profile("ci", max_examples=10, deadline=None, database=None, derandomize=True, print_blob=True,
                          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
settings.register_profile("fuzz", deadline=None, max_examples=2000,
                          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))

SUPPORTED_CORPUS_VERSIONS = {"1.0", "1.2", "1.4", "1.5", "1.6", "1.7", "1.8", "1.93"}


@dataclass(frozen=True)
class CorpusFile:
    path: Path
    name: str
    version: str
    magic: str
    size: int

    def read(self) -> bytes:
        return self.path.read_bytes()


def corpus_root() -> Path | None:
    value = os.environ.get("SOD_CORPUS")
    return Path(value) if value else None


def _manifest() -> list[CorpusFile] | None:
    root = corpus_root()
    if root is None:
        return None
    manifest = root / "MANIFEST.tsv"
    if not manifest.is_file():
        return []
    with manifest.open(newline="") as f:
        rows = list(csv.DictReader(f, delimiter="\t"))
    return [CorpusFile(root / r["file"], r["file"], r["version"], r["magic"], int(r["bytes"])) for r in rows]


_FILES = _manifest()


def corpus_files(*, supported: bool | None = True) -> list:
    """pytest params, one per corpus file (ids are the file names); one skipping param if unset."""
    if _FILES is None:
        return [pytest.param(None, marks=pytest.mark.skip(reason="SOD_CORPUS is not set: real-file tests skipped"), id="no-corpus")]
    if not _FILES:
        return [pytest.param(None, id="corpus-missing")]
    chosen = [f for f in _FILES if supported is None or (f.version in SUPPORTED_CORPUS_VERSIONS) == supported]
    return [pytest.param(f, id=f.name) for f in chosen]


def need(corpus_file: CorpusFile | None) -> CorpusFile:
    """Fail loudly when SOD_CORPUS names a folder that is not there."""
    if corpus_file is None:
        pytest.fail(f"SOD_CORPUS={os.environ.get('SOD_CORPUS')!r} has no MANIFEST.tsv (folder missing?)")
    if not corpus_file.path.is_file():
        pytest.fail(f"corpus file missing: {corpus_file.path}")
    return corpus_file


def stock_archive(name: str) -> Path:
    """The stock archive ``name`` of the corpus (``archives/armada1/``): skips without
    SOD_CORPUS, fails where SOD_CORPUS is set and the archive is missing."""
    root = corpus_root()
    if root is None:
        pytest.skip("SOD_CORPUS is not set: the stock archives are not here")
    path = root / "archives" / "armada1" / name
    if not path.is_file():
        pytest.fail(f"SOD_CORPUS={os.environ.get('SOD_CORPUS')!r} has no {path}")
    return path


@pytest.fixture
def made_up_version(monkeypatch):
    """Add a supported version of our own to the version table, after the last real one, for
    this test only: what a new version of the format would be, with no real file. The package
    reads the table through one name (``versions.TABLE``), so this is one patch. Returns the
    version's name."""
    import struct

    from sodschema.format import versions

    name = "1.94"
    bits = struct.unpack("<I", struct.pack("<f", float(name)))[0]
    row = versions.Version(name, bits, True, False, "made up by a test; no real file")
    assert bits > versions.TABLE.rows[-1].bits and name not in versions.TABLE
    monkeypatch.setattr(versions, "TABLE", versions.TABLE.with_row(row))
    return name


REPO = Path(__file__).resolve().parent.parent

NODE_PREFIX = REPO / ".ci" / "node"
"""Where the node tools are installed (``node_modules`` below it); ignored by git."""

NODE_TOOLS = ("kaitai-struct-compiler@0.11.0", "js-yaml@4.1.0", "gltf-validator@2.0.0-dev.3.10",
              "@gltf-transform/cli@4.5.1")
"""The pinned node tools of the cross-checks: the Kaitai Struct compiler (tests/test_ksy.py,
with js-yaml to read the .ksy), the Khronos glTF Validator (tests/test_gltf.py) and
glTF-Transform (tests/test_gltf_tools.py). ``.ci/run`` installs the same (tests/test_project.py
checks)."""

NPM_INSTALL = ("npm", "install", "--prefix", ".ci/node", "--no-audit", "--no-fund", "--loglevel=error",
               "--save-exact", *NODE_TOOLS)
"""The command that installs them, run in the checkout."""


def _installed(tool: str) -> bool:
    name, _, version = tool.rpartition("@")
    manifest = NODE_PREFIX / "node_modules" / name / "package.json"
    try:
        return json.loads(manifest.read_text(encoding="utf-8")).get("version") == version
    except (OSError, ValueError):
        return False


_NODE_TOOLS: dict[str, str] = {}
"""What this process found: ``{"problem": why}`` once :func:`node_tools` failed, ``{}`` before."""


def node_tools() -> Path:
    """The ``node_modules`` folder of the pinned node tools, installed by this test session
    on first use where node and npm exist, so the README's test command needs nothing more.
    Installed once: the xdist workers take a lock, and the first installs while the others
    wait and then find the tools there. Where node or npm is missing, or the install fails,
    the tests skip (under CI they fail), saying which command to run; a failure is not retried."""
    modules = NODE_PREFIX / "node_modules"
    if "problem" not in _NODE_TOOLS and "ready" not in _NODE_TOOLS:
        problem = _install_node_tools()
        _NODE_TOOLS["problem" if problem else "ready"] = problem
    if "problem" in _NODE_TOOLS:
        missing_tool(_NODE_TOOLS["problem"])
    return modules


def _install_node_tools() -> str:
    """Install the node tools unless they are there; the problem in words, or ``""``."""
    command = " ".join(NPM_INSTALL)
    for program in ("node", "npm"):
        if shutil.which(program) is None:
            return (f"{program} is not installed: the cross-checks with the Kaitai compiler, the glTF "
                    f"validator and glTF-Transform need node and npm (with them, this test session runs "
                    f"`{command}` itself)")
    if all(map(_installed, NODE_TOOLS)):
        return ""
    NODE_PREFIX.mkdir(parents=True, exist_ok=True)
    with open(NODE_PREFIX / ".install.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)  # one worker installs; the others wait for it, then find the tools
        if all(map(_installed, NODE_TOOLS)):
            return ""
        try:
            done = subprocess.run(NPM_INSTALL, cwd=REPO, capture_output=True, text=True, timeout=900)
        except subprocess.TimeoutExpired:
            return f"`{command}` took more than 15 minutes"
        if done.returncode != 0 or not all(map(_installed, NODE_TOOLS)):
            return f"`{command}` failed: {(done.stderr or done.stdout).strip()[-400:]}"
    return ""


BPY_PREFIX = REPO / ".ci" / "bpy45"
"""The virtual environment of the Blender 4.5 module (``bpy``, about 370 MB); ignored by git."""

BPY_REQUIREMENT = "bpy==4.5.*"
"""Blender 4.5 LTS as a Python module, for Python 3.11 (tests/test_blender_addon.py)."""

BPY_VENV = ("python3", "-m", "venv", ".ci/bpy45")
BPY_INSTALL = (".ci/bpy45/bin/python", "-m", "pip", "install", "--quiet", BPY_REQUIREMENT)
"""The commands that make it, run in the checkout (``.ci/run`` runs the same: tests/test_project.py
checks)."""

BLENDER_APT = "apt-get install -y blender python3-numpy"
"""What installs Blender 3.4 (Debian's, with the Python it is built for): as root, so never by a test."""


def _bpy_ready(prefix: Path) -> bool:
    """Whether ``prefix`` holds a python with the Blender 4.5 module installed."""
    return (prefix / "bin" / "python").is_file() and any(prefix.glob("lib/python*/site-packages/bpy-4.5.*.dist-info"))


_BPY: dict[str, str] = {}
"""What this process found: ``{"problem": why}`` once :func:`bpy_python` failed, ``{}`` before."""


def bpy_python() -> str:
    """The python of the Blender 4.5 module: ``SOD_BPY_PYTHON`` where set, else
    ``.ci/bpy45/bin/python``, which this test session makes on first use (a virtual
    environment and ``pip install 'bpy==4.5.*'``, about 370 MB downloaded once), as it installs
    the node tools: once, the xdist workers waiting on a lock for the first. Where it cannot be
    made, the tests skip (under CI they fail), saying which commands to run; not retried."""
    given = os.environ.get("SOD_BPY_PYTHON")
    if given:
        if not Path(given).is_file():
            missing_tool(f"SOD_BPY_PYTHON={given!r} is not a file: Blender 4.5 tests skipped")
        return given
    if not _BPY:
        problem = install_bpy(BPY_PREFIX)
        _BPY["problem" if problem else "ready"] = problem
    if "problem" in _BPY:
        missing_tool(_BPY["problem"])
    return str(BPY_PREFIX / "bin" / "python")


def install_bpy(prefix: Path, run=subprocess.run) -> str:
    """Make the Blender 4.5 module's environment at ``prefix`` unless it is there; the problem in
    words, or ``""``. ``run`` runs a command (``subprocess.run``'s signature)."""
    commands = [_in(BPY_VENV, prefix), _in(BPY_INSTALL, prefix)]
    shown = " && ".join(map(shlex.join, (BPY_VENV, BPY_INSTALL)))
    if _bpy_ready(prefix):
        return ""
    if shutil.which(commands[0][0]) is None:
        return f"{commands[0][0]} is not installed: the Blender 4.5 tests need it to make the bpy module (`{shown}`)"
    prefix.parent.mkdir(parents=True, exist_ok=True)
    with open(prefix.parent / f".{prefix.name}.install.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)  # one worker installs; the others wait for it, then find it there
        if _bpy_ready(prefix):
            return ""
        for command in commands[0 if not (prefix / "bin" / "python").is_file() else 1:]:
            try:
                done = run(command, cwd=REPO, capture_output=True, text=True, timeout=1800)
            except subprocess.TimeoutExpired:
                return f"`{' '.join(command)}` took more than 30 minutes"
            if done.returncode != 0:
                return f"`{' '.join(command)}` failed: {(done.stderr or done.stdout).strip()[-400:]}"
        if not _bpy_ready(prefix):
            return f"`{shown}` ran, but {prefix} holds no Blender 4.5 module"
    return ""


def _in(command: tuple[str, ...], prefix: Path) -> list[str]:
    """``command`` (written for ``.ci/bpy45``) for the environment at ``prefix``."""
    return [str(prefix / part[len(".ci/bpy45/"):]) if part.startswith(".ci/bpy45/") else
            str(prefix) if part == ".ci/bpy45" else part for part in command]


def blender_program() -> str:
    """The ``blender`` program (Debian's Blender 3.4). A test cannot install it (that needs
    root): where it is missing the tests skip, saying the command (under CI they fail)."""
    found = shutil.which("blender")
    if found is None:
        missing_tool(f"Blender 3.4 is not on PATH, and a test cannot install it (that needs root): run "
                     f"`sudo {BLENDER_APT}`; Blender 3.4 tests skipped")
    return str(found)


def missing_tool(why: str) -> None:
    """Skip on a developer's machine; under CI (which installs everything) a missing tool fails."""
    if os.environ.get("CI"):
        pytest.fail(f"{why}; .ci/run should have installed it")
    pytest.skip(why)
