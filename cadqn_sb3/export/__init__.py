"""Checkpoint → portable policy: one ``.safetensors`` (weights, with the header as its
metadata), ONNX optionally.

The result runs without torch or SB3 through :mod:`cadqn_sb3.portable`;
``cadqn export`` is the command (:mod:`cadqn_sb3.cli.export`).
"""

from cadqn_sb3.export.policy_export import ExportedPolicy, convert_legacy, export_checkpoint

__all__ = ["ExportedPolicy", "convert_legacy", "export_checkpoint"]
