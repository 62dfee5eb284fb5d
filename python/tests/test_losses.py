"""The five losses: the batch is the trainer's mean of per-sample losses, and the
gradient from Rust is the exact gradient (central differences), for every loss."""

import numpy as np
import pytest

import toast_rt
from toast_rt import BatchLoss
from conftest import rel


@pytest.fixture(scope="module")
def batch(rover, solved):
    theta = np.stack([t for t, _ in solved])
    w = np.stack([s.w for _, s in solved])
    lam = np.stack([s.lam for _, s in solved])
    nu = np.stack([s.nu for _, s in solved])
    norm = rover.fit_normalization(theta, w, lam, nu)
    targets = [rover.target(theta[k], w[k], lam[k], nu[k]) for k in range(len(theta))]
    target_pred = np.stack([t[0] for t in targets])
    l_star = np.array([t[1] for t in targets])
    rng = np.random.default_rng(1)
    pred = target_pred + 0.05 * rng.standard_normal(target_pred.shape) * norm.pred_scale
    return theta, pred, target_pred, w, l_star, norm


def test_targets_are_the_optimum(rover, solved):
    theta, s = solved[0]
    pred, l_star = rover.target(theta, s.w, s.lam, s.nu)
    u, lam, nu = rover.split_prediction(pred)
    assert np.array_equal(lam, s.lam) and np.array_equal(nu, s.nu)
    assert rel(rover.rollout(theta, u), s.w) < 1e-5
    assert abs(l_star - rover.lagrangian(theta, s.w, s.lam, s.nu)) < 1e-12
    clipped, _ = rover.target(theta, s.w, s.lam, s.nu, dual_clip=1e-3)
    assert np.max(np.abs(rover.split_prediction(clipped)[1])) <= 1e-3


@pytest.mark.parametrize("kind", toast_rt.LOSSES)
def test_the_batch_is_the_mean_of_its_samples(rover, batch, kind):
    theta, pred, tp, tw, ls, norm = batch
    loss = BatchLoss(rover, norm, kind, beta_l=0.1, beta_grad=0.01)
    value, grad = loss(theta, pred, tp, tw, ls)
    assert grad.shape == pred.shape
    singles = [loss(theta[k], pred[k], tp[k], tw[k], ls[k]) for k in range(len(theta))]
    assert singles[0][1].shape == (rover.n_pred,)
    b = len(theta)
    assert rel(value, np.mean([v for v, _ in singles])) < 1e-12
    assert rel(grad, np.stack([g for _, g in singles]) / b) < 1e-12
    # A target is its own minimum of the MSE part.
    if kind in ("mse", "primal-mse"):
        zero, _ = loss(theta[0], tp[0], tp[0], tw[0], ls[0])
        assert zero < 1e-9 * value


@pytest.mark.parametrize("kind", toast_rt.LOSSES)
def test_the_gradient_is_exact(rover, batch, kind):
    theta, pred, tp, tw, ls, norm = batch
    loss = BatchLoss(rover, norm, kind, beta_l=0.1, beta_grad=0.01)
    value, grad = loss(theta, pred, tp, tw, ls)
    rng = np.random.default_rng(2)
    # Directions off the multipliers' sign switches and the controls' bounds: scale by
    # the output scale, small.
    d = rng.standard_normal(pred.shape) * norm.pred_scale
    h = 1e-6
    lp, _ = loss(theta, pred + h * d, tp, tw, ls)
    lm, _ = loss(theta, pred - h * d, tp, tw, ls)
    fd = (lp - lm) / (2 * h)
    exact = float(np.sum(grad * d))
    assert abs(fd - exact) <= 1e-5 * max(abs(exact), abs(value), 1e-12), (fd, exact)


def test_the_numpy_function_math(rover, batch):
    """What toast_rt.torch's Function does, without torch: forward is the batch loss,
    backward the Rust gradient scaled by the incoming gradient."""
    theta, pred, tp, tw, ls, norm = batch
    loss = BatchLoss(rover, norm, "lagrangian-mse", beta_l=1e-4)
    value, grad = loss(theta, pred, tp, tw, ls)
    g = BatchLoss.backward(grad, 3.0)
    assert np.array_equal(g, 3.0 * grad)
    # Linearity of the chain rule the backward applies: d(3 L) = 3 dL.
    d = np.random.default_rng(3).standard_normal(pred.shape) * norm.pred_scale
    h = 1e-6
    fd = 3.0 * (loss(theta, pred + h * d, tp, tw, ls)[0] - loss(theta, pred - h * d, tp, tw, ls)[0]) / (2 * h)
    assert abs(fd - float(np.sum(g * d))) <= 1e-5 * abs(fd)


def test_a_model_normalization_measures_a_models_loss():
    m = toast_rt.Model(toast_rt_root() / "models" / "rover-ff-lagrangian-mse")
    p = m.problem()
    norm = m.normalization
    assert norm.pred_scale.shape == (p.n_pred,) and norm.w_scale.shape == (p.n_w,)
    theta = p.sample(0, 1)[0]
    s = p.solve(theta)
    t, w, lam, nu = p.to_frame(theta, s.w, s.lam, s.nu)
    target, l_star = p.target(t, w, lam, nu)
    kind = m.loss["kind"]
    value, _ = p.loss(kind, norm, t, target, target, w, l_star, beta_l=m.loss["beta_l"])
    assert value < 1e-9


def toast_rt_root():
    from conftest import ROOT
    return ROOT
