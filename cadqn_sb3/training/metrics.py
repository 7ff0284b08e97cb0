"""The TensorBoard scalar of the paper's convergence study that SB3 does not log itself.

SB3 already logs, over its last ``stats_window_size`` (100) episodes and at every log
dump, the mean return (``rollout/ep_rew_mean``, the paper's convergence curve), the mean
episode length (``rollout/ep_len_mean``) and the success rate (``rollout/success_rate``,
from the envs' ``is_success``): :data:`SB3_TAGS`. This callback adds the one it lacks,
the collision rate.
"""

from collections import deque

import numpy as np
from stable_baselines3.common.callbacks import BaseCallback

#: The scalars this callback writes (documented in docs/training.md, "TensorBoard").
TAGS = {"collision_rate": "cadqn/collision_rate_100"}
#: SB3's own scalars of the convergence study, beside them.
SB3_TAGS = {
    "mean_return": "rollout/ep_rew_mean",
    "episode_length": "rollout/ep_len_mean",
    "success_rate": "rollout/success_rate",
}


class EpisodeMetricsCallback(BaseCallback):
    """Logs the collision rate over the last ``window`` finished training episodes (the
    envs' ``collision`` info key at an episode's end). List it under ``callback:`` in the
    zoo YAML.
    """

    def __init__(self, window: int = 100, verbose: int = 0):
        super().__init__(verbose)
        self.window = window
        self.collisions: deque[bool] = deque(maxlen=window)

    def _on_step(self) -> bool:
        for done, info in zip(self.locals["dones"], self.locals["infos"], strict=False):
            if done and "episode" in info:
                self.collisions.append(bool(info.get("collision", False)))
                self.logger.record(TAGS["collision_rate"], float(np.mean(self.collisions)))
        return True
