"""Unreliable execution: an attempt at a task fails with a probability that falls with the robot's capability.

``<unreliable failure="0.3" reference="5" seed="7"/>``: an ``Execute<Type>`` attempt by a robot of
capability C for the task's type fails with probability ``min(1, failure × reference / C)`` (0.3 for
C = 5, 0.15 for C = 10), drawn with ``random.Random`` of the seed and the run's future. A failed attempt
spends the attempt's time and energy, and the task stays pending and current: the robot may try again
(``RetryUntilSuccessful`` in the grammar, or its next tick) or leave it.
"""

from __future__ import annotations

import random
from dataclasses import dataclass
from importlib import resources

from ..plugins import Element


@dataclass(frozen=True)
class Unreliable:
    failure: float
    reference: float
    seed: int


def read_unreliable(elem, reader) -> Unreliable:
    return Unreliable(reader.number(elem, "failure", rule="fraction"), reader.number(elem, "reference", 5.0, rule="positive"),
                      reader.number(elem, "seed", 0, kind=int))


class Trials:
    """The draws of the run's future; :meth:`fails` is the world's question before an execution completes."""

    def __init__(self, records, world):
        self.rule, self.world = records[0], world
        self.reset()

    def reset(self) -> None:
        self.rng = random.Random(f"{self.rule.seed}:{self.world.future}")
        self.draws = 0

    def mark(self):
        return self.draws

    def fails(self, robot, t: int) -> bool:
        capability = robot.robot.type.capability(self.world.task_type[t])
        self.draws += 1
        return self.rng.random() < min(1.0, self.rule.failure * self.rule.reference / capability)


UNRELIABLE = Element("unreliable", read_unreliable, resources.files(__package__).joinpath("unreliable.xsd").read_text(),
                     state=Trials, description="Executions that fail, the less often the more capable the robot.")
