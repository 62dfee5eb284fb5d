"""ONNX out: every shipped model, exported by `toast-predictor export`, gives in
onnxruntime the built-in engine's outputs.

The exports and the built-in engine's outputs on five inputs each (inside and outside
the training range) come from `predictor/tests/onnx.rs` run with
`TOAST_ONNX_REFERENCE=DIR` (scripts/check-python.sh does, into
target/onnx-reference): DIR/NAME.onnx, NAME.json and NAME.reference.json. Tolerance: that
test's, f32 round-off, `|ort - builtin| <= 1e-5 max(|builtin|, 1)` (LSTMs 2e-5: the limit of
f32 itself over the 60-step recurrence: against a float64 forward of the same graph,
below, both engines are equally far off); a wrong graph is off by more than 1e-3.
"""

import json
import os
import pathlib

import numpy as np
import pytest

RELATIVE = {"lstm": 2e-5}
DEFAULT = 1e-5
SHIPPED = pathlib.Path(__file__).resolve().parents[2] / "models"


def references():
    d = os.environ.get("TOAST_ONNX_REFERENCE")
    if not d:
        return []
    return sorted(pathlib.Path(d).glob("*.reference.json"))


def shipped_arch(ref):
    """The shipped model's architecture (the export's own JSON says `onnx`)."""
    name = ref.name.removesuffix(".reference.json")
    return json.loads((SHIPPED / (name + ".json")).read_text())["net"]["arch"]


def onnxruntime_outputs(ref, theta):
    """The export of `ref` run by onnxruntime on the batch `theta` (the exported graphs
    have a symbolic batch dimension), float32 as it computes."""
    try:
        import onnxruntime as ort
    except ImportError as e:
        need("onnxruntime", str(e))
    onnx_file = ref.with_name(ref.name.removesuffix(".reference.json") + ".onnx")
    session = ort.InferenceSession(str(onnx_file), providers=["CPUExecutionProvider"])
    (got,) = session.run(None, {session.get_inputs()[0].name: theta})
    return np.asarray(got)


def need(what, why):
    # scripts/check-python.sh sets TOAST_REQUIRE_ONNXRUNTIME: there a missing piece fails.
    if os.environ.get("TOAST_REQUIRE_ONNXRUNTIME") == "1":
        pytest.fail(f"{what}: {why}")
    pytest.skip(f"{what}: {why} (scripts/check-python.sh runs it)")


def test_every_shipped_model_has_a_reference():
    refs = references()
    if not refs:
        need("TOAST_ONNX_REFERENCE", "no *.reference.json (run predictor/tests/onnx.rs with it)")
    names = {r.name.removesuffix(".reference.json") for r in refs}
    shipped = {p.stem for p in SHIPPED.glob("*.json")}
    assert shipped <= names, f"not exported: {sorted(shipped - names)}"


@pytest.mark.parametrize("ref", references(), ids=lambda r: r.name.removesuffix(".reference.json"))
def test_onnxruntime_gives_the_builtin_outputs(ref):
    name = ref.name.removesuffix(".reference.json")
    arch = shipped_arch(ref)
    cases = json.loads(ref.read_text())
    assert len(cases) >= 5
    x = np.array([c["input"] for c in cases], dtype=np.float32)
    expected = np.array([c["output"] for c in cases], dtype=np.float32)
    got = onnxruntime_outputs(ref, x).reshape(expected.shape)
    worst = float(np.max(np.abs(got - expected) / np.maximum(np.abs(expected), 1.0)))
    bound = RELATIVE.get(arch, DEFAULT)
    print(f"{name} ({arch}): worst relative difference {worst:.2e}, bound {bound:.0e}")
    assert worst <= bound, f"{name}: onnxruntime differs from the built-in engine by {worst:.2e} relative"


def lstm_forward_f64(path, theta):
    """The exported LSTM graph (theta repeated at every step, ONNX `LSTM` layers with gates
    i, o, f, c, the head on every step) evaluated in float64 from its initializers."""
    try:
        import onnx
        from onnx import numpy_helper
    except ImportError as e:
        need("onnx", str(e))
    w = {i.name: numpy_helper.to_array(i).astype(np.float64) for i in onnx.load(str(path)).graph.initializer}

    def sigmoid(z):
        return 1.0 / (1.0 + np.exp(-z))

    x = (w["lstm.steps"][None, :, :] @ theta[:, None, :]).transpose(1, 0, 2)  # steps, batch, n_theta
    layer = 0
    while f"lstm.l{layer}.W" in w:
        wx, wh, b = w[f"lstm.l{layer}.W"][0], w[f"lstm.l{layer}.R"][0], w[f"lstm.l{layer}.B"][0]
        n = wh.shape[1]
        h, c, ys = np.zeros((x.shape[1], n)), np.zeros((x.shape[1], n)), []
        for t in range(x.shape[0]):
            g = x[t] @ wx.T + h @ wh.T + b[: 4 * n] + b[4 * n :]
            i, o, f, cc = (g[:, k * n : (k + 1) * n] for k in range(4))
            c = sigmoid(f) * c + sigmoid(i) * np.tanh(cc)
            h = sigmoid(o) * np.tanh(c)
            ys.append(h)
        x, layer = np.stack(ys), layer + 1
    y = x.transpose(1, 0, 2) @ w["lstm.head.weight_t"] + w["lstm.head.bias"]
    return y.reshape(theta.shape[0], -1)


LSTM_REFERENCES = [r for r in references() if shipped_arch(r) == "lstm"]


@pytest.mark.parametrize("ref", LSTM_REFERENCES, ids=lambda r: r.name.removesuffix(".reference.json"))
def test_builtin_lstm_is_as_close_to_exact_arithmetic_as_onnxruntime(ref):
    """Where the two f32 engines differ by more than 1e-6, the cause is f32 itself: against
    the float64 forward both are equally far off (the built-in kernel's polynomial `exp`
    adds nothing that onnxruntime's own kernels do not)."""
    name = ref.name.removesuffix(".reference.json")
    cases = json.loads(ref.read_text())
    theta = np.array([c["input"] for c in cases], dtype=np.float32)
    builtin = np.array([c["output"] for c in cases], dtype=np.float64)
    exact = lstm_forward_f64(ref.with_name(name + ".onnx"), theta.astype(np.float64))
    got = onnxruntime_outputs(ref, theta).astype(np.float64).reshape(exact.shape)

    def off(a):
        return float(np.max(np.abs(a - exact) / np.maximum(np.abs(exact), 1.0)))

    print(f"{name}: from float64, built-in {off(builtin):.2e}, onnxruntime {off(got):.2e}")
    # The float64 forward is the exported graph: a wrong gate order is off by more than 1e-2.
    assert off(got) <= 1e-4, f"{name}: the float64 forward is not the exported graph ({off(got):.2e})"
    assert off(builtin) <= max(1e-6, 1.5 * off(got)), f"{name}: the built-in engine is {off(builtin):.2e} from float64, onnxruntime {off(got):.2e}"
