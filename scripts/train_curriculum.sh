#!/usr/bin/env bash
# Trains every shipped CA-DQN policy with plain rl-zoo commands, then packages them into a
# run folder (checkpoint, config, training curve, evaluation report, export, model card);
# `make promote RUN=<run folder>` shows the evaluation diff and copies them into
# cadqn_sb3/pretrained/. Nothing under cadqn_sb3/ or docs/ is written here.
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
# extended likewise), each packaged as soon as it is trained; each chain's output goes to
# $LOGS/<chain>.log (its tail is shown if it fails). JOBS chains run at a time (default:
# all at once), in the order of ONLY. Every process gets one thread and a fixed hash seed,
# and each chain draws only from its own seeded generators, so the files a chain writes
# do not depend on the order or concurrency of the chains (docs/decisions.md,
# "Reproducible training").
#
#   RUN=runs/train-seed0 SEED=0 bash scripts/train_curriculum.sh
#   ONLY="conflict_extended conflict_free" JOBS=1 SEED=1 RUN=runs/seed1 bash scripts/train_curriculum.sh
set -euo pipefail
cd "$(dirname "$0")/.."
# One torch thread (also --num-threads 1 below, as the README's commands have it): the
# networks are tiny, and on a busy 2-core machine torch's intra-op threads make one
# gradient step 10-100x slower (measured). --log-interval 200: SB3's table every 200
# episodes, not every 4.
# PYTHONHASHSEED: the same set and dict orders in every process of every run.
export OMP_NUM_THREADS=1 MKL_NUM_THREADS=1 PYTHONHASHSEED=0
PY=${PY:-.venv/bin/python}
SEED=${SEED:-0}
RUN=${RUN:-runs/train-$(date -u +%Y%m%d-%H%M%S)}
LOGS=${LOGS:-$RUN/logs}
CONFLICT=CADQN-Conflict-v0
FREE=CADQN-ConflictFree-v0
ONLY=${ONLY:-conflict_free conflict_paper conflict_paper_dqn conflict_extended}
wants() { [[ " $ONLY " == *" $1 "* ]]; }
OUT=${OUT:-$RUN/pretrained}
FIGURES=${FIGURES:-$RUN/figures}
JOBS=${JOBS:-3}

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
  "$PY" -m cadqn_sb3.export.pretrained --logs "$LOGS" --out "$OUT" --seed "$SEED" \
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
if ! [[ $JOBS =~ ^[1-9][0-9]*$ ]]; then echo "JOBS: expected an integer >= 1, got '$JOBS'" >&2; exit 2; fi
chain_of() { case $1 in conflict_free) echo free ;; conflict_paper | conflict_paper_dqn) echo paper ;; *) echo extended ;; esac; }
run_chain() { if [ "$1" = free ]; then free_chain; else conflict_chain "$1"; fi; }
chains=()
for policy in $ONLY; do
  chain=$(chain_of "$policy")
  [[ " ${chains[*]} " == *" $chain "* ]] || chains+=("$chain")
done
mkdir -p "$LOGS"
echo "training ${chains[*]} (seed $SEED, $JOBS at a time) into $RUN"
declare -A jobs=()
for chain in "${chains[@]}"; do
  while [ "$(jobs -rp | wc -l)" -ge "$JOBS" ]; do wait -n || true; done
  run_chain "$chain" >"$LOGS/$chain.log" 2>&1 &
  jobs[$chain]=$!
done
failed=0
for chain in "${chains[@]}"; do
  if wait "${jobs[$chain]}"; then
    sed -n '/^conflict.*:$/,$p' "$LOGS/$chain.log"  # the packaged policies' evaluation tables
  else
    echo "the $chain chain failed; the end of $LOGS/$chain.log:" >&2
    tail -n 30 "$LOGS/$chain.log" >&2
    failed=1
  fi
done
[ $failed = 1 ] || echo "packaged into $OUT; to ship them: make promote RUN=$RUN"
exit $failed
