"""Checkpoint → portable policy: weights in ``.npz`` plus a JSON header, ONNX optionally.

The result runs without torch or SB3 through :mod:`cadqn_sb3.runtime.policy_runner`;
``cadqn export`` is the command (:mod:`cadqn_sb3.export.export_cli`).
"""

from cadqn_sb3.export.policy_export import ExportedPolicy, export_checkpoint

__all__ = ["ExportedPolicy", "export_checkpoint"]
