"""What a study is: named settings, a task run once per (setting, run), and how its
rows are summarised and drawn. The runner (:mod:`cadqn_sb3.studies.runner`) knows
nothing else about a study.

A *setting* is a dict of the study's axis values (e.g. ``{"n_robots": 6, "planner":
"coalition"}``); its label (``n_robots=6,planner=coalition``) keys it in the tables, so a
study resumed with other ``--robots`` finds its finished runs. A *run* index ``k`` fixes
the mission seed through :func:`run_seed`, the same for every setting of a study: the
settings are compared on the same worlds (common random numbers), e.g. CA-DQN and the
coalition baseline face identical target layouts run by run.
"""

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

import numpy as np


def setting_label(setting: dict[str, Any]) -> str:
    """The text key of a setting: ``axis=value`` pairs in axis order, comma-separated."""
    return ",".join(f"{k}={v}" for k, v in setting.items())


def run_seed(study_seed: int, run: int) -> int:
    """The seed of run ``run`` of a study seeded ``study_seed`` (a 32-bit integer drawn
    from ``numpy.random.SeedSequence((study_seed, run))``)."""
    return int(np.random.SeedSequence((study_seed, run)).generate_state(1)[0])


@dataclass(frozen=True)
class Task:
    """One run to do: the setting's position in the study, the setting, the run index and
    its seed."""

    index: int
    setting: dict[str, Any]
    run: int
    seed: int

    @property
    def label(self) -> str:
        return setting_label(self.setting)


class Study(Protocol):
    """A study of the paper.

    ``describe`` names everything a result depends on (resume checks it); ``run`` executes
    one task with the worker's ``resources`` (what ``load`` returned, loaded once per
    worker process) and returns the row's result columns; ``summarise``
    turns the table (text values) into one summary row per setting; ``plot`` draws it.
    """

    name: str
    title: str
    paper: str
    default_runs: int
    axes: tuple[str, ...]

    def settings(self) -> list[dict[str, Any]]: ...

    def describe(self, setting: dict[str, Any]) -> str:
        """Everything a task's result depends on besides its seed, as canonical text."""
        ...

    def run(self, setting: dict[str, Any], seed: int, resources: Any) -> dict[str, Any]: ...

    def summarise(self, settings: list[dict[str, Any]], rows: list[dict[str, str]]) -> list[dict[str, Any]]: ...

    def plot(self, summary: list[dict[str, Any]], path: Path) -> Path: ...


#: A picklable zero-argument callable that loads a worker's resources (the policies).
Loader = Callable[[], Any]
