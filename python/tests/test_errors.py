"""Bad input raises ToastError with the command line's one-line message; nothing panics."""

import numpy as np
import pytest

import toast_rt
from toast_rt import ToastError


def raises(match):
    return pytest.raises(ToastError, match=match)


def test_unknown_problems_and_settings():
    with raises(r"^unknown problem `boat` \(known: rover, pdg"):
        toast_rt.Problem("boat")
    with raises("rover has no setting `speed`"):
        toast_rt.Problem("rover", speed=1.0)
    with raises("not a finite number"):
        toast_rt.Problem("rover", r_dist=float("nan"))
    with raises("is not a number"):
        toast_rt.Problem("rover", r_dist="far")
    assert issubclass(ToastError, ValueError)


def test_wrong_lengths_and_shapes(rover):
    theta = rover.sample(0, 1)[0]
    with raises(f"^theta has 3 numbers, rover needs {rover.n_theta}$"):
        rover.cold_start([1.0, 2.0, 3.0])
    with raises("theta must be one-dimensional"):
        rover.cold_start(np.zeros((2, rover.n_theta)))
    with raises(f"w has 5 numbers, rover needs {rover.n_w}"):
        rover.objective(theta, np.zeros(5))
    with raises("controls has 1 numbers"):
        rover.rollout(theta, [0.0])
    w = rover.cold_start(theta)
    with raises("v has 2 numbers"):
        rover.constraints_vjp(theta, w, [0.0, 1.0])
    with raises("lam has"):
        rover.lagrangian(theta, w, np.zeros(3), np.zeros(rover.n_w))
    with raises("grad_w has"):
        rover.rollout_vjp(theta, np.zeros(rover.n_controls), np.zeros(2))
    with pytest.raises((TypeError, ValueError)):
        rover.cold_start("not numbers")


def test_non_finite_theta_is_refused_and_nan_points_do_not_panic(rover):
    theta = rover.sample(0, 1)[0].copy()
    theta[0] = np.nan
    with raises(r"rover: theta\[0\] \(.*\) is NaN, not a finite number"):
        rover.cold_start(theta)
    with raises("is NaN, not a finite number"):
        rover.solve(theta)
    theta = rover.sample(0, 1)[0]
    w = np.full(rover.n_w, np.nan)
    assert np.isnan(rover.objective(theta, w))
    assert np.isnan(rover.lagrangian(theta, w, np.zeros(rover.n_g), np.zeros(rover.n_w)))
    assert rover.rollout(theta, np.full(rover.n_controls, np.nan)).shape == (rover.n_w,)


def test_bad_warm_starts_and_options(rover, solved):
    theta, s = solved[0]
    w = s.w.copy()
    w[4] = np.inf
    with raises(r"warm start: w\[4\] is inf, not a finite number"):
        rover.solve(theta, (w, s.lam, s.nu))
    with raises("warm start: lam has 1 numbers"):
        rover.solve(theta, (s.w, [0.0], s.nu))
    with raises("warm must be a Solution or a tuple"):
        rover.solve(theta, 3)
    with raises("solver option `tol` = -1 is out of range"):
        rover.solve(theta, tol=-1.0)
    with raises("linear solver `ma27` is not available"):
        rover.solve(theta, linear_solver="ma27")
    with raises("IPOPT rejected option `no_such_option`"):
        rover.solve(theta, ipopt={"no_such_option": 1})
    with raises("max_solve_ms"):
        rover.solve(theta, max_solve_ms=0.0)


def test_missing_files(tmp):
    with raises(f"^{tmp}/none.json: cannot read"):
        toast_rt.Model(tmp / "none")
    with raises(str(tmp / "nothing")):
        toast_rt.Dataset(tmp / "nothing")
    (tmp / "bad.json").write_text("{}")
    with raises("not a toast-rt model description"):
        toast_rt.Model(tmp / "bad")


def test_bad_loss_arguments(rover, solved):
    theta, s = solved[0]
    pred, l_star = rover.target(theta, s.w, s.lam, s.nu)
    norm = rover.fit_normalization(theta[None], s.w[None], s.lam[None], s.nu[None])
    with raises("unknown loss `l1`"):
        rover.loss("l1", norm, theta, pred, pred, s.w, l_star)
    with raises(f"pred has 3 numbers, rover needs {rover.n_pred}"):
        rover.loss("mse", norm, theta, [1.0, 2.0, 3.0], pred, s.w, l_star)
    with raises("one row per sample"):
        rover.loss("mse", norm, np.stack([theta, theta]), np.stack([pred, pred]), pred, s.w, l_star)
    with raises("l_unit"):
        rover.loss("lagrangian", norm, theta, pred, pred, s.w, l_star, l_unit=0.0)
    bad = theta.copy()
    bad[1] = np.inf
    with raises("is inf, not a finite number"):
        rover.loss("mse", norm, bad, pred, pred, s.w, l_star)
    # An argument of the wrong type is PyO3's TypeError, naming the argument.
    with pytest.raises(TypeError, match="normalization"):
        rover.loss("mse", "not a normalization", theta, pred, pred, s.w, l_star)
