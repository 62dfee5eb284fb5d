"""Sizes, names, sampling, cold start and rollout of every registered problem."""

import json
import subprocess

import numpy as np
import pytest

import toast_rt
from conftest import binary


def test_the_registry_lists_the_built_in_problems():
    assert toast_rt.problems()[:2] == ["rover", "pdg"]
    assert "rendezvous" in toast_rt.problems()


@pytest.mark.parametrize("name", toast_rt.problems())
def test_sizes_and_names_agree(name):
    p = toast_rt.Problem(name)
    assert p.name == name
    assert p.n_w == p.nodes * p.nx + (p.nodes - 1) * p.nu
    assert p.n_controls == (p.nodes - 1) * p.nu
    assert p.n_pred == p.n_controls + p.n_g + p.n_w
    assert len(p.theta_names) == p.n_theta
    assert len(p.state_names) == p.nx and len(p.control_names) == p.nu
    steps, width = p.output_shape
    assert p.slot.shape == (p.n_pred,) and p.slot.max() < steps * width
    wl, wu, gl, gu = p.bounds
    assert wl.shape == wu.shape == (p.n_w,) and gl.shape == gu.shape == (p.n_g,)
    assert np.all(wl <= wu) and np.all(gl <= gu)
    theta = p.sample(3, 5)
    assert theta.shape == (5, p.n_theta)
    assert np.array_equal(theta, p.sample(3, 5))
    assert np.array_equal(theta[2:], p.sample(3, 3, first=2))
    w = p.cold_start(theta[0])
    assert w.shape == (p.n_w,) and np.all(np.isfinite(w))
    assert np.isfinite(p.objective(theta[0], w))
    assert p.constraints(theta[0], w).shape == (p.n_g,)


def test_the_sizes_are_those_toast_solver_problems_prints():
    out = subprocess.run([binary("toast-solver"), "problems"], check=True, capture_output=True, text=True).stdout
    lines = out.splitlines()
    for name in toast_rt.problems():
        p = toast_rt.Problem(name)
        # The problem's line (what it is), then its sizes.
        at = next(k for k, line in enumerate(lines) if line.startswith(f"{name}: "))
        sizes = f"  nx {p.nx}, nu {p.nu}, N {p.nodes}; theta {p.n_theta}, w {p.n_w}, g {p.n_g}"
        assert lines[at + 1] == sizes, (lines[at:at + 2], sizes)


def test_sample_draws_what_toast_solver_sample_writes(tmp):
    subprocess.run([binary("toast-solver"), "sample", "--problem", "rover", "--count", "3", "--seed", "11",
                    "--out", str(tmp)], check=True, capture_output=True)
    theta = toast_rt.Problem("rover").sample(11, 3)
    for i in range(3):
        f = json.load(open(tmp / f"rover-s11-{i:05d}.json"))
        assert np.array_equal(np.array(f["theta"]), theta[i])
        assert f["r_dist"] == 0.075


def test_settings_are_taken_and_checked():
    p = toast_rt.Problem("rover", r_dist=0.1)
    assert p.settings == {"r_dist": 0.1}
    assert toast_rt.Problem("rover").settings == {"r_dist": 0.075}


def test_the_rollout_starts_at_the_initial_state_and_keeps_the_controls(rover):
    theta = rover.sample(1, 1)[0]
    w = rover.cold_start(theta)
    u = np.concatenate([w[t * (rover.nx + rover.nu) + rover.nx:(t + 1) * (rover.nx + rover.nu)]
                        for t in range(rover.nodes - 1)])
    r = rover.rollout(theta, u)
    assert r.shape == (rover.n_w,)
    # The dynamics rows of a rollout are met.
    g = rover.constraints(theta, r)
    name, first, rows = rover.blocks[0][:3]
    assert np.max(np.abs(g[first:first + rows])) < 1e-9, name
