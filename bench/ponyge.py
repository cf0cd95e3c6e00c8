"""PonyGE2 beside our engine on its string-match problem: the same grammar, budget, settings and fitness.

Both engines: population 100, 100 generations, tournament of 2, variable one-point crossover 0.75,
int-flip per codon 0.01, one elite, codons below 100,000, derivation depth bound 17, phenotype cache,
PonyGE2's ``string_match`` fitness (``tests/grammars/string_match.bnf``, lower-case letters; the target
is ``--target``). PonyGE2 starts from PI grow at depth 10, as its own string-match parameters do. Ours
runs twice: ``as PonyGE2`` (PI grow to depth 10, repeated phenotypes kept: the same algorithm) and with
its defaults (sensible initialisation to depth 17, repeated phenotypes replaced). A run solves the problem
when its best fitness reaches 0; its evaluations to solve are the distinct phenotypes it evaluated until
then (PonyGE2's ``unique_inds``, our ``evaluations``). Both sides are checked to have run the same number
of generations of the same population before their figures are printed.

PonyGE2 is not on the package index: give a checkout of its repository (PonyGE/PonyGE2 on GitHub) and a
Python that has its requirements, kept apart from the project's environment:

    git clone <PonyGE2 repository> /tmp/PonyGE2
    python3 -m venv /tmp/ponyge-venv && /tmp/ponyge-venv/bin/pip install numpy scipy pandas scikit-learn matplotlib
    python bench/ponyge.py --ponyge /tmp/PonyGE2 --python /tmp/ponyge-venv/bin/python [--seeds 1-10]
"""

from __future__ import annotations

import argparse
import csv
import random
import subprocess
import tempfile
from dataclasses import replace
from pathlib import Path

from abte_dsl.ge.evolution import EvolutionConfig, evolve
from abte_dsl.ge.grammar import read_grammar

ROOT = Path(__file__).resolve().parent.parent
GRAMMAR = ROOT / "tests" / "grammars" / "string_match.bnf"
BUDGET = EvolutionConfig(population=100, generations=100, elite=1, tournament_size=2)
AS_PONYGE = replace(BUDGET, init="pi_grow", max_init_depth=10, duplicates="keep")


def string_match(target: str):
    """PonyGE2's ``fitness.string_match``, written out the same."""
    def fitness(guess: str) -> float:
        value = max(len(target), len(guess))
        for t, g in zip(target, guess):
            value -= 1 if t == g else 1 / (1 + abs(ord(t) - ord(g)))
        return value
    return fitness


def ours(config: EvolutionConfig, target: str, seed: int) -> dict:
    run = evolve(read_grammar(GRAMMAR), string_match(target), replace(config, seed=seed), rng=random.Random(seed))
    total, solved = 0, None
    for record in run.history:
        total += record.evaluations
        if solved is None and record.best == 0:
            solved = total
    return {"solved": solved, "generations": len(run.history) - 1, "best": run.best.fitness}


def ponyge(folder: Path, python: str, target: str, seed: int) -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        grammar = Path(tmp) / "string_match.bnf"
        grammar.write_text("".join(l for l in GRAMMAR.read_text().splitlines(True) if not l.startswith("#")))
        name = f"bench-{seed}-{Path(tmp).name}"
        subprocess.run([python, "ponyge.py", "--parameters", "string_match.txt", "--grammar_file", str(grammar),
                        "--target", target, "--random_seed", str(seed), "--population_size", "100",
                        "--generations", "100", "--max_init_tree_depth", "10", "--max_tree_depth", "17",
                        "--elite_size", "1", "--tournament_size", "2", "--crossover_probability", "0.75",
                        "--mutation_probability", "0.01", "--codon_size", "100000", "--experiment_name", name,
                        "--silent"], cwd=folder / "src", check=True, capture_output=True)
    (stats,) = (folder / "results" / name).glob("*/stats.tsv")
    rows = list(csv.DictReader(stats.open(), delimiter="\t"))
    solved = next((int(r["unique_inds"]) for r in rows if float(r["best_fitness"]) == 0), None)
    return {"solved": solved, "generations": int(rows[-1]["gen"]), "best": float(rows[-1]["best_fitness"])}


def summary(name: str, runs: list[dict]) -> str:
    solved = [r["solved"] for r in runs if r["solved"] is not None]
    mean = f"{sum(solved) / len(solved):.0f}" if solved else "-"
    return f"| {name} | {len(solved)}/{len(runs)} | {mean} | {sum(r['best'] for r in runs) / len(runs):.3f} |"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ponyge", type=Path, required=True, help="a PonyGE2 checkout")
    parser.add_argument("--python", default="python3", help="a Python with PonyGE2's requirements")
    parser.add_argument("--seeds", default="1-10")
    parser.add_argument("--target", default="hello")
    args = parser.parse_args()
    low, _, high = args.seeds.partition("-")
    seeds = range(int(low), int(high or low) + 1)
    results = {"PonyGE2": [ponyge(args.ponyge, args.python, args.target, s) for s in seeds],
               "ours as PonyGE2": [ours(AS_PONYGE, args.target, s) for s in seeds],
               "ours, defaults": [ours(BUDGET, args.target, s) for s in seeds]}
    for name, runs in results.items():
        if {r["generations"] for r in runs} != {BUDGET.generations}:
            raise SystemExit(f"{name} did not run {BUDGET.generations} generations: {runs}")
    print(f"string match '{args.target}', seeds {seeds[0]}-{seeds[-1]}, population 100, 100 generations\n")
    print("| engine | solved | evaluations to solve (mean of solved) | mean final best |")
    print("|---|---:|---:|---:|")
    for name, runs in results.items():
        print(summary(name, runs))


if __name__ == "__main__":
    main()
