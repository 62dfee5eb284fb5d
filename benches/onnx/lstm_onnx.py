#!/usr/bin/env python3
"""ONNX Runtime on the rover LSTM, for comparison with toast-rt's real-time inference.

Builds the network from the same weights (three ONNX `LSTM` nodes with theta repeated at
every step, then the linear head), checks its output against toast-rt's for one input,
and times single-threaded batch-1 inference (ONNX Runtime is the usual way to deploy a
trained network). Writes nothing.

    taskset -c 0 target/release/inference-latency --export /tmp/onnx
    taskset -c 0 python3 benches/onnx/lstm_onnx.py /tmp/onnx [--samples 5000]

Needs `pip install onnxruntime onnx safetensors numpy`.
"""
import argparse
import json
import time

import numpy as np
import onnx
import onnxruntime as ort
from onnx import TensorProto, helper, numpy_helper
from safetensors.numpy import load_file


def reorder(w, h):
    """PyTorch gate order (i, f, g, o) to ONNX's (i, o, f, c)."""
    i, f, g, o = (w[k * h:(k + 1) * h] for k in range(4))
    return np.concatenate([i, o, f, g])


def build(weights, steps, hidden, layers, width, inputs):
    nodes, inits = [], []
    # theta [1, inputs] -> sequence [steps, 1, inputs]
    inits.append(numpy_helper.from_array(np.array([steps, 1, 1], dtype=np.int64), "repeats"))
    nodes.append(helper.make_node("Unsqueeze", ["theta", "axis0"], ["theta_seq1"]))
    inits.append(numpy_helper.from_array(np.array([0], dtype=np.int64), "axis0"))
    nodes.append(helper.make_node("Tile", ["theta_seq1", "repeats"], ["x0"]))
    x = "x0"
    for k in range(layers):
        w_ih = reorder(weights[f"lstm.l{k}.w_ih"], hidden)[None]
        w_hh = reorder(weights[f"lstm.l{k}.w_hh"], hidden)[None]
        b = reorder(weights[f"lstm.l{k}.bias"], hidden)
        bias = np.concatenate([b, np.zeros_like(b)])[None]
        for name, arr in ((f"W{k}", w_ih), (f"R{k}", w_hh), (f"B{k}", bias)):
            inits.append(numpy_helper.from_array(arr.astype(np.float32), name))
        nodes.append(helper.make_node("LSTM", [x, f"W{k}", f"R{k}", f"B{k}"], [f"Y{k}"], hidden_size=hidden))
        # Y: [steps, 1 direction, 1 batch, hidden] -> [steps, 1, hidden]
        nodes.append(helper.make_node("Squeeze", [f"Y{k}", "axis1"], [f"h{k}"]))
        x = f"h{k}"
    inits.append(numpy_helper.from_array(np.array([1], dtype=np.int64), "axis1"))
    inits.append(numpy_helper.from_array(weights["lstm.head.weight"].T.astype(np.float32), "head_w"))
    inits.append(numpy_helper.from_array(weights["lstm.head.bias"].astype(np.float32), "head_b"))
    nodes.append(helper.make_node("MatMul", [x, "head_w"], ["hw"]))
    nodes.append(helper.make_node("Add", ["hw", "head_b"], ["out"]))  # [steps, 1, width]
    graph = helper.make_graph(
        nodes, "rover_lstm",
        [helper.make_tensor_value_info("theta", TensorProto.FLOAT, [1, inputs])],
        [helper.make_tensor_value_info("out", TensorProto.FLOAT, [steps, 1, width])],
        inits,
    )
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 17)])
    onnx.checker.check_model(model)
    return model


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("dir", help="the --export directory of inference-latency")
    ap.add_argument("--samples", type=int, default=5000)
    a = ap.parse_args()
    io = json.load(open(f"{a.dir}/lstm-io.json"))
    weights = load_file(f"{a.dir}/lstm.safetensors")
    x = np.array(io["input"], dtype=np.float32)[None]
    model = build(weights, io["steps"], io["hidden"], io["layers"], io["width"], x.shape[1])
    so = ort.SessionOptions()
    so.intra_op_num_threads = 1
    so.inter_op_num_threads = 1
    so.graph_optimization_level = ort.GraphOptimizationLevel.ORT_ENABLE_ALL
    sess = ort.InferenceSession(model.SerializeToString(), so, providers=["CPUExecutionProvider"])
    y = sess.run(["out"], {"theta": x})[0][:, 0, :].reshape(-1)
    err = float(np.abs(y - np.array(io["output"], dtype=np.float32)).max())
    for _ in range(100):
        sess.run(["out"], {"theta": x})
    times = np.empty(a.samples)
    for i in range(a.samples):
        t = time.perf_counter()
        sess.run(["out"], {"theta": x})
        times[i] = time.perf_counter() - t
    q = np.percentile(times * 1e6, [50, 90, 99, 99.9])
    print(f"ONNX Runtime {ort.__version__}, 1 thread, rover LSTM 3x128, forward only (no rollout); "
          f"max |difference| to toast-rt {err:.1e}")
    print(f"p50 {q[0]:.1f} us  p90 {q[1]:.1f} us  p99 {q[2]:.1f} us  p99.9 {q[3]:.1f} us  max {times.max()*1e6:.1f} us")


if __name__ == "__main__":
    main()
