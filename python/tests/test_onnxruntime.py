"""ONNX out: every shipped model, exported by `toast-predictor export`, gives in
onnxruntime the built-in engine's outputs.

The exports and the built-in engine's outputs on five inputs each (inside and outside
the training range) come from `predictor/tests/onnx.rs` run with
`TOAST_ONNX_REFERENCE=DIR` (scripts/check-python.sh does, into
target/onnx-reference): DIR/NAME.onnx, NAME.json and NAME.reference.json. Tolerance: that
test's, f32 round-off, `|ort - builtin| <= 1e-5 max(|builtin|, 1)` (LSTMs 2e-5, the
built-in LSTM kernel's polynomial exp); a wrong graph is off by more than 1e-3.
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
    try:
        import onnxruntime as ort
    except ImportError as e:
        need("onnxruntime", str(e))
    name = ref.name.removesuffix(".reference.json")
    # The shipped model's architecture (the export's own JSON says `onnx`).
    arch = json.loads((SHIPPED / (name + ".json")).read_text())["net"]["arch"]
    cases = json.loads(ref.read_text())
    assert len(cases) >= 5
    session = ort.InferenceSession(str(ref.with_name(name + ".onnx")), providers=["CPUExecutionProvider"])
    # One batch: the exported graphs have a symbolic batch dimension.
    x = np.array([c["input"] for c in cases], dtype=np.float32)
    expected = np.array([c["output"] for c in cases], dtype=np.float32)
    (got,) = session.run(None, {session.get_inputs()[0].name: x})
    got = np.asarray(got).reshape(expected.shape)
    worst = float(np.max(np.abs(got - expected) / np.maximum(np.abs(expected), 1.0)))
    bound = RELATIVE.get(arch, DEFAULT)
    print(f"{name} ({arch}): worst relative difference {worst:.2e}, bound {bound:.0e}")
    assert worst <= bound, f"{name}: onnxruntime differs from the built-in engine by {worst:.2e} relative"
