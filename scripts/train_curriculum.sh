#!/usr/bin/env bash
# Trains every shipped CA-DQN policy with plain rl-zoo commands, then packages them into
# cadqn_sb3/pretrained/ (checkpoint, config, training curve, evaluation report, export).
#
# The conflict policies follow the paper's curriculum: 2 robots, then 3 continuing from
# the best 2-robot model (-i), then a mixed stage that draws 2, 3 or 4 robots per episode
# continuing from the best 3-robot model, so one policy serves every count (a last stage
# of 4 robots only forgets 2 and 3). Hyperparameters: zoo_configs/dqn.yml.
#
#   LOGS=logs/curriculum SEED=0 bash scripts/train_curriculum.sh
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PY:-.venv/bin/python}
LOGS=${LOGS:-logs/curriculum}
SEED=${SEED:-0}
CONFLICT=CADQN-Conflict-v0
FREE=CADQN-ConflictFree-v0

zoo() {  # zoo STAGE_NAME [rl-zoo args...]: one rl-zoo run in a fresh folder
  local name=$1; shift
  rm -rf "$LOGS/$name"
  "$PY" -m rl_zoo3.train --algo dqn --gym-packages cadqn_sb3 -conf zoo_configs/dqn.yml \
    --seed "$SEED" -f "$LOGS/$name" --tensorboard-log "$LOGS/tensorboard/$name" \
    --eval-freq 5000 --eval-episodes 300 --n-eval-envs 1 "$@"
}
best() { echo "$LOGS/$1/dqn/$2_1/best_model.zip"; }

zoo conflict_free --env "$FREE"
for mode in paper extended; do
  extra=()  # paper mode: Monte-Carlo returns (see zoo_configs/dqn.yml)
  if [ "$mode" = paper ]; then extra=(--hyperparams "replay_buffer_kwargs:dict(n_steps=20,gamma=0.9)"); fi
  zoo "${mode}_2" --env "$CONFLICT" -n 40000 --env-kwargs n_robots:2 "obs_mode:'$mode'" \
    "${extra[@]}"
  zoo "${mode}_3" --env "$CONFLICT" -n 40000 --env-kwargs n_robots:3 "obs_mode:'$mode'" \
    "${extra[@]}" -i "$(best "${mode}_2" "$CONFLICT")"
  zoo "${mode}_mixed" --env "$CONFLICT" -n 200000 --env-kwargs "n_robots:[2,3,4]" "obs_mode:'$mode'" \
    "${extra[@]}" -i "$(best "${mode}_3" "$CONFLICT")"
done

"$PY" -m cadqn_sb3.training.pretrained --logs "$LOGS" --out cadqn_sb3/pretrained --seed "$SEED"
