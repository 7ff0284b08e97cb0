"""Fine-tune a trained conflict policy by best-response policy search on the exact return.

The last stage of the conflict curriculum (``scripts/train_curriculum.sh``), after the
rl-zoo DQN stages::

    python -m cadqn_sb3.training.fine_tune logs/curriculum/paper_mixed/dqn/CADQN-Conflict-v0_1/best_model.zip \\
        -f logs/curriculum/paper_fine_tune --seed 0 --collision-reward -10

Rounds of

1. read the network's greedy policy off its Q-values at every distinct input
   (:func:`~cadqn_sb3.training.exact_play.decisions_of`);
2. improve it by :class:`~cadqn_sb3.training.best_response.BestResponseSearch` sweeps,
   scored on the exact return of self-play over every instance (collisions scored with
   ``--collision-reward``), ``--restarts`` times in different seeded orders, keeping the
   best;
3. fit the *same* network to the improved choices: masked cross-entropy of its outputs,
   as logits, over the available actions at every (input, corner) decision, until its
   masked argmax makes every choice (or ``--fit-steps`` run out);

until the network's own greedy policy is a fixed point of the search. The network stays
the checkpoint's skip-connection ``ConflictPolicy`` (its outputs now rank the actions
rather than estimate returns), saved as a normal SB3 ``.zip`` (``best_model.zip``, as
rl-zoo names a stage's result: the start checkpoint with its weights replaced) beside
``fine_tune.json``, the record of every round. The start checkpoint is read without
unpickling (:func:`~cadqn_sb3.training.checkpoint.read_checkpoint`) unless
``--trust-checkpoint`` is given.
"""

import argparse
import json
import sys
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from cadqn_sb3.core import CONFLICT_STATE_SIZE
from cadqn_sb3.core.arguments import OneLineParser, add_trust_checkpoint
from cadqn_sb3.core.observation import network_input_size
from cadqn_sb3.envs.conflict_board import NODE_MASK
from cadqn_sb3.files import check_output_folder, check_outputs, write_bytes, write_text
from cadqn_sb3.training.best_response import BestResponseSearch
from cadqn_sb3.training.exact_play import (
    ROBOT_COUNTS,
    ExactGames,
    decisions_of,
)

PROG = "python -m cadqn_sb3.training.fine_tune"
#: The files written into ``--folder``: the fine-tuned checkpoint, the record of the rounds.
OUTPUTS = ("best_model.zip", "fine_tune.json")


@dataclass
class FineTuneConfig:
    """Settings of the fine-tune.

    :param collision_reward: the reward a collision is scored with in the search (the
        game's own is −1; a harsher one trades solved games for collision-free ones).
    :param restarts: searches per round, each from the network's greedy policy with its
        own seeded sweep order; the one with the best objective wins (coordinate ascent
        ends in different local optima for different orders).
    :param max_sweeps: sweeps per search at most (a search ends early once a sweep
        changes nothing).
    :param rounds: search-then-fit rounds at most.
    :param fit_steps: full-batch Adam steps per fit at most.
    :param learning_rate: Adam's step size for the fit.
    :param seed: seeds the sweep order and torch.
    :param counts: robot counts the search scores (one policy for all of them).
    """

    collision_reward: float = -10.0
    restarts: int = 8
    max_sweeps: int = 20
    rounds: int = 3
    fit_steps: int = 5000
    learning_rate: float = 1e-3
    seed: int = 0
    counts: tuple[int, ...] = ROBOT_COUNTS


@dataclass
class RoundRecord:
    """One search-then-fit round: the objective of the network's policy and of each
    search's result (the best one is fitted), the sweeps and changes of the best search,
    the choices the fit missed, and the exact scores of the network afterwards."""

    objective_before: float
    objectives: list[float]
    sweeps: int
    changed: int
    fit_steps: int
    fit_misses: int
    scores: list[dict] = field(default_factory=list)


def obs_mode_of(model) -> str:
    """``"paper"`` or ``"extended"``: what the conflict policy of ``model`` reads."""
    size = int(model.observation_space["state"].shape[0])
    modes = {CONFLICT_STATE_SIZE: "paper", network_input_size(CONFLICT_STATE_SIZE, "extended"): "extended"}
    if size not in modes or getattr(model.policy, "architecture", None) != "conflict":
        raise ValueError(f"not a conflict policy: its network reads {size} numbers, a conflict network {sorted(modes)}")
    return modes[size]


def network_q(q_net, inputs: np.ndarray) -> np.ndarray:
    """The network body's outputs at ``inputs`` (``(U, d)`` -> ``(U, 5)``)."""
    import torch as th

    with th.no_grad():
        return q_net(th.as_tensor(inputs)).numpy()


def fit_network(q_net, games: ExactGames, actions: np.ndarray, steps: int, learning_rate: float) -> tuple[int, int]:
    """Train ``q_net`` (the policy's network body) so that its masked argmax plays
    ``actions`` at every decision; returns (steps run, decisions still missed)."""
    import torch as th

    inputs = th.as_tensor(games.inputs)
    which = th.as_tensor(games.decision_input)
    allowed = th.as_tensor(NODE_MASK[games.decision_corner])
    target = th.as_tensor(actions)
    optimizer = th.optim.Adam(q_net.parameters(), lr=learning_rate)

    def misses() -> int:
        with th.no_grad():
            logits = q_net(inputs)[which].masked_fill(~allowed, -th.inf)
            return int((logits.argmax(dim=1) != target).sum())

    step = 0
    while step < steps and misses():
        for _ in range(min(50, steps - step)):
            logits = q_net(inputs)[which].masked_fill(~allowed, -1e9)
            loss = th.nn.functional.cross_entropy(logits, target)
            optimizer.zero_grad()
            loss.backward()
            optimizer.step()
            step += 1
    return step, misses()


def search(games: ExactGames, start: np.ndarray, config: FineTuneConfig, rng: np.random.Generator, bar) -> BestResponseSearch:
    """Sweep from ``start`` until nothing changes (or ``config.max_sweeps``); the search."""
    found = BestResponseSearch(games, start, config.collision_reward)
    for _ in range(config.max_sweeps):
        bar.reset()
        changed = found.sweep(rng, bar.update)
        bar.set_postfix(changed=changed, objective=f"{found.objective():.4f}")
        if not changed:
            break
    return found


def fine_tune(model, config: FineTuneConfig, games: ExactGames | None = None, progress: bool = True) -> list[RoundRecord]:
    """Fine-tune ``model`` (an SB3 DQN with a ``ConflictPolicy``) in place; the rounds' records."""
    import torch as th
    from tqdm.auto import tqdm

    th.manual_seed(config.seed)
    streams = iter(np.random.SeedSequence(config.seed).spawn(config.rounds * config.restarts))
    games = games or ExactGames(obs_mode_of(model), counts=config.counts)
    q_net = model.policy.q_net.q_net
    records = []
    for r in range(config.rounds):
        greedy = decisions_of(games, network_q(q_net, games.inputs))
        before = BestResponseSearch(games, greedy, config.collision_reward).objective()
        found = []
        with tqdm(total=len(games.inputs), disable=not progress, leave=False, mininterval=1.0) as bar:
            for k in range(config.restarts):
                bar.set_description(f"round {r + 1} search {k + 1}/{config.restarts}")
                found.append(search(games, greedy, config, np.random.default_rng(next(streams)), bar))
        best = max(found, key=BestResponseSearch.objective)
        changed = int((best.actions != greedy).sum())
        steps, missed = fit_network(q_net, games, best.actions, config.fit_steps, config.learning_rate)
        fitted = decisions_of(games, network_q(q_net, games.inputs))
        scores = [asdict(games.score(fitted, n)) for n in config.counts]
        records.append(RoundRecord(before, [f.objective() for f in found], best.sweeps, changed, steps, missed, scores))
        if progress:
            print(
                f"round {r + 1}: objective {before:.4f} -> {best.objective():.4f} (best of {config.restarts} searches, "
                f"{changed} choices changed); fit {steps} steps, {missed} choices missed; " + score_line(scores)
            )
        if not changed and not missed:
            break
    model.policy.q_net_target.load_state_dict(model.policy.q_net.state_dict())
    return records


def score_line(scores: list[dict]) -> str:
    """``n robots: collision-free / solved / gap`` for each count, in one line."""
    return "; ".join(
        f"{s['n_robots']}: {100 * s['collision_free']:.2f} % / {100 * s['solved']:.2f} % / {s['mean_gap']:.4f}" for s in scores
    )


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    defaults = FineTuneConfig()
    parser = OneLineParser(prog=PROG, description=__doc__.splitlines()[0])
    parser.add_argument("model", type=Path, help="the SB3 checkpoint to start from (e.g. a DQN stage's best_model.zip)")
    parser.add_argument("-f", "--folder", type=Path, required=True, help="where best_model.zip and fine_tune.json go")
    parser.add_argument("--seed", type=int, default=defaults.seed)
    parser.add_argument("--collision-reward", type=float, default=defaults.collision_reward)
    parser.add_argument("--restarts", type=int, default=defaults.restarts)
    parser.add_argument("--max-sweeps", type=int, default=defaults.max_sweeps)
    parser.add_argument("--rounds", type=int, default=defaults.rounds)
    parser.add_argument("--fit-steps", type=int, default=defaults.fit_steps)
    parser.add_argument("--learning-rate", type=float, default=defaults.learning_rate)
    parser.add_argument("--no-progress", action="store_true", help="no progress bar or round lines")
    add_trust_checkpoint(parser)
    args = parser.parse_args(argv)
    if not args.model.is_file():
        parser.error(
            f"checkpoint {args.model} is not a regular file" if args.model.exists() else f"checkpoint not found: {args.model}"
        )
    for name in ("restarts", "max_sweeps", "rounds", "fit_steps"):
        if getattr(args, name) < 1:
            parser.error(f"--{name.replace('_', '-')} must be >= 1, got {getattr(args, name)}")
    if not (args.learning_rate > 0 and args.collision_reward < 0 and args.seed >= 0):
        parser.error(
            f"need --learning-rate > 0, --collision-reward < 0 and --seed >= 0, got "
            f"{args.learning_rate}, {args.collision_reward}, {args.seed}"
        )
    try:
        check_output_folder(args.folder, "--folder")
        check_outputs((("--folder", args.folder / name) for name in OUTPUTS), (("model", args.model),))
    except ValueError as err:
        parser.error(str(err))
    return args


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    import torch as th

    from cadqn_sb3.training.checkpoint import load_model, with_weights

    th.set_num_threads(1)
    config = FineTuneConfig(
        args.collision_reward, args.restarts, args.max_sweeps, args.rounds, args.fit_steps, args.learning_rate, args.seed
    )
    try:
        model = load_model(args.model, trust=args.trust_checkpoint)
        obs_mode_of(model)
    except ValueError as err:
        message = str(err) if str(err).startswith(str(args.model)) else f"{args.model}: {err}"
        print(f"{PROG}: error: {message}", file=sys.stderr)
        return 2
    started = time.process_time()
    records = fine_tune(model, config, progress=not args.no_progress)
    write_bytes(args.folder / OUTPUTS[0], with_weights(args.model, model.policy.state_dict()))
    report = {
        "start": str(args.model),
        "obs_mode": obs_mode_of(model),
        "config": asdict(config),
        "cpu_seconds": round(time.process_time() - started, 1),
        "rounds": [asdict(r) for r in records],
    }
    write_text(args.folder / OUTPUTS[1], json.dumps(report, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
