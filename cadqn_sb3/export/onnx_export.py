"""The CA-DQN network as ONNX (the second portable format), run with onnxruntime.

The model is the network body alone: input ``network_input`` ``(batch, input_size)``
float32 (what :func:`cadqn_sb3.core.observation.network_input` builds), output
``q_values`` ``(batch, 5)``, the raw network output; masking is the caller's.
"""

import io
import warnings

import numpy as np

INPUT_NAME = "network_input"
OUTPUT_NAME = "q_values"
OPSET = 17


def onnx_model(body, input_size: int) -> bytes:
    """Serialized ONNX model of the torch module ``body`` with a dynamic batch axis."""
    import torch as th

    buffer = io.BytesIO()
    with warnings.catch_warnings():
        # The TorchScript exporter needs no onnxscript; torch deprecates it noisily.
        warnings.simplefilter("ignore", DeprecationWarning)
        th.onnx.export(
            body,
            (th.zeros(1, input_size),),
            buffer,
            dynamo=False,
            input_names=[INPUT_NAME],
            output_names=[OUTPUT_NAME],
            dynamic_axes={INPUT_NAME: {0: "batch"}, OUTPUT_NAME: {0: "batch"}},
            opset_version=OPSET,
        )
    return buffer.getvalue()


def onnx_session(model: bytes):
    """An onnxruntime CPU session for the serialized ``model``."""
    import onnxruntime as ort

    options = ort.SessionOptions()
    options.intra_op_num_threads = 1
    return ort.InferenceSession(model, options, providers=["CPUExecutionProvider"])


def run_onnx(model: bytes, inputs: np.ndarray) -> np.ndarray:
    """The output of the serialized ``model`` on ``inputs`` ``(k, input_size)``."""
    return onnx_session(model).run([OUTPUT_NAME], {INPUT_NAME: np.asarray(inputs, dtype=np.float32)})[0]
