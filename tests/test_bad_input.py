"""The bad-input table: what a hostile or careless user types, and what they get back.

Commands: exit code 2 and one line on stderr naming the option (no traceback), within
10 s, before any work starts and leaving no file behind. Library: a ``ValueError`` or
``RuntimeError`` naming the argument. Most command cases run in-process through
``cadqn_sb3.cli.main`` (fast); a few run the real command in a fresh process with a
memory cap.
"""

import os
import resource
import shutil
import subprocess
import sys
import time
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import cadqn_sb3
from cadqn_sb3 import cli
from cadqn_sb3.core import Action
from cadqn_sb3.envs import ConflictEnv, ConflictFreeEnv, ConflictGame
from cadqn_sb3.envs.conflict_instances import ConflictInstance
from cadqn_sb3.portable import PRETRAINED_DIR
from cadqn_sb3.runtime.mission import MissionConfig
from cadqn_sb3.studies.runner import LOCK_NAME

CONFLICT_POLICY = str(PRETRAINED_DIR / "conflict_extended" / "policy.safetensors")
LEGACY_POLICY = Path(__file__).resolve().parent / "data" / "legacy_policies" / "conflict_free" / "policy.json"
FREE_POLICY = str(PRETRAINED_DIR / "conflict_free" / "policy.safetensors")
QUICK = ["--time-limit", "5"]

#: (argv, text the one error line must hold). ``{tmp}`` is a fresh folder; ``{file}`` an
#: existing file in it; ``{locked}`` a folder no file can be created in.
COMMAND_CASES = [
    # sizes that exhausted memory or hung before the bounds
    (["mission", "--area", "1e6", "1e6"], "--area must be at most 5000 m a side"),
    (["mission", "--grid-size", "10000"], "--grid-size must be at most 25"),
    (["mission", "--robots", "10000"], "--robots must be at most 100"),
    (["mission", "--targets", "100000"], "--targets must be at most 1000"),
    (["mission", "--time-limit", "1e9"], "--time-limit must be at most 20000 control steps"),
    (["mission", "--clusters", "100000", "--layout", "clustered"], "--clusters must be at most 1000"),
    (["mission", "--robots", "60"], "--robots: 60 robots 6 m apart do not fit in a 90 x 90 m area (at most 48)"),
    (["mission", "--robots", "30"], "--robots: 30 CA-DQN robots need a node each, and a 5 x 5 context grid has 25"),
    (["mission", "--area", "10", "10"], "--robots: 6 robots 6 m apart do not fit in a 10 x 10 m area"),
    (["mission", "--frames", "100000", "--gif", "{tmp}/m.gif"], "--frames: expected an integer in 1..2000"),
    (["evaluate", CONFLICT_POLICY, "--episodes", "1000000000"], "--episodes: expected an integer in 1..1000000"),
    (["study", "time_vs_robots", "--runs", "100000000"], "--runs: expected an integer in 1..10000"),
    (["study", "time_vs_robots", "--workers", "10000"], "--workers: expected an integer in 1..64"),
    (["study", "time_vs_robots", "--area", "1e6", "1e6"], "--area must be at most 5000 m a side"),
    (["study", "time_vs_robots", "--robots", "10000"], "--robots must be at most 100"),
    # internals that leaked (item 6)
    (
        ["mission", "--area", "4", "4", "--robots", "1", "--mrt-share", "0"],
        "--area must be at least the grid spacing (4.5 m) a side",
    ),
    (["mission", "--seed", "-1"], "--seed: expected an integer >= 0, got -1"),
    (["mission", "--fail", "1@0", "--fail", "1@5"], "--fail: robot 1 is failed twice"),
    (["mission", "--clusters", "3"], "--clusters is used only with layout 'clustered'"),
    (
        ["mission", "--planner", "coalition", "--conflict-policy", "paper"],
        "--conflict-policy: the coalition planner uses no CA-DQN policy",
    ),
    (
        ["mission", "--planner", "coalition", "--free-policy", "default"],
        "--free-policy: the coalition planner uses no CA-DQN policy",
    ),
    (["evaluate", CONFLICT_POLICY, "--masked", "2"], "--masked: "),
    (["evaluate", FREE_POLICY, "--robots", "3"], "--robots: "),
    (["evaluate", FREE_POLICY, "--masked", "30"], "--masked: expected an integer in 0..23, got 30"),
    (["evaluate", CONFLICT_POLICY, "--robots", "5"], "--robots: expected an integer in 2..4, got 5"),
    (["evaluate", CONFLICT_POLICY, "--seed", "-1"], "--seed: expected an integer >= 0"),
    (["games", "--seed", "-1", "--out", "{tmp}/g"], "--seed: expected an integer >= 0, got -1"),
    (["games", "--masked", "24", "--out", "{tmp}/g"], "--masked: expected an integer in 0..23, got 24"),
    (["study", "time_vs_robots", "--seed", "-1"], "--seed: expected an integer >= 0, got -1"),
    # inputs that are not what they claim
    (["evaluate", "{tmp}/missing.zip"], "checkpoint not found"),
    (["evaluate", "{file}"], "expected an exported policy's .safetensors file"),
    (["export", "{tmp}/missing.zip"], "not found"),
    (["export", "{file}"], "CHECKPOINT must be an SB3 .zip checkpoint"),
    (["mission", "--conflict-policy", "{file}"], "--conflict-policy"),
    (["mission", "--conflict-policy", FREE_POLICY], "--conflict-policy must be a 'conflict' policy"),
    (["mission", "--conflict-policy", "{tmp}"], "--conflict-policy"),
    # a FIFO where a file is read blocked forever (items 4 and 5)
    (["evaluate", "{fifo}.zip"], "is not a regular file"),
    (["export", "{fifo}.zip"], "is not a regular file"),
    (["evaluate", "{fifo}.json"], "is not a regular file"),
    (["mission", "--conflict-policy", "{fifo}.json"], "is not a regular file"),
    (["study", "time_vs_robots", "--out", "{fifo_study}"], "time_vs_robots.db is not a regular file"),
    # an output over an input, or two outputs at one path: refused before the mission
    (
        ["mission", *QUICK, "--json", "{policy}", "--conflict-policy", "{policy}"],
        "is the --conflict-policy input; an output must not overwrite an input",
    ),
    (["mission", *QUICK, "--png", "{policy}", "--conflict-policy", "{policy}"], "--png: "),
    (["mission", *QUICK, "--trace", "{legacy_npz}", "--free-policy", "{legacy}"], "is the --free-policy input"),
    (["mission", *QUICK, "--json", "{tmp}/x", "--png", "{tmp}/x"], "--png: "),
    (
        ["mission", *QUICK, "--json", "{tmp}/x", "--trace", "{tmp}/./x"],
        "is also the --json output; give each output its own path",
    ),
    (["evaluate", "{policy}", "--episodes", "5", "--json", "{policy}"], "--json: "),
    # names too long for the file or for the temporary name beside it
    (["mission", *QUICK, "--json", "{tmp}/" + "n" * 256 + ".json"], "more than the 255 a file name may have"),
    (["mission", *QUICK, "--png", "{tmp}/a." + "p" * 246], "too long for the temporary name beside it"),
    # floats whose derived counts overflowed, or that meant nothing
    (["mission", "--decision-period", "1e308"], "--decision-period must be at most the time limit (300 s), got 1e+308"),
    (["mission", "--r-global", "1e308"], "--r-global must be at most 10000 m"),
    (["mission", "--swarm-radius", "1e308"], "--swarm-radius must be at most 10000 m"),
    (["mission", "--noise", "1e308"], "--noise must be at most 10000 m"),
    (["mission", "--search-speed", "1e308"], "--search-speed must be at most 100 m/s"),
    (["mission", "--safety-distance", "1e308"], "--safety-distance must be at most 10000 m"),
    (["mission", "--planner", "coalition", "--comm-range", "1e308"], "--comm-range must be at most 10000 m"),
]

#: Every output option, and a name for it; each gets the three unusable paths of its kind
#: (a file output: a folder in its place; a folder output: a file in its place).
OUTPUTS = [
    (["mission", *QUICK, "--json"], "--json", "m.json"),
    (["mission", *QUICK, "--png"], "--png", "m.png"),
    (["mission", *QUICK, "--gif"], "--gif", "m.gif"),
    (["evaluate", CONFLICT_POLICY, "--episodes", "5", "--json"], "--json", "e.json"),
    (["export", "{ckpt}", "-o"], "--output", "policy/"),
    (["games", "--out"], "--out", "games/"),
    (["study", "time_vs_robots", "--runs", "1", "--out"], "--out", "study/"),
]
BAD_PATHS = {
    "in its place": ("{tmp}", "is a folder"),
    "under a file": ("{file}/sub/{name}", "which is a file, not a folder"),
    "in an unwritable folder": ("{locked}/{name}", "not writable"),
}
#: A folder output (export -o may name a folder) refuses a file in its place instead.
FOLDER_IN_PLACE = ("{file}", "exists and is not a folder")


def locked_folder(tmp: Path) -> Path:
    """A folder no file can be created in (root ignores modes: use /proc then)."""
    if os.geteuid() == 0:
        return Path("/proc")
    folder = tmp / "locked"
    folder.mkdir()
    folder.chmod(0o500)
    return folder


@pytest.fixture
def places(tmp_path) -> dict[str, str]:
    (tmp_path / "file.txt").write_text("not a policy, not a folder")
    for suffix in (".zip", ".json"):
        os.mkfifo(tmp_path / f"fifo{suffix}")
    (tmp_path / "fifo_study").mkdir()
    os.mkfifo(tmp_path / "fifo_study" / "time_vs_robots.db")
    (tmp_path / "P").mkdir()
    shutil.copy(CONFLICT_POLICY, tmp_path / "P" / "policy.safetensors")
    for suffix in (".json", ".npz"):  # a policy in the legacy format: a header and its weights
        shutil.copy(LEGACY_POLICY.with_suffix(suffix), tmp_path / "P" / f"legacy{suffix}")
    return {
        "fifo": str(tmp_path / "fifo"),
        "fifo_study": str(tmp_path / "fifo_study"),
        "tmp": str(tmp_path),
        "file": str(tmp_path / "file.txt"),
        "locked": str(locked_folder(tmp_path)),
        "ckpt": str(PRETRAINED_DIR / "conflict_free" / "model.zip"),
        "policy": str(tmp_path / "P" / "policy.safetensors"),
        "legacy": str(tmp_path / "P" / "legacy.json"),
        "legacy_npz": str(tmp_path / "P" / "legacy.npz"),
    }


def run_in_process(argv: list[str], capsys) -> tuple[int, str, str, float]:
    start = time.perf_counter()
    try:
        code = cli.main(argv)
    except SystemExit as stop:  # argparse's own errors
        code = stop.code
    out, err = capsys.readouterr()
    return code, out, err, time.perf_counter() - start


def assert_one_line_error(code, out, err, seconds, expected: str) -> None:
    assert code == 2, (code, err)
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err, err
    assert expected in err, err
    assert "wrote" not in out and "wrote" not in err
    assert seconds < 10


def files_in(folder: str) -> set[str]:
    """Every path under ``folder`` but a study folder's lock file (``filelock`` leaves it
    in place once taken; it holds nothing)."""
    return {str(p) for p in Path(folder).rglob("*") if p.name != LOCK_NAME}


@pytest.mark.parametrize("argv, expected", COMMAND_CASES, ids=[" ".join(a)[:60] for a, _ in COMMAND_CASES])
def test_a_bad_command_line_is_one_line_and_exit_2(places, capsys, argv, expected):
    argv = [a.format(**places) for a in argv]
    if argv[0] == "study" and "--out" not in argv:
        argv += ["--out", f"{places['tmp']}/study"]
    before = files_in(places["tmp"])
    assert_one_line_error(*run_in_process(argv, capsys), expected)
    assert files_in(places["tmp"]) == before


@pytest.mark.parametrize("bad", sorted(BAD_PATHS))
@pytest.mark.parametrize("argv, option, name", OUTPUTS, ids=[f"{a[0]} {o}" for a, o, _ in OUTPUTS])
def test_an_output_path_that_cannot_be_written_is_refused_before_the_work(places, capsys, argv, option, name, bad):
    template, message = FOLDER_IN_PLACE if (name.endswith("/") and bad == "in its place") else BAD_PATHS[bad]
    if (
        argv[0] == "export" and bad == "in its place"
    ):  # -o FILE is fine (FILE.safetensors): a folder named FILE.safetensors is not
        (Path(places["tmp"]) / "taken.safetensors").mkdir()
        template, message = "{tmp}/taken", "is a folder"
    path = template.format(name=name.rstrip("/"), **places)
    argv = [a.format(**places) for a in argv] + [path]
    before = files_in(places["tmp"])
    code, out, err, seconds = run_in_process(argv, capsys)
    assert_one_line_error(code, out, err, seconds, message)
    assert err.split(": error: ", 1)[1].startswith(option), err
    assert out == "" and files_in(places["tmp"]) == before  # nothing ran, nothing left


def capped(limit_bytes: int = 3 << 30):
    """A ``preexec_fn`` that caps the child's address space."""
    return lambda: resource.setrlimit(resource.RLIMIT_AS, (limit_bytes, limit_bytes))


@pytest.mark.parametrize(
    "argv, expected",
    [
        (["mission", "--area", "1e6", "1e6"], "--area must be at most"),
        (["mission", "--robots", "10000"], "--robots must be at most"),
        (["mission", "--grid-size", "10000"], "--grid-size must be at most"),
        (["games", "--seed", "-1", "--out", "/tmp/cadqn-never-written"], "--seed: expected an integer >= 0"),
        (["mission", "--json", "/proc/cadqn.json"], "--json:"),
    ],
)
def test_the_real_command_refuses_in_one_line_within_10_s_and_bounded_memory(argv, expected):
    start = time.perf_counter()
    out = subprocess.run(
        [sys.executable, "-m", "cadqn_sb3", *argv], capture_output=True, text=True, timeout=30, preexec_fn=capped()
    )
    assert time.perf_counter() - start < 10
    assert out.returncode == 2 and len(out.stderr.strip().splitlines()) == 1, out.stderr
    assert expected in out.stderr and "Traceback" not in out.stderr


def test_a_legal_250_character_output_name_is_written(tmp_path, capsys):
    path = tmp_path / ("n" * 245 + ".json")
    code, _, err, _ = run_in_process(["mission", *QUICK, "--json", str(path)], capsys)
    assert code == 0, err
    assert [p.name for p in tmp_path.iterdir()] == [path.name]


def test_games_accepts_no_masked_nodes(tmp_path, capsys):
    code, _out, err, _ = run_in_process(["games", "--masked", "0", "--out", str(tmp_path)], capsys)
    assert code == 0, err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["conflict_episode.png", "conflict_free_episode.png"]


def test_cadqn_version_prints_the_version(capsys):
    with pytest.raises(SystemExit) as done:
        cli.main(["--version"])
    assert done.value.code == 0 and capsys.readouterr().out.strip() == f"cadqn {cadqn_sb3.__version__}"


# -- the library -------------------------------------------------------------------


def _finished_conflict_env(teammates: bool) -> ConflictEnv:
    """A conflict env whose episode just ended in a collision (robot 0 moves onto 1)."""
    env = ConflictEnv(n_robots=2)
    for seed in range(100):
        env.reset(seed=seed, options={"robot": 0})
        if teammates:
            env.set_teammate_policy(lambda obs: np.array([int(Action.STAY)]))
        for action in range(4):
            if env.action_masks()[action]:
                probe = ConflictEnv(n_robots=2)
                probe.reset(seed=seed, options={"robot": 0})
                if teammates:
                    probe.set_teammate_policy(lambda obs: np.array([int(Action.STAY)]))
                _, _, done, _, info = probe.step(action)
                if done and info["collision"]:
                    return probe
    raise AssertionError("no colliding move found")


def _solved_free_env() -> ConflictFreeEnv:
    env = ConflictFreeEnv()
    env.reset(options={"start": (0, 0), "target": (1, 0)})
    assert env.step(int(Action.RIGHT))[2]
    return env


LIBRARY_CASES = [
    # sizes (item 3)
    ("MissionConfig(area=(1e6, 1e6))", lambda: MissionConfig(area=(1e6, 1e6)), ValueError, "^area must be at most 5000 m"),
    ("MissionConfig(grid_size=10000)", lambda: MissionConfig(grid_size=10000), ValueError, "^grid_size must be at most 25"),
    ("MissionConfig(n_robots=10000)", lambda: MissionConfig(n_robots=10000), ValueError, "^n_robots must be at most 100"),
    ("MissionConfig(n_robots=49)", lambda: MissionConfig(n_robots=49), ValueError, "^n_robots: 49 robots .* do not fit"),
    ("MissionConfig(time_limit=1e7)", lambda: MissionConfig(time_limit=1e7), ValueError, "^time_limit must be at most 20000"),
    (
        "MissionConfig(dt=1e-6)",
        lambda: MissionConfig(dt=1e-6, decision_period=1e-6),
        ValueError,
        "^time_limit must be at most",
    ),
    (
        "MissionConfig(sweep_spacing=1e-3)",
        lambda: MissionConfig(sweep_spacing=1e-3, area=(2000.0, 2000.0)),
        ValueError,
        "^sweep_spacing: .* more than 2e\\+06",
    ),
    (
        "MissionConfig(n_resource_types=10**6)",
        lambda: MissionConfig(n_resource_types=10**6),
        ValueError,
        "^n_resource_types must be at most 16",
    ),
    (
        "ConflictFree grid_size=100000",
        lambda: gym.make(cadqn_sb3.CONFLICT_FREE_ENV_ID, grid_size=100000),
        ValueError,
        "^grid_size must be at most 50",
    ),
    (
        "ConflictFree grid_size=(2, 10**6)",
        lambda: ConflictFreeEnv(grid_size=(2, 10**6)),
        ValueError,
        "^grid_size must be at most 50",
    ),
    # messages (item 6)
    (
        "MissionConfig(area=(4, 4))",
        lambda: MissionConfig(n_robots=1, mrt_share=0, area=(4.0, 4.0)),
        ValueError,
        "^area must be at least the grid spacing",
    ),
    (
        "MissionConfig(area=(10, 10))",
        lambda: MissionConfig(area=(10.0, 10.0)),
        ValueError,
        "^n_robots: 6 robots .* 10 x 10 m area",
    ),
    (
        "MissionConfig(fail twice)",
        lambda: MissionConfig(fail=((1, 0.0), (1, 5.0))),
        ValueError,
        "^fail: robot 1 is failed twice",
    ),
    (
        "MissionConfig(n_clusters, uniform)",
        lambda: MissionConfig(n_clusters=3),
        ValueError,
        "^n_clusters is used only with layout 'clustered'",
    ),
    # env edge cases (item 7)
    (
        "ConflictEnv reset junk instance",
        lambda: ConflictEnv().reset(options={"instance": "junk"}),
        ValueError,
        r"options\['instance'\] must be a ConflictInstance",
    ),
    (
        "ConflictGame reset junk instance",
        lambda: ConflictGame(2).reset(options={"instance": "junk"}),
        ValueError,
        r"options\['instance'\] must be a ConflictInstance",
    ),
    ("ConflictEnv step before reset", lambda: ConflictEnv().step(0), RuntimeError, r"before reset\(\)"),
    ("ConflictGame step before reset", lambda: ConflictGame(2).step({}), RuntimeError, r"before reset\(\)"),
    ("ConflictFreeEnv step before reset", lambda: ConflictFreeEnv().step(0), RuntimeError, r"before reset\(\)"),
    (
        "ConflictEnv step after collision (solver teammates)",
        lambda: _finished_conflict_env(False).step(4),
        RuntimeError,
        r"the episode is over .*call reset\(\)",
    ),
    (
        "ConflictEnv step after collision (policy teammates)",
        lambda: _finished_conflict_env(True).step(4),
        RuntimeError,
        r"the episode is over .*call reset\(\)",
    ),
    (
        "ConflictFreeEnv step after success",
        lambda: _solved_free_env().step(4),
        RuntimeError,
        r"the episode is over \(the robot reached its target\)",
    ),
    (
        "ConflictFree reset blocked=5",
        lambda: ConflictFreeEnv().reset(options={"start": (0, 0), "target": (1, 1), "blocked": 5}),
        ValueError,
        "options blocked must be a list of",
    ),
    (
        "ConflictFree reset start=None",
        lambda: ConflictFreeEnv().reset(options={"start": None, "target": (1, 1)}),
        ValueError,
        "options start must be an \\(x, y\\) pair of integers",
    ),
    (
        "ConflictFree reset start=(0.5, 0)",
        lambda: ConflictFreeEnv().reset(options={"start": (0.5, 0), "target": (1, 1)}),
        ValueError,
        "options start must be an",
    ),
    (
        "ConflictFree reset blocked=[(0, 1, 2)]",
        lambda: ConflictFreeEnv().reset(options={"start": (0, 0), "target": (1, 1), "blocked": [(0, 1, 2)]}),
        ValueError,
        "options blocked must be an",
    ),
    (
        "ConflictFree reset options='x'",
        lambda: ConflictFreeEnv().reset(options="notadict"),
        ValueError,
        "options must be a dict",
    ),
    ("ConflictEnv reset options='x'", lambda: ConflictEnv().reset(options="notadict"), ValueError, "options must be a dict"),
    (
        "ConflictEnv reset robot=1.7",
        lambda: ConflictEnv().reset(options={"robot": 1.7}),
        ValueError,
        r"options\['robot'\] must be an integer in 0..1",
    ),
    ("ConflictGame reset seed=-1", lambda: ConflictGame(2).reset(seed=-1), ValueError, "seed must be an integer >= 0"),
    ("ConflictGame reset seed=2.5", lambda: ConflictGame(2).reset(seed=2.5), ValueError, "seed must be an integer >= 0"),
]


@pytest.mark.parametrize("call, error, match", [c[1:] for c in LIBRARY_CASES], ids=[c[0] for c in LIBRARY_CASES])
def test_a_bad_library_argument_raises_naming_it(call, error, match):
    start = time.perf_counter()
    with pytest.raises(error, match=match):
        call()
    assert time.perf_counter() - start < 10


def test_a_valid_instance_still_resets_and_a_new_episode_steps_again():
    env = _solved_free_env()
    env.reset(seed=1)
    env.step(4)
    game = ConflictGame(2)
    game.reset(options={"instance": ConflictInstance(start=(0, 1), targets=((1, 0), (0, 0)))})
    assert game.agents


# -- hostile files: YAML, traces, FIFOs, rl-zoo run folders ---------------------------


def refresh(out: Path) -> tuple[int, str]:
    """``python -m cadqn_sb3.export.pretrained --refresh`` on ``out``'s conflict_free policy."""
    import io
    from contextlib import redirect_stderr

    from cadqn_sb3.export import pretrained

    err = io.StringIO()
    with redirect_stderr(err):
        try:
            code = pretrained.main(["--refresh", "--out", str(out), "--only", "conflict_free"])
        except SystemExit as stop:
            code = stop.code
    return code, err.getvalue()


@pytest.fixture
def shipped_copy(tmp_path) -> Path:
    """A copy of the shipped conflict_free policy's folder, as ``--refresh`` reads it."""
    shutil.copytree(PRETRAINED_DIR / "conflict_free", tmp_path / "out" / "conflict_free")
    return tmp_path / "out"


@pytest.mark.parametrize(
    "config, refused",
    [
        ("!!python/object/apply:os.system ['touch {marker}']\n", True),
        ("batch_size: !!python/object/apply:os.system ['touch {marker}']\n", False),
        ("!!python/object/new:subprocess.Popen [['touch', '{marker}']]\n", True),
        ("a: &x [1]\nb: *x\n", True),
    ],
)
def test_refresh_never_runs_code_from_a_run_folders_yaml(shipped_copy, tmp_path, config, refused):
    marker = tmp_path / "pwned"
    (shipped_copy / "conflict_free" / "config.yml").write_text(config.format(marker=marker))
    code, err = refresh(shipped_copy)
    assert not marker.exists()
    if refused:
        assert code == 2 and err.count("\n") == 1 and "config.yml" in err, err
    else:  # the tag is read as plain data, never as an object
        assert code == 0, err
        assert f"| `batch_size` | `['touch {marker}']` |" in (shipped_copy / "conflict_free" / "README.md").read_text()


@pytest.mark.parametrize("name", ["args.yml", "evaluation.json", "provenance.json"])
def test_refresh_refuses_a_fifo_in_place_of_a_file_at_once(shipped_copy, deadline, name):
    (shipped_copy / "conflict_free" / name).unlink()
    os.mkfifo(shipped_copy / "conflict_free" / name)
    with deadline(10):
        code, err = refresh(shipped_copy)
    assert code == 2 and err.count("\n") == 1 and f"{name} is not a regular file" in err, err


def test_zoo_enjoy_refuses_in_one_line_without_trust_checkpoint(capsys):
    from cadqn_sb3.training import zoo

    with pytest.raises(SystemExit) as stop:
        zoo.main(["enjoy", "--algo", "dqn", "--env", cadqn_sb3.CONFLICT_ENV_ID, "-f", "logs", "--no-render"])
    err = capsys.readouterr().err
    assert (
        stop.value.code == 2 and err.count("\n") == 1 and "unsafe on untrusted folders" in err and "--trust-checkpoint" in err
    )


def small_trace(**changes):
    from cadqn_sb3.runtime.trace import Trace

    n = changes.pop("n", 2)
    values = dict(
        t=np.array([0.0, 0.1]),
        robots=np.ones((2, n, 2)),
        headings=np.zeros((2, n)),
        alive=np.ones((2, n), bool),
        hale=np.ones((2, 2)),
        area=np.array([10.0, 10.0]),
        swarm_radius=5.0,
        targets=np.ones((1, 2)),
        need=np.ones((2, 1), np.int64),
        initial_need=np.ones(1, np.int64),
    )
    values.update(changes)
    return Trace(**values)


@pytest.mark.parametrize("field", ["robots", "headings", "hale", "targets"])
def test_a_trace_with_non_finite_values_is_refused_by_the_reader_and_by_containment(tmp_path, field):
    from cadqn_sb3.runtime.trace import containment, load_trace, save_trace

    trace = small_trace()
    getattr(trace, field).flat[0] = np.nan
    with pytest.raises(ValueError, match=f"^containment: {field}: expected finite values"):
        containment(trace)
    path = save_trace(trace, tmp_path / "t.npz")
    with pytest.raises(ValueError, match=f"t.npz: {field}: expected finite values"):
        load_trace(path)


def test_a_trace_of_30000_robots_is_refused_by_containment_in_one_line_not_a_memory_error(tmp_path):
    from cadqn_sb3.runtime.trace import containment, load_trace, save_trace

    trace = small_trace(n=30_000)
    with pytest.raises(ValueError, match=r"^containment: robots: a trace holds at most 100 robots .*, got 30000$"):
        containment(trace)
    with pytest.raises(ValueError, match="at most 100 robots"):
        load_trace(save_trace(trace, tmp_path / "t.npz"))


def test_an_npz_member_declaring_more_than_it_holds_is_refused_before_it_is_read(tmp_path):
    """A 200-byte member whose .npy header declares 58 TiB (the trial that ended in MemoryError)."""
    import io
    import zipfile

    from cadqn_sb3.runtime.trace import load_trace, save_trace

    path = save_trace(small_trace(), tmp_path / "t.npz")
    header = io.BytesIO()
    np.lib.format.write_array_header_1_0(header, {"descr": "<f8", "fortran_order": False, "shape": (2, 2**41, 2)})
    with zipfile.ZipFile(path) as src, zipfile.ZipFile(tmp_path / "bad.npz", "w") as dst:
        for name in src.namelist():
            dst.writestr(name, header.getvalue() + b"\0" * 64 if name == "robots.npy" else src.read(name))
    with pytest.raises(
        ValueError, match=r"robots: its header declares shape \(2, 2199023255552, 2\) of float64, more data than"
    ):
        load_trace(tmp_path / "bad.npz")


def test_an_npz_declaring_more_bytes_than_allowed_is_refused_before_any_member_is_read(tmp_path):
    from cadqn_sb3.runtime.trace import save_trace
    from cadqn_sb3.safe_files import UnsafeFileError, read_npz

    path = save_trace(small_trace(n=50), tmp_path / "t.npz")
    with pytest.raises(UnsafeFileError, match=r"declares \d+ bytes of arrays, more than the 1000 allowed"):
        read_npz(path, 1000)


@pytest.mark.parametrize("kind", ["fifo", "dev-zero"])
def test_load_trace_refuses_what_is_not_a_regular_file_at_once(tmp_path, deadline, kind):
    from cadqn_sb3.runtime.trace import load_trace

    path = tmp_path / "t.npz"
    os.mkfifo(path) if kind == "fifo" else path.symlink_to("/dev/zero")
    with deadline(5), pytest.raises(ValueError, match=r"t\.npz is not a regular file"):
        load_trace(path)
