"""The ``cadqn`` subcommands by name: the summary ``cadqn --help`` lists for each, known
without importing its module (``cadqn_sb3.cli.<name>``, imported only when chosen)."""

#: Subcommand -> its one-line summary, in the order ``--help`` lists them.
SUMMARIES = {
    "evaluate": "score a checkpoint (SB3 .zip or exported policy .safetensors) on random game instances",
    "export": "turn an SB3 .zip checkpoint into a portable policy (.safetensors, optionally .onnx)",
    "games": "render an episode of each training game (solver teammates, shortest-path walker)",
    "mission": "run one swarm search-and-neutralise mission with the exported CA-DQN policies",
    "study": "regenerate one of the paper's studies (CSV + PNG), resumable",
}
