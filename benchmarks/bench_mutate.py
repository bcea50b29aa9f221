"""``make mutate``: mutation testing of the core modules with mutmut, and the results file it writes.

mutmut (configured in ``pyproject.toml``, ``[tool.mutmut]``) copies the package into
``mutants/``, plants every mutant of the core modules (identify, verify, sim, tune, codegen,
metrics) behind a trampoline, traces one run of the selected fast tests to learn which tests
call which function, and then runs, per mutant, only the tests that call the mutated function.
A mutant is *killed* when one of them fails, *survived* when all pass, *timeout* when they run
past mutmut's limit, *no tests* when no selected test calls the function.

``--modules`` (``make mutate MODULES=...``) restricts the run to some modules, folders or
functions of the package; the default is every core module.  The results
(``benchmarks/results/mutate.json`` and ``mutate.md`` through :func:`record.record`, the ``.md``
included in docs/mutation.md) state the date, the commit, the modules and tests, the counts
per module, the score ``killed / (killed + survived)`` (timeouts counted apart) and every
survivor with its diff.  The mutmut cache in ``mutants/`` is kept between runs (delete it to
start over).

Run: ``nice -n 10 .venv/bin/python benchmarks/bench_mutate.py [--modules fjr_symbolic/tune/robustness.py ...]``
"""

from __future__ import annotations

import argparse
import fnmatch
import json
import os
import re
import shutil
import subprocess
import sys
import time
import tomllib
from collections import Counter
from pathlib import Path

from record import record, table

REPO = Path(__file__).resolve().parent.parent
RUN_FILE = REPO / "mutants" / "bench_mutate_run.json"
"""What the last run asked for and how long it took (``--report-only`` writes the results again from it)."""
MUTMUT = Path(sys.executable).with_name("mutmut")
STATUSES = ("killed", "survived", "timeout", "no tests", "suspicious", "segfault", "skipped", "not checked")


RUN_MUTMUT = """
import sys
from mutmut.configuration import config
from mutmut.__main__ import cli
tests = {tests!r}
if tests is not None:
    config().pytest_add_cli_args_test_selection = tests
config().only_mutate = {only!r}
cli(["run", "--max-children", "1", *{globs!r}], standalone_mode=False)
"""
"""``mutmut run`` in a fresh interpreter, mutating only the files asked for and, when ``--tests`` is given,
with that test selection (mutmut forks its workers from that process, so they see the same)."""


def refresh_unselected(patterns: list[str]) -> None:
    """Copy the package's other files into ``mutants/`` as they are now.

    mutmut copies a file into ``mutants/`` once and refreshes only the files it mutates: a file
    mutated by an earlier run over other modules would keep that run's source (and trampolines).
    """
    for src in (REPO / "fjr_symbolic").rglob("*"):
        rel = src.relative_to(REPO).as_posix()
        dst = REPO / "mutants" / rel
        if (src.is_file() and "__pycache__" not in rel and dst.parent.is_dir()
                and not any(fnmatch.fnmatch(rel, p) for p in patterns)):
            shutil.copy2(src, dst)


def core_modules() -> list[str]:
    """The ``only_mutate`` globs of ``[tool.mutmut]`` as paths (``fjr_symbolic/tune/*`` -> ``fjr_symbolic/tune``)."""
    conf = tomllib.loads((REPO / "pyproject.toml").read_text())["tool"]["mutmut"]
    return [g.removesuffix("/*") for g in conf["only_mutate"]]


def mutant_glob(target: str) -> str:
    """mutmut's mutant-name pattern of a module, a folder or one function of a module.

    ``fjr_symbolic/tune/robustness.py`` -> ``fjr_symbolic.tune.robustness.*``;
    ``fjr_symbolic/tune`` -> ``fjr_symbolic.tune.*``; ``fjr_symbolic/verify/discrete.py::needed_cap`` ->
    ``fjr_symbolic.verify.discrete.x_needed_cap__mutmut_*``; ``...::Robustness.limit_fractions`` ->
    ``...xǁRobustnessǁlimit_fractions__mutmut_*``.
    """
    path, _, func = target.partition("::")
    p = Path(path)
    if p.is_absolute():
        p = p.relative_to(REPO)
    if p.suffix == ".py" and (REPO / p).is_file():
        p = p.with_suffix("")
    elif func or not (REPO / p).is_dir():
        raise SystemExit(f"mutate: {target}: neither a .py file (optionally ::function) nor a folder of the package")
    module = ".".join(p.parts)
    if not func:
        return module + ".*"
    cls, _, meth = func.rpartition(".")
    return f"{module}.x{'ǁ' + cls + 'ǁ' + meth if cls else '_' + meth}__mutmut_*"


def module_of(mutant: str) -> str:
    """``fjr_symbolic.tune.robustness.x__decay_ok__mutmut_3`` -> ``fjr_symbolic/tune/robustness.py``."""
    head = re.split(r"\.x(?:_|ǁ)", mutant, maxsplit=1)[0]
    return head.replace(".", "/") + ".py"


def mutmut(*args: str, check: bool = True) -> str:
    """Run mutmut at the repository root; its output."""
    env = dict(os.environ, PYTHONPATH=str(REPO))
    env.setdefault("FJR_CACHE_DIR", str(REPO / "mutants" / "fjr_cache"))
    res = subprocess.run([str(MUTMUT), *args], cwd=REPO, env=env, text=True, capture_output=True)
    if check and res.returncode != 0:
        sys.stdout.write(res.stdout)
        sys.stderr.write(res.stderr)
        raise SystemExit(f"mutate: mutmut {args[0]} exited {res.returncode}")
    return res.stdout


def results(globs: list[str]) -> dict[str, str]:
    """Status of every mutant whose name matches one of ``globs``."""
    out = {}
    for line in mutmut("results", "--all", "true").splitlines():
        name, sep, status = line.strip().rpartition(": ")
        if sep and any(fnmatch.fnmatch(name, g) for g in globs):
            out[name] = status
    return out


def commit() -> str:
    """Short HEAD, and whether the package or the tests differ from it."""
    rev = subprocess.run(["git", "rev-parse", "--short=12", "HEAD"], cwd=REPO, text=True, capture_output=True).stdout
    dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no", "fjr_symbolic", "tests"],
                           cwd=REPO, text=True, capture_output=True).stdout
    return rev.strip() + (" (with uncommitted changes)" if dirty.strip() else "")


def counts(status: dict[str, str]) -> dict[str, dict[str, int]]:
    """Per module (and ``all``): mutants per status."""
    by_module: dict[str, Counter[str]] = {}
    for name, st in status.items():
        by_module.setdefault(module_of(name), Counter())[st] += 1
    by_module["all"] = sum(by_module.values(), Counter())
    return {m: {st: c[st] for st in STATUSES if c[st]} for m, c in by_module.items()}


def score(c: dict[str, int]) -> float | None:
    """killed / (killed + survived) [-]; None without either."""
    tested = c.get("killed", 0) + c.get("survived", 0)
    return c.get("killed", 0) / tested if tested else None


def markdown(run: dict, per_module: dict[str, dict[str, int]], diffs: dict[str, str]) -> str:
    """The results page (under record's provenance line): the run, the counts per module, the survivors."""
    def row(label: str, c: dict[str, int]) -> list[object]:
        sc = score(c)
        return [label, sum(c.values()), c.get("killed", 0), c.get("survived", 0), c.get("timeout", 0),
                c.get("no tests", 0), sum(c.get(s, 0) for s in STATUSES[4:]),
                f"{100 * sc:.1f} %" if sc is not None else "-"]

    rows = [row(f"`{m}`", c) for m, c in sorted(per_module.items()) if m != "all"]
    rows.append(row("**all**", per_module["all"]))
    lines = [f"mutmut {run['mutmut']}, one worker, the mutated code at commit {run['commit']}; the run took "
             f"{run['seconds'] / 60:.1f} min.", "",
             "Asked for: " + ", ".join(f"`{m}`" for m in run["modules"]) + ".", "",
             "Tests selected (per mutant, mutmut runs those of them that call the mutated function): `"
             + " ".join(run["tests"]) + "`.", "",
             "Score = killed / (killed + survived); a timeout (the tests ran past mutmut's limit) is counted apart, "
             "as is a mutant no selected test calls (*no tests*).", "",
             table(["module", "mutants", "killed", "survived", "timeout", "no tests", "other", "score"], rows), ""]
    survivors = sorted(diffs)
    lines += [f"### Survivors ({len(survivors)})", ""]
    if not survivors:
        lines.append("None.")
    for name in survivors:
        lines += [f"`{name}`:", "", "```diff", diffs[name].strip(), "```", ""]
    return "\n".join(lines).rstrip() + "\n"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--modules", nargs="*", default=None,
                    help="package modules, folders or module.py::function (default: the core modules of "
                         "[tool.mutmut] only_mutate)")
    ap.add_argument("--tests", nargs="*", default=None,
                    help="pytest arguments selecting the tests (default: [tool.mutmut] "
                         "pytest_add_cli_args_test_selection)")
    ap.add_argument("--report-only", action="store_true",
                    help=f"write the results again from mutmut's cache and the last run's {RUN_FILE.name}")
    args = ap.parse_args()
    if args.report_only:
        run = json.loads(RUN_FILE.read_text())
    else:
        modules = [m for arg in (args.modules or core_modules()) for m in arg.split()]
        modules = [m.removeprefix(str(REPO) + "/") for m in modules]
        tests = args.tests
        if tests is None:
            tests = tomllib.loads((REPO / "pyproject.toml").read_text())["tool"]["mutmut"][
                "pytest_add_cli_args_test_selection"]
        run = {"modules": modules, "tests": tests, "commit": commit(), "mutmut": mutmut("--version").split()[-1]}
        globs = [mutant_glob(m) for m in modules]
        t = time.perf_counter()
        print(f"mutate: mutmut run over {', '.join(modules)} (one worker)", flush=True)
        files = sorted({m.partition("::")[0] if m.endswith(".py") or "::" in m else m + "/*" for m in modules})
        refresh_unselected(files)
        code = RUN_MUTMUT.format(globs=globs, tests=args.tests, only=files)
        rc = subprocess.run([sys.executable, "-c", code], cwd=REPO, check=False,
                            env=dict(os.environ, PYTHONPATH=str(REPO),
                                     FJR_CACHE_DIR=os.environ.get("FJR_CACHE_DIR", str(REPO / "mutants" / "fjr_cache")))
                            ).returncode
        if rc != 0:
            raise SystemExit(f"mutate: mutmut run exited {rc} (a selected test fails without mutants, or the "
                             "traced run failed: run the selection with pytest in mutants/); no results written")
        run["seconds"] = time.perf_counter() - t
        RUN_FILE.write_text(json.dumps(run, indent=2) + "\n")
    globs = [mutant_glob(m) for m in run["modules"]]
    status = results(globs)
    if not status:
        raise SystemExit("mutate: mutmut left no results for " + ", ".join(run["modules"]))
    diffs = {n: mutmut("show", n, check=False) for n, st in status.items() if st == "survived"}
    per_module = counts(status)
    out = record("mutate", {**run, "counts": per_module,
                            "score": {m: score(c) for m, c in per_module.items()},
                            "survivors": sorted(diffs)}, markdown(run, per_module, diffs))
    print(f"mutate: wrote {out} and {out.with_suffix('.md')}")


if __name__ == "__main__":
    main()
