#!/usr/bin/env python3
"""Runs the exported ONNX networks through onnxruntime against the built-in engine.

Optional (not part of CI yet). Reads DIR/NAME.onnx and DIR/NAME.reference.json (the
inputs and the built-in engine's outputs, written by the export test) and prints, per
network, the worst |onnxruntime - builtin| / max(|builtin|, 1); exit 1 if any exceeds
1e-6 (the tolerance of predictor/tests/onnx.rs), 2 on bad usage. One batch per file:
the exported graphs have a symbolic batch dimension.

    python3 -m venv .venv-onnx && .venv-onnx/bin/pip install onnxruntime numpy
    TOAST_ONNX_REFERENCE=$PWD/out/onnx cargo test -p toast-predictor --test onnx
    .venv-onnx/bin/python scripts/onnx-check.py out/onnx
"""

import json
import pathlib
import sys

TOLERANCE = 1e-6
FLOOR = 1.0


def main() -> int:
    if len(sys.argv) != 2:
        print("usage: scripts/onnx-check.py DIR", file=sys.stderr)
        return 2
    try:
        import numpy as np
        import onnxruntime as ort
    except ImportError as e:
        print(f"onnx-check: {e} (pip install onnxruntime numpy in a venv)", file=sys.stderr)
        return 2
    refs = sorted(pathlib.Path(sys.argv[1]).glob("*.reference.json"))
    if not refs:
        print(f"onnx-check: no *.reference.json in {sys.argv[1]}", file=sys.stderr)
        return 2
    failed = 0
    for ref in refs:
        name = ref.name.removesuffix(".reference.json")
        cases = json.loads(ref.read_text())
        session = ort.InferenceSession(str(ref.with_name(name + ".onnx")), providers=["CPUExecutionProvider"])
        x = np.array([c["input"] for c in cases], dtype=np.float32)
        expected = np.array([c["output"] for c in cases], dtype=np.float32)
        (got,) = session.run(None, {session.get_inputs()[0].name: x})
        got = got.reshape(expected.shape)
        worst = float(np.max(np.abs(got - expected) / np.maximum(np.abs(expected), FLOOR)))
        ok = worst <= TOLERANCE
        failed += not ok
        print(f"{name}: {len(cases)} inputs, worst relative difference {worst:.2e} {'ok' if ok else 'FAIL'}")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
