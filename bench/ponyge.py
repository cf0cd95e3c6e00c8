"""PonyGE2 beside our engine on string match and symbolic regression: the same grammar, budget, settings, fitness.

Both engines: population 100, 100 generations, tournament of 2, variable one-point crossover 0.75,
int-flip per codon 0.01, one elite, codons below 100,000, derivation depth bound 17 (PonyGE2 counts the
terminal leaves as a level, ours does not: our bound is 16), phenotype cache, no bound on the genome's
length (PonyGE2's parameter files set 500; ours has none, so it is lifted). PonyGE2 starts from PI grow at
depth 10 (our 9), as its parameter files for both problems do. Ours runs three ways: ``as PonyGE2`` (PI
grow to that depth, repeated phenotypes kept: PonyGE2's algorithm but for the details of how parents are
drawn and over-deep children handled, which docs/evolution.md section 7 lists), with its defaults (ramped
half-and-half to the derivation bound, repeated phenotypes replaced), and with its defaults but the ramp to
PonyGE2's depth 10; four more rows on request: the defaults with every repeat (``neighbours``) or every
second one (``neighbours-half``) replaced by a neighbour first (``EvolutionConfig.neighbours``), with
subtree crossover (``subtree``), and with both (``subtree-neighbours``). The problems (``--problem``):

- ``string_match``: PonyGE2's ``string_match`` fitness, written out the same here, on
  ``tests/grammars/string_match.bnf`` (lower-case letters); the target is ``--target``. Solved at 0.
- ``symbolic_regression``: Koza's quartic x^4 + x^3 + x^2 + x on 20 evenly spaced points of [-1, 1],
  from ``tests/grammars/quartic.bnf`` (Koza's function set in PonyGE2's dialect, its protected ``pdiv``
  and ``rlog``). The fitness is PonyGE2's ``supervised_learning.regression`` with RMSE on those points,
  which ``bench/symbolic_regression.py`` computes without ``eval``. Solved when the RMSE is below 0.01.
  ``--dataset Vladislavleva4`` runs PonyGE2's default regression problem instead, from the checkout's own
  grammar (``grammars/supervised_learning/Vladislavleva4.bnf``) and training set (1,024 points of five
  variables), with the same budget, RMSE and criterion (its ``regression.txt`` sets 500 × 50 and MSE); no
  run of either side meets the criterion there, so the final best is the figure to compare.
  ``--dataset Keijzer6`` likewise (the harmonic sum of 1..x on x = 1..50; its grammar weights the
  variable and the constants by writing each alternative four times, which both readers count).

A run's evaluations to solve are the distinct phenotypes it evaluated until its best first met the
criterion (PonyGE2's ``unique_inds``, our ``evaluations``), and its evaluations all told the distinct
phenotypes of the whole run. CPU s is the processor time of the run: of our ``evolve`` call, and of
PonyGE2's whole process (its start and imports included). Before the table is printed the script checks
that every run had 100 generations of 100, that the two fitness implementations give the same score to
every phenotype of our runs' final populations and PonyGE2's best ones, and that PonyGE2's mapper and ours
map our final genomes to the same phenotypes.

PonyGE2 is not on the package index: give a checkout of its repository (PonyGE/PonyGE2 on GitHub) and a
Python that has its requirements, kept apart from the project's environment (PonyGE2 still writes
``np.NaN``, so ``numpy<2``). From the project's folder, with both made beside it:

    git clone https://github.com/PonyGE/PonyGE2 ../PonyGE2
    python3 -m venv ../ponyge-venv
    ../ponyge-venv/bin/pip install 'numpy<2' scipy scikit-learn pandas matplotlib
    python bench/ponyge.py --ponyge ../PonyGE2 --python ../ponyge-venv/bin/python \\
        [--problem string_match|symbolic_regression [--dataset quartic|Vladislavleva4|Keijzer6]] [--seeds 1-10]
        [--engines ponyge,as-ponyge,ramp-10,defaults[,neighbours,neighbours-half,subtree,subtree-neighbours]]

Each run's figures go to stderr as it ends; the table and the checks' summary to stdout.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import os
import random
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from abte_dsl.errors import AbteError  # noqa: E402
from abte_dsl.ge.evolution import EvolutionConfig, evolve  # noqa: E402
from abte_dsl.ge.grammar import read_grammar  # noqa: E402
from abte_dsl.ge.mapping import map_genome  # noqa: E402
from symbolic_regression import quartic, read_dataset  # noqa: E402  (bench/symbolic_regression.py)

ROOT = Path(__file__).resolve().parent.parent
GRAMMARS = ROOT / "tests" / "grammars"
PONYGE_DATASETS = ("Vladislavleva4", "Keijzer6")  # PonyGE2's own regression problems: its grammar and data
# PonyGE2 counts a derivation's terminal leaves as one more level than ours: its depth 17 is our 16.
BUDGET = EvolutionConfig(population=100, generations=100, elite=1, tournament_size=2, max_derivation_depth=16)
AS_PONYGE = replace(BUDGET, init="pi_grow", max_init_depth=9, duplicates="keep")
RAMP_10 = replace(BUDGET, max_init_depth=9)
NEIGHBOURS = replace(BUDGET, neighbours=1)
NEIGHBOURS_HALF = replace(BUDGET, neighbours=0.5)
SUBTREE = replace(BUDGET, crossover="subtree")
SUBTREE_NEIGHBOURS = replace(SUBTREE, neighbours=1)
SETTINGS = ["--population_size", "100", "--generations", "100", "--max_init_tree_depth", "10",
            "--max_tree_depth", "17", "--elite_size", "1", "--tournament_size", "2",
            "--crossover_probability", "0.75", "--mutation_probability", "0.01", "--codon_size", "100000",
            "--max_genome_length", str(2 ** 62)]
CHECKED = 300  # genomes of each of our final populations whose mapping is compared

# Scores the phenotypes and maps the genomes of a job file with PonyGE2's own fitness and mapper.
SCORER = """
import json, sys
from algorithm.parameters import params, set_params
job, out = sys.argv[1:3]
set_params(sys.argv[3:], create_files=False)
from representation.individual import Individual
class Phenotype:
    def __init__(self, text):
        self.phenotype, self.runtime_error = text, False
def mapped(genome):
    ind = Individual(genome, None)
    return None if ind.invalid or ind.depth > params["MAX_TREE_DEPTH"] else ind.phenotype
job = json.load(open(job))
score = params["FITNESS_FUNCTION"]
json.dump({"fitness": [float(score(Phenotype(p))) for p in job["phenotypes"]],
           "mapped": [mapped(g) for g in job["genomes"]]}, open(out, "w"))
"""


@dataclass(frozen=True)
class Problem:
    title: str
    grammar: Path
    fitness: Callable[[str], float]
    solved: Callable[[float], bool]
    ponyge: tuple[str, ...]  # PonyGE2's arguments naming the problem


def string_match(target: str):
    """PonyGE2's ``fitness.string_match``, written out the same."""
    def fitness(guess: str) -> float:
        value = max(len(target), len(guess))
        for t, g in zip(target, guess):
            value -= 1 if t == g else 1 / (1 + abs(ord(t) - ord(g)))
        return value
    return fitness


def problem(name: str, target: str, dataset: str, folder: Path, checkout: Path) -> Problem:
    if name == "string_match":
        return Problem(f"string match '{target}'", GRAMMARS / "string_match.bnf", string_match(target),
                       lambda best: best == 0, ("--parameters", "string_match.txt", "--target", target))
    regression = ("--parameters", "regression.txt", "--fitness_function", "supervised_learning.regression",
                  "--error_metric", "rmse")
    if dataset in PONYGE_DATASETS:
        data = ("--dataset_train", f"{dataset}/Train.txt", "--dataset_test", f"{dataset}/Test.txt")
        return Problem(f"symbolic regression, PonyGE2's {dataset} (its grammar, training set)",
                       checkout / "grammars" / "supervised_learning" / f"{dataset}.bnf",
                       read_dataset(checkout / "datasets" / dataset / "Train.txt"), lambda best: best < 0.01,
                       regression + data)
    points = folder / "quartic.txt"
    points.write_text(quartic())
    return Problem("symbolic regression, Koza's quartic on 20 points of [-1, 1]", GRAMMARS / "quartic.bnf",
                   read_dataset(points), lambda best: best < 0.01,
                   regression + ("--dataset_train", str(points), "--dataset_test", str(points)))


def ours(problem: Problem, config: EvolutionConfig, seed: int) -> dict:
    clock = time.process_time()
    try:
        run = evolve(read_grammar(problem.grammar), problem.fitness, replace(config, seed=seed), rng=random.Random(seed))
    except AbteError as error:  # a run that stops is counted, never dropped
        return {"error": str(error), "solved": None, "seconds": time.process_time() - clock, "phenotypes": [],
                "genomes": []}
    seconds = time.process_time() - clock
    total, solved = 0, None
    for record in run.history:
        total += record.evaluations
        if solved is None and problem.solved(record.best):
            solved = total
    return {"solved": solved, "generations": len(run.history) - 1, "best": run.best.fitness, "seconds": seconds,
            "evaluations": total,
            "phenotypes": sorted({i.phenotype for i in run.population if i.phenotype is not None}),
            "genomes": [list(i.genome) for i in run.population[:CHECKED]]}


def ponyge_arguments(problem: Problem, grammar: Path) -> list[str]:
    grammar.write_text("".join(l for l in problem.grammar.read_text().splitlines(True) if not l.startswith("#")))
    return [*problem.ponyge, "--grammar_file", str(grammar), *SETTINGS]


def ponyge(problem: Problem, folder: Path, python: str, seed: int) -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        name = f"bench-{seed}-{Path(tmp).name}"
        clock = _children_cpu()
        subprocess.run([python, "ponyge.py", *ponyge_arguments(problem, Path(tmp) / "grammar.bnf"),
                        "--random_seed", str(seed), "--experiment_name", name, "--silent"],
                       cwd=folder / "src", check=True, capture_output=True)
        seconds = _children_cpu() - clock
    results = folder / "results" / name
    (stats,) = results.glob("*/stats.tsv")
    rows = list(csv.DictReader(stats.open(), delimiter="\t"))
    best = (stats.parent / "best.txt").read_text().split("Phenotype:\n", 1)[1].split("\n", 1)[0]
    shutil.rmtree(results)
    solved = next((int(r["unique_inds"]) for r in rows if problem.solved(float(r["best_fitness"]))), None)
    return {"solved": solved, "generations": int(rows[-1]["gen"]), "best": float(rows[-1]["best_fitness"]),
            "seconds": seconds, "evaluations": int(rows[-1]["unique_inds"]), "phenotypes": [best], "genomes": [],
            "individuals": int(rows[-1]["total_inds"])}


def _children_cpu() -> float:
    """Processor seconds of the finished child processes so far."""
    times = os.times()
    return times.children_user + times.children_system


def check_budget(results: dict[str, list[dict]]) -> None:
    size = BUDGET.population * (BUDGET.generations + 1)
    for name, runs in results.items():
        runs = [r for r in runs if "error" not in r]
        if {r["generations"] for r in runs} - {BUDGET.generations} or {r.get("individuals", size) for r in runs} - {size}:
            raise SystemExit(f"{name} did not run {BUDGET.generations} generations of {BUDGET.population}")


def check_same_fitness(problem: Problem, folder: Path, python: str, results: dict[str, list[dict]]) -> str:
    """Score every collected phenotype and map our genomes with PonyGE2's code; refuse any difference."""
    phenotypes = sorted({p for runs in results.values() for r in runs for p in r["phenotypes"]})
    genomes = [g for runs in results.values() for r in runs for g in r["genomes"]]
    with tempfile.TemporaryDirectory() as tmp:
        job, out = Path(tmp) / "job.json", Path(tmp) / "out.json"
        job.write_text(json.dumps({"phenotypes": phenotypes, "genomes": genomes}))
        subprocess.run([python, "-c", SCORER, str(job), str(out), *ponyge_arguments(problem, Path(tmp) / "g.bnf")],
                       cwd=folder / "src", check=True, capture_output=True)
        theirs = json.loads(out.read_text())
    differ = [(p, f, t) for p, t in zip(phenotypes, theirs["fitness"])
              if not _same_score(f := problem.fitness(p), t)]
    grammar = read_grammar(problem.grammar)
    unmapped = sum(map_genome(grammar, tuple(g), BUDGET.limits) != t for g, t in zip(genomes, theirs["mapped"]))
    if differ or unmapped:
        raise SystemExit(f"the two sides differ: {len(differ)} scores {differ[:3]}, {unmapped} mappings")
    errors = sum(math.isnan(t) for t in theirs["fitness"])
    return (f"checked: {len(phenotypes)} phenotypes score the same on both sides ({errors} runtime errors, "
            f"inf here and NaN in PonyGE2), {len(genomes)} genomes map to the same phenotypes")


def _same_score(ours: float, theirs: float) -> bool:
    return (math.isinf(ours) and math.isnan(theirs)) or ours == theirs


def summary(name: str, runs: list[dict], seeds: range) -> str:
    solved = sorted(r["solved"] for r in runs if r["solved"] is not None)
    evaluations = f"{statistics.mean(solved):.0f} ({solved[0]}–{solved[-1]})" if solved else "-"
    best = sorted(r["best"] for r in runs if "error" not in r)
    spread = f"{statistics.median(best):.3g} ({best[0]:.3g}–{best[-1]:.3g})" if best else "-"
    stopped = [str(seed) for seed, r in zip(seeds, runs) if "error" in r]
    failed = f" (seeds {', '.join(stopped)} stopped with an error)" if stopped else ""
    told = [r["evaluations"] for r in runs if "error" not in r]
    told = f"{statistics.mean(told):.0f}" if told else "-"
    return (f"| {name} | {len(solved)}/{len(runs)}{failed} | {evaluations} | {spread} | {told} | "
            f"{statistics.mean(r['seconds'] for r in runs):.1f} |")


def logged(name: str, seed: int, run: dict) -> dict:
    """Each run's figures on stderr as it ends (a long sweep shows its progress)."""
    shown = {k: v for k, v in run.items() if k not in ("phenotypes", "genomes")}
    print(json.dumps({"engine": name, "seed": seed, **shown}), file=sys.stderr, flush=True)
    return run


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ponyge", type=Path, required=True, help="a PonyGE2 checkout")
    parser.add_argument("--python", default="python3", help="a Python with PonyGE2's requirements")
    parser.add_argument("--problem", choices=("string_match", "symbolic_regression"), default="string_match")
    parser.add_argument("--dataset", choices=("quartic", *PONYGE_DATASETS), default="quartic",
                        help="symbolic regression's problem")
    parser.add_argument("--seeds", default="1-10")
    parser.add_argument("--target", default="hello", help="string match's target")
    parser.add_argument("--engines", default="ponyge,as-ponyge,ramp-10,defaults",
                        help="a comma-separated subset of the rows (default: all)")
    args = parser.parse_args()
    # PonyGE2 runs from its own src folder, so the paths given relative to here are made absolute (abspath,
    # not resolve: a virtual environment's python is a symbolic link that must stay as it is)
    args.ponyge = Path(os.path.abspath(args.ponyge))
    args.python = os.path.abspath(args.python) if os.sep in args.python else args.python
    low, _, high = args.seeds.partition("-")
    seeds = range(int(low), int(high or low) + 1)
    with tempfile.TemporaryDirectory() as tmp:
        task = problem(args.problem, args.target, args.dataset, Path(tmp), args.ponyge)
        engines = {"ponyge": ("PonyGE2", lambda s: ponyge(task, args.ponyge, args.python, s)),
                   "as-ponyge": ("ours as PonyGE2 (PI grow to depth 10, repeats kept)", lambda s: ours(task, AS_PONYGE, s)),
                   "ramp-10": ("ours, defaults but the ramp to depth 10", lambda s: ours(task, RAMP_10, s)),
                   "defaults": ("ours, defaults", lambda s: ours(task, BUDGET, s)),
                   "neighbours": ("ours, defaults but repeats replaced by neighbours",
                                  lambda s: ours(task, NEIGHBOURS, s)),
                   "neighbours-half": ("ours, defaults but half the repeats replaced by neighbours",
                                       lambda s: ours(task, NEIGHBOURS_HALF, s)),
                   "subtree": ("ours, defaults but subtree crossover", lambda s: ours(task, SUBTREE, s)),
                   "subtree-neighbours": ("ours, defaults but subtree crossover and repeats replaced by neighbours",
                                          lambda s: ours(task, SUBTREE_NEIGHBOURS, s))}
        unknown = set(args.engines.split(",")) - engines.keys()
        if unknown:
            parser.error(f"unknown engine {', '.join(sorted(unknown))}: choose from {', '.join(engines)}")
        results = {name: [logged(name, s, run(s)) for s in seeds]
                   for key, (name, run) in engines.items() if key in args.engines.split(",")}
        check_budget(results)
        checked = check_same_fitness(task, args.ponyge, args.python, results)
    print(f"{task.title}, seeds {seeds[0]}-{seeds[-1]}, population 100, 100 generations\n{checked}\n")
    print("| engine | solved | evaluations to solve: mean of solved (range) | final best: median (range) "
          "| evaluations: mean | CPU s: mean |")
    print("|---|---:|---:|---:|---:|---:|")
    for name, runs in results.items():
        print(summary(name, runs, seeds))
    for name, runs in results.items():
        for seed, run in zip(seeds, runs):
            if "error" in run:
                print(f"{name}, seed {seed}: {run['error']}")


if __name__ == "__main__":
    main()
