"""Benchmark: the start-up of ``sod info`` as a user's install has it.

The other benchmarks time the checkout they run in (an editable install, whose import hook and
whatever ``.pth`` files the machine's Python carries are paid by every process). This one makes
a fresh virtual environment, installs the project into it as the README's first command does
(``pip install .``: bytecode compiled, no import hook), and times in fresh processes, in
interleaved rounds (after two untimed ones):

* ``python -c pass``, the interpreter alone: the baseline of the same run;
* ``python -c 'import numpy, construct'``, the two libraries every command needs, imported as
  ``sod`` imports them (``OPENBLAS_NUM_THREADS=1`` unless the environment sets it);
* ``sod info examples/shuttle.sod``, the command;
* with ``--against REV``, the same command as the git revision ``REV`` of this checkout installs
  it (into an environment of its own, from ``git archive``), so that a change is judged by the
  ratio of the two in the same rounds rather than by two runs minutes apart.

Each line gives the median wall clock (quartiles, fastest) and the median CPU time of the
process; then the command against the baseline and against the libraries' import, and the
issue's target (0.25 s wall on a quiet machine) beside the load average, since wall clock on a
shared machine is only as quiet as the machine.

    python3 bench/startup.py [--runs 41] [--venv DIR] [--against REV]

``--venv DIR`` reuses (or makes) that environment instead of a temporary one (with
``--against``, the revision's environment is ``DIR-REV``). Needs pip and the package index (or
pip's cache) for the dependencies, and git for ``--against``.
"""

from __future__ import annotations

import argparse
import os
import re
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

TOP = Path(__file__).resolve().parent.parent
TARGET = 0.25


def _environment(venv: Path, source: Path = TOP) -> Path:
    """The environment's bin folder, with the project at ``source`` installed as a user installs it."""
    bin_dir = venv / ("Scripts" if os.name == "nt" else "bin")
    if not (bin_dir / "python").exists() and not (bin_dir / "python.exe").exists():
        subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
    subprocess.run([str(bin_dir / "python"), "-m", "pip", "install", "--quiet", "--disable-pip-version-check",
                    "--force-reinstall", "--no-deps", str(source)], check=True)
    subprocess.run([str(bin_dir / "python"), "-m", "pip", "install", "--quiet", "--disable-pip-version-check",
                    str(source)], check=True)  # the dependencies, as the README's command installs them
    return bin_dir


def _revision(rev: str, into: Path) -> Path:
    """The files of git revision ``rev`` of this checkout, written out under ``into``."""
    into.mkdir(parents=True, exist_ok=True)
    archive = subprocess.run(["git", "-C", str(TOP), "archive", "--format=tar", rev], capture_output=True)
    if archive.returncode != 0:
        raise SystemExit(f"git archive {rev}: {archive.stderr.decode(errors='replace').strip()}")
    subprocess.run(["tar", "-x", "-C", str(into)], input=archive.stdout, check=True)
    return into


def _time(cmd: list[str], env: dict[str, str]) -> tuple[float, float]:
    start = time.perf_counter()
    process = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, cwd=TOP)
    _, status, usage = os.wait4(process.pid, 0)
    wall = time.perf_counter() - start
    if status != 0:
        raise SystemExit(f"{' '.join(cmd)} failed (status {status})")
    return wall, usage.ru_utime + usage.ru_stime


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--runs", type=int, default=41, help="timed rounds (default 41)")
    parser.add_argument("--venv", type=Path, help="the environment to use (default: a temporary one)")
    parser.add_argument("--against", metavar="REV", help="also time sod info as git revision REV installs it")
    args = parser.parse_args(argv)
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONDONTWRITEBYTECODE",
                                                           "PYTHONPYCACHEPREFIX")}
    with tempfile.TemporaryDirectory(prefix="sod-startup-") as scratch:
        venv = args.venv or Path(scratch) / "venv"
        bin_dir = _environment(venv)
        python = str(bin_dir / "python")
        shuttle = str(TOP / "examples" / "shuttle.sod")
        commands = {
            "python -c pass": [python, "-c", "pass"],
            "python -c 'import numpy, construct'": [python, "-c", "import os; os.environ.setdefault('OPENBLAS_NUM_THREADS', '1'); import numpy, construct"],
            "sod info examples/shuttle.sod": [str(bin_dir / "sod"), "info", shuttle],
        }
        if args.against:
            tag = re.sub(r"[^\w.-]", "_", args.against)
            old = _environment(venv.with_name(f"{venv.name}-{tag}"),
                               _revision(args.against, Path(scratch) / "revision"))
            commands[f"sod info, as {args.against} installs it"] = [str(old / "sod"), "info", shuttle]
        times: dict[str, tuple[list[float], list[float]]] = {k: ([], []) for k in commands}
        load = os.getloadavg()[0]
        for round_ in range(args.runs + 2):
            for name, cmd in commands.items():
                wall, cpu = _time(cmd, env)
                if round_ >= 2:
                    times[name][0].append(wall)
                    times[name][1].append(cpu)
        load = max(load, os.getloadavg()[0])
    print(f"python {sys.version.split()[0]}, {os.cpu_count()} CPUs, load average {load:.1f}; "
          f"{args.runs} interleaved rounds, fresh processes, the project installed with pip install .")
    medians = {}
    for name, (walls, cpus) in times.items():
        walls = sorted(walls)
        medians[name] = statistics.median(walls)
        print(f"  {name:<38} {medians[name] * 1000:5.0f} ms wall (quartiles {walls[len(walls) // 4] * 1000:.0f} to "
              f"{walls[3 * len(walls) // 4] * 1000:.0f}, fastest {walls[0] * 1000:.0f})   "
              f"{statistics.median(cpus) * 1000:5.0f} ms CPU")
    bare, floor, info = (medians[k] for k in list(commands)[:3])  # in the order they are listed above
    print(f"  sod info / python -c pass              {info / bare:5.1f}x")
    print(f"  sod info - import numpy, construct     {(info - floor) * 1000:5.0f} ms (sodschema's own share)")
    if args.against:
        pairs = zip(times["sod info examples/shuttle.sod"][0], times[list(commands)[3]][0])
        within = statistics.median(new / old for new, old in pairs)
        print(f"  sod info, this checkout / {args.against:<12} {within:5.2f}x (median over rounds of the ratio within a round)")
    verdict = "met" if info <= TARGET else "NOT met"
    print(f"target: sod info start-up {info:.3f} s wall <= {TARGET} s on a quiet machine: {verdict} "
          f"(load average {load:.1f})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
