"""The games' pictures: PettingZoo's render test, readable rgb_array frames with a legend."""

import gymnasium as gym
import numpy as np
import pytest
from pettingzoo.test import render_test
from pettingzoo.utils.conversions import parallel_to_aec

import cadqn_sb3
from cadqn_sb3.envs import ConflictGame
from cadqn_sb3.envs.rendering import BACKGROUND, FONT, INK, ROBOT_COLOURS, draw_text, legend


@pytest.mark.parametrize("n_robots", [2, 3, 4])
def test_pettingzoos_render_test_passes(n_robots, capsys):
    render_test(lambda render_mode=None: parallel_to_aec(ConflictGame(n_robots, render_mode=render_mode)))
    assert "R0" in capsys.readouterr().out  # human mode printed the board


def test_human_mode_prints_the_text_picture_on_reset_and_step(capsys):
    game = ConflictGame(2, render_mode="human")
    game.reset(seed=0)
    assert game.render() is None
    game.step({a: 4 for a in game.agents})
    printed = capsys.readouterr().out
    assert printed.count("R0") == 3 and printed.count("R1") == 3


@pytest.mark.parametrize(
    "env_id, kwargs, size",
    [(cadqn_sb3.CONFLICT_ENV_ID, {"n_robots": 4}, (352, 256)), (cadqn_sb3.CONFLICT_FREE_ENV_ID, {"n_masked": 3}, (400, 320))],
)
def test_rgb_frames_are_large_enough_to_read_and_sized_for_video(env_id, kwargs, size):
    env = gym.make(env_id, render_mode="rgb_array", **kwargs)
    env.reset(seed=0)
    frame = env.render()
    assert frame.shape == (*size, 3) and frame.dtype == np.uint8
    assert frame.shape[0] % 16 == 0 and frame.shape[1] % 16 == 0  # encoders' macro blocks: no resizing


def test_the_conflict_legend_numbers_each_robot_in_its_colour():
    game = ConflictGame(3, render_mode="rgb_array")
    game.reset(seed=0)
    band = game.render()[256:]
    for i in range(3):
        assert (band == ROBOT_COLOURS[i]).all(axis=-1).sum() > 20  # the digit i in robot i's colour
    assert not (band == ROBOT_COLOURS[3]).all(axis=-1).any()
    assert (band == INK).all(axis=-1).sum() > 200  # the words


def test_the_legend_reads_its_labels():
    # each label is drawn glyph by glyph from the font: read them back
    band = legend([("square", INK, "ROBOT"), ("cell", BACKGROUND, "MASKED NODE")], 320)

    def read(row_top: int, n: int) -> str:
        text = ""
        for k in range(n):
            x = 8 + 16 + 8 + 12 * k
            cell = (band[row_top + 1 : row_top + 15 : 2, x : x + 10 : 2] == INK).all(axis=-1)
            text += next(c for c, rows in FONT.items() if np.array_equal(cell, [[ch == "#" for ch in r] for r in rows]))
        return text

    assert read(6, 5) == "ROBOT" and read(26, 11) == "MASKED NODE"


def test_a_character_outside_the_font_is_refused_by_name():
    with pytest.raises(ValueError, match="no '%'"):
        draw_text(np.zeros((20, 20, 3), np.uint8), 0, 0, "%")
