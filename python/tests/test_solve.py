"""solve: cold and warm, its options, and the same iterations and optimum as `toast-solver solve`."""

import json
import subprocess

import numpy as np

import toast_rt
from conftest import binary, rel


def test_cold_then_warm_from_its_own_solution(rover, solved):
    theta, s = solved[0]
    assert s.status == "Solve_Succeeded" and s.iterations > 5
    assert s.violation < 1e-6
    again = rover.solve(theta, s)
    assert again.success and again.iterations <= 1
    also = rover.solve(theta, (s.w, s.lam, s.nu))
    assert also.iterations == again.iterations
    assert json.loads(s.to_json())["iterations"] == s.iterations


def test_options_reach_ipopt(rover, solved):
    theta, _ = solved[0]
    s = rover.solve(theta, max_iter=2)
    assert s.status == "Maximum_Iterations_Exceeded" and s.iterations == 2
    assert rover.solve(theta, ipopt={"mu_strategy": "adaptive", "bound_push": 0.01}).success
    m = rover.solve(theta, linear_solver="mumps")
    assert m.success


def test_the_same_as_toast_solver_solve(tmp, rover, solved):
    exe = binary("toast-solver")
    for k, (theta, s) in enumerate(solved[:3]):
        inst = tmp / f"i{k}.json"
        inst.write_text(json.dumps({"problem": "rover", "theta": list(theta), "r_dist": 0.075}))
        cli = json.loads(subprocess.run([exe, "solve", "--instance", str(inst)], check=True,
                                        capture_output=True, text=True).stdout)
        assert cli["iterations"] == s.iterations
        assert cli["status"] == s.status
        assert rel(s.cost, cli["cost"]) < 1e-12
        assert rel(s.w, cli["w"]) < 1e-9
        # Warm, from a perturbed start.
        w = s.w + 1e-3
        sol = tmp / f"s{k}.json"
        sol.write_text(json.dumps({"status": "Solve_Succeeded", "cost": 0.0, "iterations": 0, "solve_time_s": 0.0,
                                   "w": list(w), "lambda": list(s.lam), "nu": list(s.nu)}))
        cli = json.loads(subprocess.run([exe, "solve", "--instance", str(inst), "--warm", str(sol)], check=True,
                                        capture_output=True, text=True).stdout)
        mine = rover.solve(theta, (w, s.lam, s.nu))
        assert cli["iterations"] == mine.iterations
        assert rel(mine.cost, cli["cost"]) < 1e-12


def test_every_problem_solves_from_its_cold_start():
    for name in toast_rt.problems():
        p = toast_rt.Problem(name)
        solved = [p.solve(t).success for t in p.sample(2, 4)]
        assert any(solved), name
