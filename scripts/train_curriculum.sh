#!/usr/bin/env bash
# Trains every shipped CA-DQN policy with plain rl-zoo commands, then packages them into
# cadqn_sb3/pretrained/ (checkpoint, config, training curve, evaluation report, export).
#
# The conflict policies follow the paper's curriculum: 2 robots, then 3 continuing from
# the best 2-robot model (-i), then a mixed stage that draws 2, 3 or 4 robots per episode
# continuing from the best 3-robot model, so one policy serves every count (a last stage
# of 4 robots only forgets 2 and 3). Hyperparameters: zoo_configs/dqn.yml (8 envs each).
# A last stage, not rl-zoo, fine-tunes the mixed stage's best network by best-response
# policy search on the exact self-play return (python -m cadqn_sb3.training.fine_tune;
# docs/decisions.md, "Training routes for the conflict policy"), and that network ships;
# conflict_paper_dqn ships the paper mode's DQN stages alone, for comparison.
#
# The policies are independent chains (conflict_free; paper 2 -> 3 -> mixed -> fine-tune;
# extended likewise), run at the same time, each packaged as soon as it is trained;
# each chain's output goes to $LOGS/<chain>.log (its tail is shown if it fails). The
# training curves are copied to docs/figures/ too ($FIGURES).
#
#   LOGS=logs/curriculum SEED=0 bash scripts/train_curriculum.sh
#   ONLY="conflict_extended" SEED=1 LOGS=logs/seed1 OUT=logs/seed1/pretrained FIGURES=logs/seed1/figures bash scripts/train_curriculum.sh
set -euo pipefail
cd "$(dirname "$0")/.."
# One torch thread (also --num-threads 1 below, as the README's commands have it): the
# networks are tiny, and on a busy 2-core machine torch's intra-op threads make one
# gradient step 10-100x slower (measured). --log-interval 200: SB3's table every 200
# episodes, not every 4.
export OMP_NUM_THREADS=${OMP_NUM_THREADS:-1} MKL_NUM_THREADS=${MKL_NUM_THREADS:-1}
PY=${PY:-.venv/bin/python}
LOGS=${LOGS:-logs/curriculum}
SEED=${SEED:-0}
CONFLICT=CADQN-Conflict-v0
FREE=CADQN-ConflictFree-v0
ONLY=${ONLY:-conflict_free conflict_paper conflict_paper_dqn conflict_extended}
wants() { [[ " $ONLY " == *" $1 "* ]]; }
OUT=${OUT:-cadqn_sb3/pretrained}
FIGURES=${FIGURES:-docs/figures}

zoo() {  # zoo STAGE_NAME [rl-zoo args...]: one rl-zoo run in a fresh folder; $HP: extra --hyperparams
  local name=$1; shift
  rm -rf "$LOGS/$name"
  # shellcheck disable=SC2086  # HP is a space-separated list of key:value words
  "$PY" -m rl_zoo3.train --algo dqn --gym-packages cadqn_sb3 -conf zoo_configs/dqn.yml \
    --seed "$SEED" -f "$LOGS/$name" --tensorboard-log "$LOGS/tensorboard/$name" \
    --eval-freq 5000 --eval-episodes 1000 --n-eval-envs 20 --num-threads 1 --log-interval 200 \
    "$@" ${HP:+--hyperparams $HP}
}
best() { echo "$LOGS/$1/dqn/$2_1/best_model.zip"; }

package() {  # package POLICY...: cadqn_sb3/pretrained/POLICY from its runs
  "$PY" -m cadqn_sb3.training.pretrained --logs "$LOGS" --out "$OUT" --seed "$SEED" \
    --figures "$FIGURES" --only "$@"
}

free_chain() {
  HP="" zoo conflict_free --env "$FREE"
  package conflict_free
}

conflict_chain() {  # conflict_chain MODE: paper or extended (and the _dqn policy of it, if wanted)
  local mode=$1 returns="" continued
  # paper mode: Monte-Carlo returns (see zoo_configs/dqn.yml)
  if [ "$mode" = paper ]; then returns="replay_buffer_kwargs:dict(n_steps=20,gamma=0.9)"; fi
  # a continued stage keeps the trained policy's greedy quality: light exploration only
  continued="exploration_initial_eps:0.2 exploration_fraction:0.1"
  HP="$returns" zoo "${mode}_2" --env "$CONFLICT" -n 40000 --env-kwargs n_robots:2 "obs_mode:'$mode'"
  HP="$returns $continued" zoo "${mode}_3" --env "$CONFLICT" -n 40000 \
    --env-kwargs n_robots:3 "obs_mode:'$mode'" -i "$(best "${mode}_2" "$CONFLICT")"
  HP="$returns $continued" zoo "${mode}_mixed" --env "$CONFLICT" -n 200000 \
    --env-kwargs "n_robots:[2,3,4]" "obs_mode:'$mode'" -i "$(best "${mode}_3" "$CONFLICT")"
  rm -rf "$LOGS/${mode}_fine_tune"
  "$PY" -m cadqn_sb3.training.fine_tune "$(best "${mode}_mixed" "$CONFLICT")" -f "$LOGS/${mode}_fine_tune" --seed "$SEED"
  local policies=()
  for p in "conflict_$mode" "conflict_${mode}_dqn"; do wants "$p" && policies+=("$p"); done
  package "${policies[@]}"
}

for policy in $ONLY; do
  case $policy in
    conflict_free | conflict_paper | conflict_paper_dqn | conflict_extended) ;;
    *) echo "ONLY: unknown policy $policy (valid: conflict_free conflict_paper conflict_paper_dqn conflict_extended)" >&2; exit 2 ;;
  esac
done
mkdir -p "$LOGS"
declare -A jobs=()
if wants conflict_free; then free_chain >"$LOGS/free.log" 2>&1 & jobs[free]=$!; fi
if wants conflict_paper || wants conflict_paper_dqn; then conflict_chain paper >"$LOGS/paper.log" 2>&1 & jobs[paper]=$!; fi
if wants conflict_extended; then conflict_chain extended >"$LOGS/extended.log" 2>&1 & jobs[extended]=$!; fi
failed=0
for chain in "${!jobs[@]}"; do
  if wait "${jobs[$chain]}"; then
    sed -n '/^conflict.*:$/,$p' "$LOGS/$chain.log"  # the packaged policies' evaluation tables
  else
    echo "the $chain chain failed; the end of $LOGS/$chain.log:" >&2
    tail -n 30 "$LOGS/$chain.log" >&2
    failed=1
  fi
done
exit $failed
