"""Mutation testing of the method's modules with cosmic-ray (``make mutation``).

cosmic-ray edits a module on disk, runs a test command and restores the file, once per
mutant. This script runs it on a *copy* of the working tree (so a mutant never leaks into
the tree you work in), with the copy's ``src`` first on ``PYTHONPATH`` and a Numba cache
of its own (one copy per module, so that modules can be mutated in parallel processes).
A mutant changes the cache folder of every kernel that imports the mutated module
(``carrier_landing.kernel_cache``), so it is compiled afresh; the cache entries of the
mutated module and of every module that imports it are deleted before each mutant all the
same, so that the copy's cache does not keep a folder per mutant.

Each module runs only the tests that pin it (``MODULES`` below), with ``-x`` so that a
killed mutant stops at its first failing test.

Usage::

    python tools/mutation.py                       # every module in MODULES
    python tools/mutation.py smc.py        # one module (path under the package)
    python tools/mutation.py --report              # summarise the sessions on disk
    python tools/mutation.py --run-tests smc.py   # the per-mutant command

Results: ``results/mutation/<module>.sqlite`` (cosmic-ray sessions, resumable: re-running
continues where it stopped) and ``results/mutation/summary.md`` (score per module and every
surviving mutant with its diff), where each survivor is read and argued equivalent or
given a test; lines marked ``# pragma: no mutate`` (whole lines: use sparingly) are
skipped.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = "carrier_landing"
OUT = ROOT / "results" / "mutation"

CAPF_TESTS = ["tests/test_capf_controller.py", "tests/test_capf.py", "tests/test_capf_smoothing.py"]
# Module (under src/carrier_landing) -> the tests that pin it, fastest first.
MODULES: dict[str, list[str]] = {
    "campaign/stats.py": ["tests/test_report.py"],
    "campaign/report.py": ["tests/test_report.py"],
    "simulation/waveoff.py": ["tests/test_waveoff.py"],
    "simulation/faults.py": ["tests/test_faults.py"],
    "smc.py": ["tests/test_smc.py"],
    "control/problem.py": ["tests/test_problem.py"],
    "guidance/predictors.py": ["tests/test_predictors.py"],
    "control/capf/controller.py": CAPF_TESTS,
    "control/capf/kernel.py": CAPF_TESTS,
    "control/capf/lanes.py": ["tests/test_capf_lanes.py", *CAPF_TESTS],
    "control/mppi/kernel.py": ["tests/test_mppi.py"],
    "vecmath.py": ["tests/test_vecmath.py"],
    "guidance/deck_filter.py": ["tests/test_predictors.py"],
    "kernel_cache.py": ["tests/test_numba_cache.py"],
    "simulation/touchdown.py": ["tests/test_statuses.py"],
    "simulation/metrics.py": ["tests/test_loads.py", "tests/test_closed_loop.py"],
    "simulation/actuators.py": ["tests/test_statuses.py"],
    "simulation/loop.py": ["tests/test_statuses.py", "tests/test_controller_interface.py"],
    "control/registry.py": ["tests/test_controller_interface.py"],
}


# Operators that only make sense on integers (bit shifts, bitwise logic, floor division and
# modulo replacing float arithmetic): on this float code their mutants are type errors that
# any test kills, so they cost a test run each and prove nothing.
EXCLUDED_OPERATORS = [
    r"core/ReplaceBinaryOperator_.*_(FloorDiv|Mod|RShift|LShift|BitOr|BitAnd|BitXor)$",
    r"core/ReplaceBinaryOperator_(FloorDiv|Mod|RShift|LShift|BitOr|BitAnd|BitXor)_.*",
]


def _module_name(path: Path, base: Path) -> str:
    rel = path.relative_to(base).with_suffix("")
    return ".".join(rel.parts)


def dependents(tree: Path, module: str) -> set[str]:
    """Stems of the source and test modules that import ``module``, transitively."""
    src = tree / "src"
    files = list((src / PACKAGE).rglob("*.py")) + list((tree / "tests").glob("*.py"))
    names = {}
    for f in files:
        base = src if f.is_relative_to(src) else tree / "tests"
        names[_module_name(f, base)] = f
    imports: dict[str, set[str]] = {}
    pattern = re.compile(r"^\s*(?:from\s+([\w.]+)\s+import|import\s+([\w.]+))", re.M)
    for name, f in names.items():
        found = set()
        for a, b in pattern.findall(f.read_text()):
            target = a or b
            if target in names:
                found.add(target)
        imports[name] = found
    target = f"{PACKAGE}." + module.removesuffix(".py").replace("/", ".")
    closure = {target}
    changed = True
    while changed:
        changed = False
        for name, deps in imports.items():
            if name not in closure and deps & closure:
                closure.add(name)
                changed = True
    return {n.rsplit(".", 1)[-1] for n in closure}


def drop_numba_caches(tree: Path, module: str) -> int:
    """Delete the cached kernels of ``module`` and of every module importing it."""
    cache = tree / ".numba-cache"
    if not cache.is_dir():
        return 0
    stems = dependents(tree, module)
    removed = 0
    for f in cache.rglob("*"):
        if f.suffix in (".nbi", ".nbc") and f.name.split(".", 1)[0] in stems:
            f.unlink()
            removed += 1
    return removed


def _env(tree: Path) -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = str(tree / "src") + os.pathsep + str(tree / "tests")
    env["NUMBA_CACHE_DIR"] = str(tree / ".numba-cache")
    env.pop("CI", None)
    return env


def run_tests(module: str) -> int:
    """The per-mutant test command (run by cosmic-ray inside the copy)."""
    tree = Path.cwd()
    drop_numba_caches(tree, module)
    tests = [t for t in MODULES[module] if (tree / t).exists()]
    cmd = [sys.executable, "-m", "pytest", "-x", "-q", "-p", "no:cacheprovider", *tests]
    return subprocess.call(cmd, cwd=tree, env=_env(tree), stdout=subprocess.DEVNULL)


def copy_tree(tree: Path) -> None:
    """A fresh copy of the tracked and untracked (not ignored) files of the working tree."""
    listed = subprocess.run(
        ["git", "ls-files", "-co", "--exclude-standard", "-z"],
        cwd=ROOT, check=True, capture_output=True, text=True,
    ).stdout.split("\0")  # fmt: skip
    if tree.exists():
        shutil.rmtree(tree)
    for rel in filter(None, listed):
        src = ROOT / rel
        if src.is_file():
            dst = tree / rel
            dst.parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, dst)


def _session(module: str) -> Path:
    return OUT / (module.replace("/", "__").removesuffix(".py") + ".sqlite")


def _sample(session: Path, fraction: float, seed: int = 2024) -> None:
    """Keep a random ``fraction`` of the pending mutants (the rest: skipped, 'sampled out')."""
    import random

    from cosmic_ray.work_db import use_db
    from cosmic_ray.work_item import WorkerOutcome, WorkResult

    with use_db(str(session)) as db:
        items = sorted(item.job_id for item in db.pending_work_items)
        keep = set(random.Random(seed).sample(items, round(fraction * len(items))))
        for job_id in items:
            if job_id not in keep:
                db.set_result(
                    job_id, WorkResult(output="sampled out", worker_outcome=WorkerOutcome.SKIPPED)
                )


def _retest_survivors(session: Path) -> int:
    """Make the surviving mutants pending again (after new tests were written)."""
    import sqlite3

    with sqlite3.connect(session) as db:
        return db.execute("DELETE FROM work_results WHERE test_outcome = 'SURVIVED'").rowcount


def run_module(
    module: str, timeout_s: float, sample: float = 1.0, retest_survivors: bool = False
) -> None:
    """Mutate ``module`` in a copy of the tree of its own (modules can run in parallel)."""
    import hashlib

    session = _session(module)
    config = OUT / (session.stem + ".toml")
    tree = OUT / (session.stem + ".tree")
    stamp = OUT / (session.stem + ".sha256")
    source = ROOT / "src" / PACKAGE / module
    digest = hashlib.sha256(source.read_bytes()).hexdigest()
    if session.exists() and stamp.exists() and stamp.read_text() != digest:
        raise SystemExit(
            f"{module} changed since its session was made: the recorded mutant positions no "
            f"longer apply; delete {session} (and rerun) or restore the module"
        )
    copy_tree(tree)
    if session.exists() and retest_survivors:
        print(f"mutation: {module}: {_retest_survivors(session)} survivors to test again")
    command = f"{sys.executable} {tree / 'tools' / 'mutation.py'} --run-tests {module}"
    config.write_text(
        "[cosmic-ray]\n"
        f'module-path = "src/{PACKAGE}/{module}"\n'
        f"timeout = {timeout_s}\n"
        "excluded-modules = []\n"
        f"test-command = {json.dumps(command)}\n"
        "[cosmic-ray.distributor]\n"
        'name = "local"\n'
        "[cosmic-ray.filters.operators-filter]\n"
        f"exclude-operators = {json.dumps(EXCLUDED_OPERATORS)}\n"
    )
    env = _env(tree)
    bindir = Path(sys.executable).parent
    if not session.exists():
        stamp.write_text(digest)
        subprocess.run([bindir / "cosmic-ray", "init", config, session], cwd=tree, env=env,
                       check=True)  # fmt: skip
        subprocess.run([bindir / "cr-filter-pragma", session], cwd=tree, env=env, check=True)
        subprocess.run([bindir / "cr-filter-operators", session, config], cwd=tree, env=env,
                       check=True)  # fmt: skip
        if sample < 1.0:
            _sample(session, sample)
    print(f"mutation: {module}", flush=True)
    subprocess.run([bindir / "cosmic-ray", "exec", config, session], cwd=tree, env=env,
                   check=True)  # fmt: skip


def summarise() -> str:
    """Score per module and the surviving mutants, from the sessions on disk."""
    bindir = Path(sys.executable).parent
    lines = [
        "| module | mutants | killed | survived | skipped | pending | score |",
        "|---|---|---|---|---|---|---|",
    ]
    survivors = []
    for module in MODULES:
        session = _session(module)
        if not session.exists():
            continue
        dump = subprocess.run([bindir / "cosmic-ray", "dump", session], capture_output=True,
                              text=True, check=True).stdout  # fmt: skip
        counts = {"killed": 0, "survived": 0, "skipped": 0, "pending": 0}
        for line in filter(None, dump.splitlines()):
            item, result = json.loads(line)
            if result is None:
                counts["pending"] += 1
            elif result["worker_outcome"] == "skipped":
                counts["skipped"] += 1
            elif result["test_outcome"] == "survived":
                counts["survived"] += 1
                m = item["mutations"][0]
                survivors.append(
                    f"### {module}:{m['start_pos'][0]} {m['operator_name']} "
                    f"(occurrence {m['occurrence']})\n\n```diff\n{result.get('diff', '')}\n```\n"
                )
            else:
                counts["killed"] += 1
        total = sum(counts.values())
        tested = counts["killed"] + counts["survived"]
        score = f"{100 * counts['killed'] / tested:.1f} %" if tested else "-"
        lines.append(
            f"| {module} | {total} | {counts['killed']} | {counts['survived']} | "
            f"{counts['skipped']} | {counts['pending']} | {score} |"
        )
    text = "# Mutation testing summary\n\n" + "\n".join(lines) + "\n\n## Survivors\n\n"
    text += "\n".join(survivors) if survivors else "none\n"
    OUT.mkdir(parents=True, exist_ok=True)
    (OUT / "summary.md").write_text(text)
    return text


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("modules", nargs="*", help=f"modules under src/{PACKAGE}/")
    parser.add_argument("--run-tests", metavar="MODULE", help="per-mutant test command")
    parser.add_argument("--report", action="store_true", help="summarise the sessions only")
    parser.add_argument("--timeout", type=float, default=600.0, help="seconds per mutant")
    parser.add_argument(
        "--retest-survivors", action="store_true", help="test surviving mutants again"
    )
    parser.add_argument(
        "--sample", type=float, default=1.0, help="fraction of mutants to run (new sessions)"
    )
    args = parser.parse_args()
    if args.run_tests:
        return run_tests(args.run_tests)
    if not args.report:
        modules = args.modules or list(MODULES)
        unknown = [m for m in modules if m not in MODULES]
        if unknown:
            parser.error(f"unknown module(s) {unknown}; choose from {', '.join(MODULES)}")
        OUT.mkdir(parents=True, exist_ok=True)
        for module in modules:
            run_module(module, args.timeout, args.sample, args.retest_survivors)
    print(summarise())
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
