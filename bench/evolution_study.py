"""Why the GE failed on the paper's grammar: the figures of ``docs/evolution.md``, reproducible.

On ``scenarios/disaster_rescue.xml`` (the auction's allocation does not depend on the GE seed):

1. rarity: of random trees of ``grammars/disaster_rescue.bnf`` within the depth limits, what share
   executes all of a robot's tasks, some, or none; for the sampler (ramp to the derivation bound, as
   ``abte grammar check`` samples), and for the initial population at ``max_init_depth`` 10 and 17;
2. landscape: the fitness of the hand-written trees on the way to a working tree for R2-3, whose five
   Communication tasks begin behind an obstacle;
3. diversity: distinct phenotypes per generation in R2-3's GE, seed 1, with ``duplicates`` keep and
   replace, and the best fitness beside them.

    python bench/evolution_study.py [--samples 3000] [--robots R1-1,R2-1,R2-3,R4-2]
"""

from __future__ import annotations

import argparse
import random
from collections import Counter
from dataclasses import replace
from pathlib import Path

from abte_dsl.cli.project import load_project
from abte_dsl.command.layer import auction_scenario
from abte_dsl.ge.evolution import EvolutionConfig, _Engine, evolve
from abte_dsl.ge.grammar import read_grammar
from abte_dsl.ge.mapping import Limits, sample
from abte_dsl.world.fitness import Fitness

ROOT = Path(__file__).resolve().parent.parent
GRAMMAR = read_grammar(ROOT / "grammars" / "disaster_rescue.bnf")
TODAY = {"max_init_depth": 10, "duplicates": "keep"}  # the engine before docs/evolution.md's fix

LANDSCAPE = {
    "do nothing": "<Sequence><GetTasks/></Sequence>",
    "move, execute": "<Sequence><GetTasks/><MoveToTask/><ExecuteCommunication/></Sequence>",
    "move, any execute": "<Sequence><Sequence><GetTasks/><MoveToTask/></Sequence><Fallback><ExecuteExcavation/>"
                         "<ExecuteCommunication/><ExecuteTransportation/><ExecuteSearch/></Fallback></Sequence>",
    "avoid, no execute": "<Sequence><Sequence><GetTasks/></Sequence><Fallback><MoveToTask/><AvoidObstacle/>"
                         "</Fallback></Sequence>",
    "working": "<Sequence><Sequence><GetTasks/></Sequence><Sequence><Fallback><MoveToTask/><AvoidObstacle/>"
               "</Fallback><Sequence><ExecuteCommunication/></Sequence></Sequence></Sequence>",
}


def rarity(scenario, plan, robots: list[str], samples: int) -> None:
    sources = {"sampler (depth <= 17)": sample(GRAMMAR, samples, random.Random(1), Limits())}
    for depth in (10, 17):
        config = EvolutionConfig(max_init_depth=depth)
        genomes = [m[0] for seed in range(samples // config.population)
                   for _, m in _Engine(GRAMMAR, None, config, random.Random(seed), None).ramped([])]
        sources[f"initial population, max_init_depth {depth}"] = genomes
    print("## 1. Rarity of working trees\n")
    print("| trees | robot | tasks | all done | some | none | mean nodes |")
    print("|---|---|---:|---:|---:|---:|---:|")
    for name, phenotypes in sources.items():
        nodes = sum(p.count("<") - p.count("</") for p in phenotypes) / len(phenotypes)
        for rid in robots:
            fitness = Fitness(scenario, rid, plan[rid])
            counts = Counter(bucket(fitness.evaluate_phenotype(p).finished, len(plan[rid])) for p in phenotypes)
            share = lambda k: f"{100 * counts[k] / len(phenotypes):.2f} %"
            print(f"| {name} | {rid} | {len(plan[rid])} | {share(2)} | {share(1)} | {share(0)} | {nodes:.1f} |")
    print()


def bucket(finished: int, tasks: int) -> int:
    """2: every task executed, 1: some, 0: none."""
    return 2 if finished == tasks else int(finished > 0)


def landscape(scenario, plan) -> None:
    fitness = Fitness(scenario, "R2-3", plan["R2-3"])
    print("## 2. The landscape around the do-nothing tree (R2-3)\n")
    print("| tree | fitness | executed | distance | nodes |")
    print("|---|---:|---:|---:|---:|")
    for name, tree in LANDSCAPE.items():
        r = fitness.evaluate_phenotype(tree)
        print(f"| {name} | {r.fitness:.1f} | {r.finished}/{len(plan['R2-3'])} | {r.distance:.0f} | {r.size} |")
    print()


def diversity(scenario, plan) -> None:
    print("## 3. Diversity: distinct phenotypes per generation, R2-3, seed 1\n")
    runs = {}
    for name, settings in (("today (keep, init depth 10)", TODAY), ("default (replace, init depth 17)", {})):
        config = replace(scenario.evolution, **settings)
        runs[name] = evolve(GRAMMAR, Fitness(scenario, "R2-3", plan["R2-3"]), config, rng=random.Random("1:R2-3"))
    marks = (0, 1, 2, 3, 5, 10, 20, 50, 100)
    print("| engine | " + " | ".join(f"gen {g}" for g in marks) + " | best tree |")
    print("|---|" + "---:|" * len(marks) + "---|")
    for name, run in runs.items():
        cells = [f"{run.history[g].unique} ({run.history[g].best:.0f})" for g in marks if g < len(run.history)]
        print(f"| {name} | " + " | ".join(cells) + f" | `{run.best.phenotype}` |")
    print("\n(distinct valid phenotypes of 100, best fitness in brackets)")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=3000)
    parser.add_argument("--robots", default="R1-1,R2-1,R2-3,R4-2")
    args = parser.parse_args()
    scenario, project = load_project(str(ROOT / "scenarios" / "disaster_rescue.xml"), None, ())
    plan = auction_scenario(scenario, project.command, project.palette).allocation.plan()
    rarity(scenario, plan, args.robots.split(","), args.samples)
    landscape(scenario, plan)
    diversity(scenario, plan)


if __name__ == "__main__":
    main()
