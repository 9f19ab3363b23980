"""Mutation testing of hydroact's core on demand (not part of CI).

Run (needs the optional dependency: ``pip install -e ".[mutation]"``)::

    python tools/mutation.py named                  # issue 13's named mutations: which tests kill them
    python tools/mutation.py named --jit --tests tests/test_closed_forms.py   # the same, compiled, other tests
    python tools/mutation.py cosmic --sample 60     # cosmic-ray over the core modules, 60 sampled mutants
    python tools/mutation.py cosmic --tests-from REV --sample 60   # the same mutants against older tests
    python tools/mutation.py score SESSION.sqlite   # score of a (kept, possibly interrupted) run
    python tools/mutation.py compare BEFORE.sqlite AFTER.sqlite   # paired scores of two runs on one source
    python tools/mutation.py recheck AFTER.sqlite --jit --tests tests/test_x.py ...   # survivors, other tests

Everything runs in a throw-away copy of the working tree (the source is mutated in
place there, never here). The compiled core is run with ``NUMBA_DISABLE_JIT=1``: with
the JIT every mutant of a compiled module means deleting the numba cache and
recompiling every caller (2-3 minutes per mutant on a shared 2-core machine), while the
fast test subset below runs in about 40 s in plain Python (a killed mutant stops at its
first failure, 5-10 s). The subset is the part of the suite that checks the model
without integrating it for long: component physics, metrics and the settled verdict on
synthetic signals, the right-hand side and the steady state against the independent
reference implementation, command interpolation and the cheap output path, the
integrator's bounds, and the small control-law closed form. See docs/testing.md for the
last measured scores. ``--sample N`` keeps a seeded random sample of the
mutants: the first N of a seeded permutation of the mutants ordered by what they
mutate, so the same source and seed give the same mutants (scores of different tests on
them are paired) and a larger N extends a smaller one. ``named --jit`` runs the named
mutations through the compiled model on the test files given with ``--tests``, e.g. the
long integrations the subset leaves out (the numba cache is dropped around each mutant of
a compiled module; mutants of plain-Python modules reuse it). ``recheck`` runs every
survivor of a kept session the same way.
"""

from __future__ import annotations

import argparse
import functools
import math
import os
import random
import shutil
import subprocess
import sys
import tempfile
import textwrap
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
MODULES = ["src/hydroact/physics.py", "src/hydroact/model/rhs.py", "src/hydroact/model/assembly.py",
           "src/hydroact/model/control_laws.py", "src/hydroact/metrics.py"]
SUBSET = [
    "tests/test_physics.py",
    "tests/test_metrics.py",
    "tests/test_independent_reference.py",
    "tests/test_closed_forms.py",
    "tests/test_commands.py",
    "tests/test_settling.py",
    "tests/test_model_gaps.py",
]
# what the subset leaves out: long integrations (minutes in plain Python), the design studies of test_settling
DESELECT = ("not square_wave and not metrics_agree and not trajectories_agree and not unimportable "
            "and not (test_closed_forms and not flow_matched_gain) "
            "and not (test_settling and (unsettled or time_limits or damping_ratio))")

#: issue 13's four mutations and two found by sampling, each (name, file, text, replacement)
NAMED = [
    ("pack swaps the side-1 and side-2 supply pressures", "src/hydroact/model/assembly.py",
     "p[L.K_PS1], p[L.K_PS2] = s.supply_pressure_1, s.supply_pressure_2",
     "p[L.K_PS1], p[L.K_PS2] = s.supply_pressure_2, s.supply_pressure_1"),
    ("the supply-1 edge's drop uses the side-2 supply pressure", "src/hydroact/model/rhs.py",
     "dp_s1 = p[K_PS1] - p1", "dp_s1 = p[K_PS2] - p1"),
    ("the disturbance window is half the pulse", "src/hydroact/metrics.py",
     "sel &= t <= exp.start_time + exp.pulse_duration",
     "sel &= t <= exp.start_time + 0.5 * exp.pulse_duration"),
    ("the step is measured from 0, not from the initial position", "src/hydroact/metrics.py",
     "x0 = x[:, :1]\n", "x0 = np.zeros_like(x[:, :1])\n"),
    # two gaps a cosmic-ray sample found (survivors 5 and 6 of the first run)
    ("linear command interpolation adds the neighbouring samples", "src/hydroact/model/rhs.py",
     "w * (tab[1, hi] - tab[1, lo])", "w * (tab[1, hi] + tab[1, lo])"),
    ("the light outputs write force_command into the force_actuator column", "src/hydroact/model/rhs.py",
     "out[i, 1] = f_d", "out[i, 2] = f_d"),
]


def make_copy(tests_from: str | None) -> Path:
    """The tracked files of the working tree in a temporary folder (tests/ and bench/ from ``tests_from``)."""
    dest = Path(tempfile.mkdtemp(prefix="hydroact-mutation-"))
    files = subprocess.run(["git", "ls-files", "-co", "--exclude-standard"], cwd=ROOT, check=True,
                           capture_output=True, text=True).stdout.split()
    for f in files:
        src = ROOT / f
        if src.is_file():
            (dest / f).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, dest / f)
    if tests_from:
        for sub in ("tests", "bench"):
            shutil.rmtree(dest / sub)
            tar = subprocess.run(["git", "archive", tests_from, sub], cwd=ROOT, check=True, capture_output=True).stdout
            subprocess.run(["tar", "-x", "-C", str(dest)], input=tar, check=True)
        # older tests without the shared hypothesis profiles get them: derandomised and no deadline
        # (plain Python is slow), so their verdicts are reproducible; this adds no check
        if not (dest / "tests" / "conftest.py").exists() and (ROOT / "tests" / "conftest.py").exists():
            shutil.copy2(ROOT / "tests" / "conftest.py", dest / "tests" / "conftest.py")
    return dest


def env_for(copy: Path, jit: bool = False) -> dict[str, str]:
    env = dict(os.environ, PYTHONPATH=str(copy / "src"), HYPOTHESIS_PROFILE="ci")
    if not jit:
        env["NUMBA_DISABLE_JIT"] = "1"
    return env


def test_command(copy: Path, stop_first: bool, tests: list[str] | None = None) -> list[str]:
    """pytest on the subset (minus its long integrations), or on the given test files as they are."""
    select = ["-k", DESELECT, *(t for t in SUBSET if (copy / t).is_file())] if tests is None else tests
    return [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "-rf", *(["-x"] if stop_first else []),
            *select]


def run_subset(copy: Path, stop_first: bool = False, tests: list[str] | None = None, jit: bool = False,
               mutated: Path | None = None) -> tuple[int, list[str], float]:
    """Run the tests in the copy: exit code, failing test ids, wall time [s]."""
    if jit and mutated is not None and "numba" in mutated.read_text(encoding="utf-8"):
        # numba keys its cache on each function's own file: callers of a mutated compiled module would stay stale
        for f in [*copy.rglob("*.nbi"), *copy.rglob("*.nbc")]:
            f.unlink()
    t0 = time.perf_counter()
    out = subprocess.run(test_command(copy, stop_first, tests), cwd=copy, env=env_for(copy, jit), capture_output=True,
                         text=True, check=False)
    failed = [ln.split(" ", 1)[1].split(" - ")[0] for ln in out.stdout.splitlines() if ln.startswith("FAILED ")]
    return out.returncode, failed, time.perf_counter() - t0


def _run_mutant(copy: Path, path: Path, mutate: Callable[[], object], label: str, args: argparse.Namespace,
                stop_first: bool = True) -> None:
    """Mutate ``path`` (with ``mutate()``), run the tests, restore it, print the verdict and the failing tests."""
    text = path.read_text(encoding="utf-8")
    mutate()
    code, failed, wall = run_subset(copy, stop_first=stop_first, tests=args.tests, jit=args.jit, mutated=path)
    path.write_text(text, encoding="utf-8")
    if args.jit and "numba" in text:  # drop the mutant's compiled code: the next run recompiles the original
        for f in [*copy.rglob("*.nbi"), *copy.rglob("*.nbc")]:
            f.unlink()
    print(f"{'KILLED' if code != 0 else 'SURVIVED'}: {label} ({wall:.0f} s; {len(failed)} failing tests)", flush=True)
    for f in failed:
        print(f"    {f}")


def _done_with(copy: Path, keep: bool) -> None:
    if keep:
        print(f"kept: {copy}")
    else:
        shutil.rmtree(copy)


def named(args: argparse.Namespace) -> None:
    copy = make_copy(args.tests_from)
    code, failed, wall = run_subset(copy, tests=args.tests, jit=args.jit)
    print(f"unmutated: exit {code}, {wall:.0f} s" + (f", failing: {failed}" if failed else ""), flush=True)
    if code != 0:
        sys.exit("the unmutated tests must pass")
    missing = 0
    for name, file, old, new in NAMED:
        path = copy / file
        text = path.read_text(encoding="utf-8")
        if text.count(old) != 1:
            print(f"NOT APPLIED: {name}: the text to mutate is not in {file} exactly once (update NAMED)")
            missing += 1
            continue
        _run_mutant(copy, path, functools.partial(path.write_text, text.replace(old, new), encoding="utf-8"), name,
                    args, stop_first=False)
    _done_with(copy, args.keep)
    if missing:
        sys.exit(f"{missing} named mutation(s) could not be applied")


def recheck(args: argparse.Namespace) -> None:
    """Each survivor of a kept session against other tests (e.g. the long integrations, ``--jit``)."""
    from cosmic_ray.work_db import use_db
    from cosmic_ray.work_item import TestOutcome, WorkerOutcome

    with use_db(str(args.session)) as db:
        survivors = sorted((_mutation_key(w), w) for w, r in db.completed_work_items
                           if r.worker_outcome != WorkerOutcome.SKIPPED and r.test_outcome == TestOutcome.SURVIVED)
    copy = make_copy(None)
    code, failed, wall = run_subset(copy, tests=args.tests, jit=args.jit)
    print(f"unmutated: exit {code}, {wall:.0f} s" + (f", failing: {failed}" if failed else ""), flush=True)
    if code != 0:
        sys.exit("the unmutated tests must pass")
    done = Path(args.skip).read_text(encoding="utf-8") if args.skip else ""
    for _, item in survivors:
        (m,) = item.mutations
        label = f"{m.module_path}:{m.start_pos[0]} {m.operator_name} #{m.occurrence}"
        if f" {label} (" in done:  # rechecked by an earlier, interrupted or partial recheck
            continue
        cmd = [_exe("cosmic-ray"), "apply", str(m.module_path), m.operator_name, str(m.occurrence)]
        _run_mutant(copy, copy / m.module_path,
                    functools.partial(subprocess.run, cmd, cwd=copy, check=True, capture_output=True), label, args)
    _done_with(copy, args.keep)


def cosmic(args: argparse.Namespace) -> None:
    copy = make_copy(args.tests_from)
    code, failed, wall = run_subset(copy)
    print(f"unmutated subset: exit {code}, {wall:.0f} s")
    if code != 0:
        sys.exit(f"the unmutated subset must pass (failing: {failed})")
    cmd = " ".join(f"'{c}'" if " " in c else c for c in test_command(copy, stop_first=True))
    cmd = cmd.replace('"', '\\"')
    config = copy / "cosmic-ray.toml"
    config.write_text(textwrap.dedent(f"""
        [cosmic-ray]
        module-path = {[m for m in args.modules]!r}
        timeout = {max(60.0, 6 * wall):.0f}
        excluded-modules = []
        test-command = "{cmd}"

        [cosmic-ray.distributor]
        name = "local"
    """), encoding="utf-8")
    session = copy / "session.sqlite"
    env = env_for(copy)
    subprocess.run([_exe("cosmic-ray"), "init", str(config), str(session)], cwd=copy, env=env, check=True)
    if args.sample:
        keep_sample(session, args.sample, args.seed)
    t0 = time.perf_counter()
    subprocess.run([_exe("cosmic-ray"), "exec", str(config), str(session)], cwd=copy, env=env, check=True)
    print(f"cosmic-ray exec: {time.perf_counter() - t0:.0f} s")
    report = subprocess.run([_exe("cr-report"), "--show-pending", str(session)], cwd=copy, env=env, capture_output=True,
                            text=True, check=False).stdout
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(report, encoding="utf-8")
    print(summarise(session))
    print(f"full report (survivors with their diffs): {out}")
    if args.keep:
        print(f"kept: {copy} (session: {session})")
    else:
        shutil.rmtree(copy)


def _outcomes(session: Path) -> dict[tuple[tuple[Any, ...], ...], tuple[bool, str]]:
    """(killed, diff) of every mutant that ran to a verdict, by what it mutates."""
    from cosmic_ray.work_db import use_db
    from cosmic_ray.work_item import TestOutcome, WorkerOutcome

    with use_db(str(session)) as db:
        return {_mutation_key(w): (r.test_outcome == TestOutcome.KILLED, r.diff or "")
                for w, r in db.completed_work_items
                if r.worker_outcome != WorkerOutcome.SKIPPED
                and r.test_outcome in (TestOutcome.KILLED, TestOutcome.SURVIVED)}


def _score(killed: int, n: int) -> str:
    p = killed / max(n, 1)
    return f"{killed}/{n} = {100 * p:.1f} % +- {100 * math.sqrt(p * (1 - p) / max(n, 1)):.1f} %"


def compare(before: Path, after: Path) -> str:
    """Paired scores of two runs on the same source (e.g. older tests and the current ones).

    Only mutants with a verdict in both runs count (an interrupted run has run a random
    part of its sample). The standard error of the difference is the paired one,
    ``sqrt(b + c - (b - c)^2 / n) / n`` with ``b``, ``c`` the mutants only one run kills.
    """
    a, b = _outcomes(before), _outcomes(after)
    common = sorted(set(a) & set(b))
    n = len(common)
    ka = sum(a[k][0] for k in common)
    kb = sum(b[k][0] for k in common)
    only_b = [k for k in common if b[k][0] and not a[k][0]]
    only_a = [k for k in common if a[k][0] and not b[k][0]]
    d, s = len(only_b), len(only_a)
    se = math.sqrt(max(d + s - (d - s) ** 2 / max(n, 1), 0.0)) / max(n, 1)
    lines = [f"{n} mutants with a verdict in both runs ({len(a)} and {len(b)} in each)",
             f"before: {_score(ka, n)} (binomial standard error)", f"after:  {_score(kb, n)}",
             (f"difference: {100 * (kb - ka) / max(n, 1):+.1f} % +- {100 * se:.1f} % (paired); "
              f"killed only after: {d}, only before: {s}")]
    for title, keys in (("killed only by the after run", only_b), ("killed only by the before run", only_a),
                        ("survived the after run", [k for k in common if not b[k][0]])):
        lines.append(f"--- {title}: {len(keys)}")
        lines += [f"{k[0][0]}:{k[0][1][0]} {k[0][3]}\n{textwrap.indent(b[k][1].strip(), '    ')}" for k in keys]
    return "\n".join(lines)


def summarise(session: Path) -> str:
    """Mutation score over the mutants that ran (sampled-out ones are marked skipped)."""
    from cosmic_ray.work_db import use_db
    from cosmic_ray.work_item import TestOutcome, WorkerOutcome

    with use_db(str(session)) as db:
        results = [r for _, r in db.completed_work_items if r.worker_outcome != WorkerOutcome.SKIPPED]
        pending = db.num_work_items - db.num_results
    killed = sum(r.test_outcome == TestOutcome.KILLED for r in results)
    timeouts = sum(r.test_outcome == TestOutcome.KILLED and r.output == "timeout" for r in results)
    survived = sum(r.test_outcome == TestOutcome.SURVIVED for r in results)
    other = len(results) - killed - survived
    n = killed + survived
    score = killed / max(n, 1)
    se = math.sqrt(score * (1.0 - score) / max(n, 1))  # binomial; the sample is a small part of all mutants
    return (f"ran {len(results)} mutants ({pending} pending): {killed} killed ({timeouts} by the timeout), "
            f"{survived} survived, {other} "
            f"incompetent/abnormal; score {100 * score:.1f} % +- {100 * se:.1f} % (binomial standard error)")


def _exe(name: str) -> str:
    """A console script of the running interpreter's environment (its venv need not be on PATH)."""
    here = Path(sys.executable).with_name(name)
    return str(here) if here.exists() else name


def _mutation_key(item: Any) -> tuple[tuple[Any, ...], ...]:
    """What a work item mutates (file, position, operator, occurrence): stable across sessions."""
    return tuple((str(m.module_path), tuple(m.start_pos), tuple(m.end_pos), m.operator_name, m.occurrence)
                 for m in item.mutations)


def keep_sample(session: Path, n: int, seed: int) -> None:
    """Mark all but a seeded random sample of ``n`` mutants as skipped.

    The sample is the first ``n`` of a seeded permutation of the mutants ordered by what
    they mutate (cosmic-ray's job ids are random), so the same source and seed give the
    same mutants, and a larger ``n`` extends a smaller one.
    """
    from cosmic_ray.work_db import use_db
    from cosmic_ray.work_item import WorkerOutcome, WorkResult

    with use_db(str(session)) as db:
        items = sorted(db.work_items, key=_mutation_key)
        order = list(range(len(items)))
        random.Random(seed).shuffle(order)
        keep = set(order[:n])
        print(f"{len(items)} mutants; sampled {len(keep)} (seed {seed})")
        db.set_multiple_results([w.job_id for i, w in enumerate(items) if i not in keep],
                                WorkResult(worker_outcome=WorkerOutcome.SKIPPED))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="what", required=True)
    sub.add_parser("score").add_argument("session", help="session.sqlite of a run kept with --keep")
    p = sub.add_parser("compare")
    p.add_argument("before", help="session.sqlite of the first run (e.g. --tests-from an older revision)")
    p.add_argument("after", help="session.sqlite of the second run, same source")
    for name in ("named", "cosmic"):
        p = sub.add_parser(name)
        p.add_argument("--tests-from", help="git revision whose tests/ and bench/ to use (e.g. to score older tests)")
        p.add_argument("--keep", action="store_true", help="keep the temporary copy")
    p = sub.add_parser("recheck")
    p.add_argument("session", help="session.sqlite of a run kept with --keep (same source as this tree)")
    p.add_argument("--keep", action="store_true", help="keep the temporary copy")
    p.add_argument("--skip", help="output of an earlier recheck: the survivors it reports are not run again")
    for name in ("named", "recheck"):
        p = sub.choices[name]
        p.add_argument("--tests", nargs="+", help="test files (or node ids) to run instead of the subset")
        p.add_argument("--jit", action="store_true", help="compile the model (numba cache dropped around mutants of compiled modules)")
    p = sub.choices["cosmic"]
    p.add_argument("--modules", nargs="+", default=MODULES)
    p.add_argument("--sample", type=int, default=0, help="run only this many randomly chosen mutants (0 = all)")
    p.add_argument("--seed", type=int, default=13)
    p.add_argument("--out", default="out/mutation/report.txt")
    args = ap.parse_args()
    if args.what == "score":
        print(summarise(Path(args.session)))
    elif args.what == "compare":
        print(compare(Path(args.before), Path(args.after)))
    else:
        {"named": named, "recheck": recheck, "cosmic": cosmic}[args.what](args)


if __name__ == "__main__":
    main()
