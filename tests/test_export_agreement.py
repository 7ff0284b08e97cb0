"""Exported and original policies agree on every state the games can produce:
the same masked greedy action and Q-values within 1e-5 (times max(1, max|Q|), see
``agreement_bound``), for the numpy runner and for
ONNX through onnxruntime; both games, both observation modes, both heads.
"""

import hashlib
import itertools
from pathlib import Path

import numpy as np
import pytest
from stable_baselines3 import DQN

from cadqn_sb3.core import CLOCKWISE, Action, conflict_free_state, conflict_state, move_mask
from cadqn_sb3.core.observation import network_input
from cadqn_sb3.envs import ConflictGame, sample_instance
from cadqn_sb3.envs.conflict_board import NODE_MASK, configurations, distances_from
from cadqn_sb3.envs.conflict_instances import targets_for_goal
from cadqn_sb3.export import export_checkpoint
from cadqn_sb3.export.onnx_export import run_onnx
from cadqn_sb3.export.policy_export import agreement_bound
from cadqn_sb3.portable import SHIPPED, load, load_pretrained
from cadqn_sb3.portable.format import read_policy_file
from cadqn_sb3.training.evaluation import SB3Actor
from factories import make_checkpoint

FREE_GRID = 5


def conflict_state_space() -> tuple[np.ndarray, np.ndarray]:
    """Every (12-number state, mask) a robot can observe in a conflict game with 2, 3 or
    4 robots, deduplicated.

    A game starts anywhere and reaches exactly the configurations connected to its
    start by collision-free joint moves (its component); its goals lie in the same
    component and each target is one that the goal is the nearest board node of. A
    robot's state depends on its target only through sign(target - position), so each
    direction a target allows is realised by the target ``position + direction``."""
    seen = {}
    for n in (2, 3, 4):
        components = {frozenset(distances_from(c)) for c in configurations(n)}
        for component in components:
            for goals, config in itertools.product(component, component):
                positions = CLOCKWISE[list(config)]
                directions = [
                    sorted({tuple(np.sign(np.subtract(t, positions[r])).tolist()) for t in targets_for_goal(g)})
                    for r, g in enumerate(goals)
                ]
                for choice in itertools.product(*directions):
                    targets = positions + np.array(choice)
                    for i in range(n):
                        state = conflict_state(i, positions, targets)
                        seen[(state.tobytes(), config[i])] = (state, NODE_MASK[config[i]])
    states, masks = zip(*seen.values(), strict=True)
    return np.stack(states), np.stack(masks)


def conflict_free_state_space() -> tuple[np.ndarray, np.ndarray]:
    """Every (2-number state, mask) of the conflict-free game on the 5x5 grid: each
    position and target, each set of masked nodes among the position's neighbours."""
    seen = {}
    cells = [(x, y) for y in range(FREE_GRID) for x in range(FREE_GRID)]
    for position, target in itertools.permutations(cells, 2):
        neighbours = [tuple(np.add(position, m).tolist()) for m in ((-1, 0), (0, -1), (1, 0), (0, 1))]
        free = [c for c in neighbours if c in cells and c != target]
        for k in range(len(free) + 1):
            for blocked in itertools.combinations(free, k):
                state = conflict_free_state(position, target)
                mask = move_mask(position, FREE_GRID, FREE_GRID, blocked)
                seen[(state.tobytes(), mask.tobytes())] = (state, mask)
    states, masks = zip(*seen.values(), strict=True)
    return np.stack(states), np.stack(masks)


@pytest.fixture(scope="module")
def state_spaces() -> dict[str, tuple[np.ndarray, np.ndarray]]:
    return {"conflict": conflict_state_space(), "conflict_free": conflict_free_state_space()}


VARIANTS = {
    "conflict-paper": dict(game="conflict", obs_mode="paper", seed=1),
    "conflict-extended": dict(game="conflict", obs_mode="extended", seed=2),
    "conflict-free": dict(game="conflict_free", obs_mode="paper", seed=3),
    "conflict-extended-softmax-nobias": dict(game="conflict", obs_mode="extended", seed=4, head="softmax", bias=False),
}


@pytest.fixture(scope="module", params=sorted(VARIANTS))
def pair(request, tmp_path_factory):
    """(SB3 model, exported files) of one variant."""
    folder = tmp_path_factory.mktemp(request.param)
    checkpoint = make_checkpoint(folder / "model.zip", **VARIANTS[request.param])
    return DQN.load(checkpoint, device="cpu"), export_checkpoint(checkpoint, folder / "policy", onnx=True)


def test_the_enumerated_conflict_states_include_the_papers_example(state_spaces):
    states, masks = state_spaces["conflict"]
    s1 = np.array([1, -1, 1, -1, 1, 0, 0, 0, 0, 0, 0, 0], np.float32)
    assert any(np.array_equal(s, s1) and np.array_equal(m, NODE_MASK[0]) for s, m in zip(states, masks, strict=True))


def test_every_state_met_in_played_games_is_enumerated(state_spaces):
    known = {(s.tobytes(), m.tobytes()) for s, m in zip(*state_spaces["conflict"], strict=True)}
    rng = np.random.default_rng(0)
    met = set()
    for episode in range(300):
        game = ConflictGame(2 + episode % 3)
        game.reset(options={"instance": sample_instance(rng, game.n_robots)})
        while game.agents:
            met |= {(game.observe(i).tobytes(), game.action_mask(i).tobytes()) for i in range(game.n_robots)}
            game.step({a: int(rng.choice(np.flatnonzero(game.action_mask(i)))) for i, a in enumerate(game.agents)})
    assert len(met) > 100 and met <= known


def test_the_conflict_free_space_has_every_direction_and_mask(state_spaces):
    states, masks = state_spaces["conflict_free"]
    assert len({s.tobytes() for s in states}) == 8  # sign pairs except (0, 0): the target ends the game
    assert masks[:, Action.STAY].all() and len({m.tobytes() for m in masks}) == 16


def original(model, states, masks) -> tuple[np.ndarray, np.ndarray]:
    """Actions (SB3's masked greedy choice) and raw Q of the torch network."""
    import torch as th

    actor = SB3Actor(model)
    with th.no_grad():
        q = model.policy.q_net.q_net(th.as_tensor(network_input(states, masks, actor.obs_mode))).numpy()
    return actor(states, masks), q


def test_runner_agrees_with_the_original_on_every_state(pair, state_spaces):
    model, written = pair
    policy = load(written.policy)
    states, masks = state_spaces[policy.game]
    actions, q = original(model, states, masks)
    assert len(states) > (1000 if policy.game == "conflict" else 100)
    np.testing.assert_allclose(
        policy.q_values(network_input(states, masks, policy.obs_mode)), q, rtol=0, atol=agreement_bound(q)
    )
    np.testing.assert_array_equal(policy.act(states, masks), actions)


def test_onnx_agrees_with_the_original_on_every_state(pair, state_spaces):
    model, written = pair
    policy = load(written.policy)
    states, masks = state_spaces[policy.game]
    actions, q = original(model, states, masks)
    onnx_q = run_onnx(Path(written.onnx).read_bytes(), network_input(states, masks, policy.obs_mode))
    np.testing.assert_allclose(onnx_q, q, rtol=0, atol=agreement_bound(q))
    np.testing.assert_array_equal(np.where(masks, onnx_q, -np.inf).argmax(axis=1), actions)


def test_the_header_names_the_onnx_file_its_hash_and_its_tensors(pair):
    _, written = pair
    header = read_policy_file(written.policy)[0]
    sha = hashlib.sha256(written.onnx.read_bytes()).hexdigest()
    assert header["onnx"] == {"file": "policy.onnx", "sha256": sha, "input": "network_input", "output": "q_values"}


LEGACY = Path(__file__).resolve().parent / "data" / "legacy_policies"


@pytest.mark.parametrize("name", sorted(SHIPPED))
def test_each_shipped_policy_gives_its_legacy_files_q_values_bit_for_bit_on_every_state(state_spaces, name):
    from factories import load_legacy_quietly

    new, old = load_pretrained(name), load_legacy_quietly(LEGACY / name / "policy.json")
    states, masks = state_spaces[new.game]
    x = network_input(states, masks, new.obs_mode)
    assert new.q_values(x).tobytes() == old.q_values(x).tobytes()
    np.testing.assert_array_equal(new.act(states, masks), old.act(states, masks))
    assert {k: v for k, v in old.header.items() if k not in ("format_version", "weights")} == {
        k: v for k, v in new.header.items() if k != "format_version"
    }
