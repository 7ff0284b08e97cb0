"""The convergence figure: rl-zoo's monitor CSVs of every env, stages concatenated."""

import json

import numpy as np

from cadqn_sb3.training.curve import plot_curve, read_run, rolling_mean


def _monitor(path, t_start, rows):
    lines = [f"#{json.dumps({'t_start': t_start, 'env_id': 'CADQN-Conflict-v0'})}", "r,l,t,is_success"]
    lines += [f"{r},{length},{t},False" for r, length, t in rows]
    path.write_text("\n".join(lines) + "\n")


def test_a_run_with_several_envs_reads_every_env_in_the_order_episodes_ended(tmp_path):
    _monitor(tmp_path / "0.monitor.csv", 100.0, [(0.9, 1, 1.0), (-1.0, 3, 4.0)])
    _monitor(tmp_path / "1.monitor.csv", 101.0, [(0.8, 2, 1.0), (0.7, 3, 5.0)])
    returns, lengths = read_run(tmp_path)
    assert returns.tolist() == [0.9, 0.8, -1.0, 0.7]  # ended at 101, 102, 104, 106 s
    assert lengths.tolist() == [1, 2, 3, 3]


def test_rolling_mean_covers_the_last_window_episodes():
    assert rolling_mean(np.array([1.0, 0.0, 1.0, 1.0]), window=2).tolist() == [1.0, 0.5, 0.5, 1.0]


def test_the_figure_of_consecutive_stages_is_written(tmp_path):
    for stage in ("s2", "s3"):
        (tmp_path / stage).mkdir()
        for rank in range(2):
            _monitor(tmp_path / stage / f"{rank}.monitor.csv", 0.0, [(0.5, 2, t) for t in range(1, 50)])
    out = tmp_path / "curve.png"
    plot_curve([("s2", tmp_path / "s2"), ("s3", tmp_path / "s3")], out, "test")
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
