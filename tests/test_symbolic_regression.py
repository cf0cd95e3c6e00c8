"""bench/symbolic_regression.py: PonyGE2's regression fitness, computed without eval, gives PonyGE2's numbers.

PonyGE2 itself is not needed: its way of scoring (``eval`` of the phenotype beside numpy and its protected
operators, under ``np.seterr(all="raise")``) is written out below as the reference, and the benchmark checks
the real PonyGE2 against the same code when it runs.
"""

import importlib.util
import math
import pickle
import random
import re
import sys
from pathlib import Path

import numpy as np
import pytest

from abte_dsl.ge.grammar import parse_grammar, read_grammar
from abte_dsl.ge.mapping import Limits, sample

ROOT = Path(__file__).resolve().parent.parent
spec = importlib.util.spec_from_file_location("symbolic_regression", ROOT / "bench" / "symbolic_regression.py")
sr = sys.modules[spec.name] = importlib.util.module_from_spec(spec)  # as bench/ponyge.py imports it
spec.loader.exec_module(sr)

QUARTIC = read_grammar(ROOT / "tests" / "grammars" / "quartic.bnf")
X = "x[:, 0]"
TARGET = f"{X}*{X}*{X}*{X}+{X}*{X}*{X}+{X}*{X}+{X}"
# PonyGE2's grammars/supervised_learning/Vladislavleva4.bnf, as it is written there
VLADISLAVLEVA4 = parse_grammar("""<e>  ::=  <e>+<e>|
          <e>-<e>|
          <e>*<e>|
          pdiv(<e>,<e>)|
          psqrt(<e>)|
          np.sin(<e>)|
          np.tanh(<e>)|
          np.exp(<e>)|
          plog(<e>)|
          x[:, 0]|x[:, 1]|x[:, 2]|x[:, 3]|x[:, 4]|
          <c><c>.<c><c>
<c>  ::= 0 | 1 | 2 | 3 | 4 | 5 | 6 | 7 | 8 | 9
""")


@pytest.fixture(scope="module")
def fitness(tmp_path_factory):
    path = tmp_path_factory.mktemp("data") / "quartic.txt"
    path.write_text(sr.quartic())
    return sr.read_dataset(path)


def ponyge_score(fitness, phenotype: str) -> float:
    """PonyGE2's supervised_learning.evaluate with RMSE, as it does it: eval, NaN on a runtime error."""
    namespace = {"np": np, "x": fitness.x, "pdiv": sr.pdiv, "rlog": sr.rlog,  # its pdiv and rlog, as copied
                 "psqrt": lambda x: np.sqrt(np.abs(x)), "plog": lambda x: np.log(1.0 + np.abs(x))}  # as it writes them
    try:
        with np.errstate(all="raise"):
            yhat = eval(phenotype, namespace)  # the reference only: phenotypes sampled from the grammar
            return float(np.sqrt(np.mean(np.square(fitness.y - yhat))))
    except (FloatingPointError, ZeroDivisionError, OverflowError):
        return math.nan


def test_the_dataset_is_the_quartic_on_twenty_points_of_minus_one_to_one(fitness):
    assert fitness.x.shape == (20, 1) and fitness.x[0, 0] == -1 and fitness.x[-1, 0] == 1
    x = fitness.x[:, 0]
    assert np.array_equal(fitness.y, x ** 4 + x ** 3 + x ** 2 + x)


def test_the_target_scores_zero_to_rounding_and_x_its_distance(fitness):
    assert fitness(TARGET) < 1e-12
    assert fitness(X) == pytest.approx(math.sqrt(np.mean((fitness.x[:, 0] ** 4 + fitness.x[:, 0] ** 3
                                                         + fitness.x[:, 0] ** 2) ** 2)))


def test_sampled_phenotypes_score_exactly_as_ponyge_scores_them(fitness):
    phenotypes = sample(QUARTIC, 150, random.Random(6), Limits(max_derivation_depth=9))
    for phenotype in phenotypes:
        ours, theirs = fitness(phenotype), ponyge_score(fitness, phenotype)
        assert ours == theirs or (math.isinf(ours) and math.isnan(theirs)), phenotype
    assert len(set(phenotypes)) > 100 and any(math.isinf(fitness(p)) for p in phenotypes)  # errors among them


def test_five_variables_and_constants_score_exactly_as_ponyge_scores_them(tmp_path):
    """Vladislavleva4's form: five columns, 10 / (5 + sum (x_i - 3)^2), read from a tab-separated file."""
    x = np.random.default_rng(4).uniform(0.05, 6.05, (50, 5))
    rows = np.column_stack([x, 10 / (5 + np.sum((x - 3) ** 2, axis=1))])
    (tmp_path / "train.txt").write_text("x0\tx1\tx2\tx3\tx4\tresponse\n"
                                        + "".join("\t".join(map(repr, r)) + "\n" for r in rows.tolist()))
    data = sr.read_dataset(tmp_path / "train.txt")
    assert np.array_equal(data.x, x) and np.array_equal(data.y, rows[:, -1])
    phenotypes = sample(VLADISLAVLEVA4, 150, random.Random(4), Limits(max_derivation_depth=9))
    for phenotype in phenotypes:
        ours, theirs = data(phenotype), ponyge_score(data, phenotype)
        assert ours == theirs or (math.isinf(ours) and math.isnan(theirs)), phenotype
    assert all(f"x[:, {k}]" in " ".join(phenotypes) for k in range(5)) and any(re.search(r"\d\d\.\d\d", p) for p in phenotypes)


def test_protected_operators_and_floating_point_errors(fitness):
    x = fitness.x[:, 0]
    assert fitness(f"pdiv({X},{X}-{X})") == pytest.approx(math.sqrt(np.mean((fitness.y - 1) ** 2)))
    assert fitness(f"rlog({X}-{X})") == fitness(f"pdiv({X},{X}-{X})")          # log 0 is 1, as in Koza
    assert fitness(f"np.exp(np.exp(np.exp(np.exp(np.exp({X})))))") == math.inf  # overflow
    assert fitness(f"np.exp(-np.exp(np.exp(np.exp({X}))))") == math.inf         # underflow, PonyGE2 raises too
    assert fitness("pdiv(01.50,00.00)*x[:, 0]") == fitness(X)                    # constants: 1.5 / 0 is 1
    assert fitness(f"psqrt({X})+plog({X})-np.tanh({X})") == ponyge_score(fitness, f"psqrt({X})+plog({X})-np.tanh({X})")
    assert np.array_equal(sr.expression(f"-{X}*02.00")(fitness.x), -x * 2.0)


@pytest.mark.parametrize("text", [
    "__import__('os').system('true')", "x.__class__", "open('f')", "x[0]", "x[:, 0:1]", "np.save('f', x)",
    "np.sin.__self__", "(lambda: 1)()", "x[:, 0] / x[:, 0]", "x[:, 0] ** 2", "pdiv(x[:, 0], y=1)", "'a'", "x",
    "np.sin(x[:, 0]", "True",
])
def test_anything_the_grammars_do_not_write_is_refused_unrun(fitness, text):
    with pytest.raises(sr.NotAnExpression):
        fitness(text)


def test_the_fitness_pickles_for_parallel_evaluation(fitness):
    assert pickle.loads(pickle.dumps(fitness))(TARGET) == fitness(TARGET)
