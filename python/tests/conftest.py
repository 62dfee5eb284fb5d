"""Shared fixtures: the checkout's paths, the release binaries (scripts/setup.sh), and a
few solved rover instances."""

import os
import pathlib
import shutil

import numpy as np
import pytest

import toast_rt

ROOT = pathlib.Path(__file__).resolve().parents[2]


def binary(name):
    """A toast-rt binary of this checkout (`TOAST_BIN` or target/release), or a skip."""
    d = pathlib.Path(os.environ.get("TOAST_BIN", ROOT / "target" / "release"))
    path = d / name
    if not path.is_file():
        # CI (scripts/check-python.sh) has them: there a missing one is a failure.
        if os.environ.get("TOAST_REQUIRE_BIN") == "1":
            pytest.fail(f"{path} is not built (scripts/setup.sh builds it)")
        pytest.skip(f"{path} is not built (scripts/setup.sh builds it)")
    return str(path)


@pytest.fixture(scope="session")
def rover():
    return toast_rt.Problem("rover")


@pytest.fixture(scope="session")
def solved(rover):
    """(theta, solution) of the first solved rover draws of seed 7."""
    out = []
    for theta in rover.sample(7, 12):
        s = rover.solve(theta)
        if s.success:
            out.append((theta, s))
        if len(out) == 4:
            break
    assert len(out) == 4
    return out


@pytest.fixture()
def tmp(tmp_path):
    yield tmp_path
    shutil.rmtree(tmp_path, ignore_errors=True)


def rel(a, b):
    a, b = np.asarray(a, float), np.asarray(b, float)
    return float(np.max(np.abs(a - b)) / max(np.max(np.abs(b)), 1e-300))
