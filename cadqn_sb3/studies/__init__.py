"""The paper's Monte Carlo studies: named specs, a resumable parallel
runner, CSV tables and figures. numpy, scipy, matplotlib and tqdm only, except the
conflict collision study, which scores policies with the training package's evaluator."""

from cadqn_sb3.studies.catalog import STUDIES
from cadqn_sb3.studies.runner import StudyOutput, run_study
from cadqn_sb3.studies.study import Study, Task, run_seed

__all__ = ["STUDIES", "Study", "StudyOutput", "Task", "run_seed", "run_study"]
