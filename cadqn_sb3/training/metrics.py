"""TensorBoard scalars of the paper's convergence study, over the last 100 episodes."""

from collections import deque

import numpy as np
from stable_baselines3.common.callbacks import BaseCallback

#: The scalars this callback writes (documented in docs/training.md, "TensorBoard").
TAGS = {
    "mean_return": "cadqn/mean_return_100",
    "success_rate": "cadqn/success_rate_100",
    "collision_rate": "cadqn/collision_rate_100",
    "episode_length": "cadqn/mean_episode_length_100",
}


class EpisodeMetricsCallback(BaseCallback):
    """Logs mean return (the paper's convergence curve), success rate, collision rate and
    mean episode length over the last ``window`` finished training episodes.

    Reads the ``episode`` entry that SB3's ``Monitor`` adds and the envs' ``is_success``
    and ``collision`` info keys. List it under ``callback:`` in the zoo YAML.
    """

    def __init__(self, window: int = 100, verbose: int = 0):
        super().__init__(verbose)
        self.window = window
        self.returns: deque[float] = deque(maxlen=window)
        self.lengths: deque[int] = deque(maxlen=window)
        self.successes: deque[bool] = deque(maxlen=window)
        self.collisions: deque[bool] = deque(maxlen=window)

    def _on_step(self) -> bool:
        for done, info in zip(self.locals["dones"], self.locals["infos"]):
            if not done or "episode" not in info:
                continue
            self.returns.append(float(info["episode"]["r"]))
            self.lengths.append(int(info["episode"]["l"]))
            self.successes.append(bool(info.get("is_success", False)))
            self.collisions.append(bool(info.get("collision", False)))
            self.logger.record(TAGS["mean_return"], float(np.mean(self.returns)))
            self.logger.record(TAGS["success_rate"], float(np.mean(self.successes)))
            self.logger.record(TAGS["collision_rate"], float(np.mean(self.collisions)))
            self.logger.record(TAGS["episode_length"], float(np.mean(self.lengths)))
        return True
