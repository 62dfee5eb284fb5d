"""The exact derivatives against central differences, and the products' adjoint identities."""

import numpy as np
import pytest

import toast_rt

H = 1e-7


def fd(f, x, d):
    """The central difference of f at x along d, with a step relative to x's largest
    entry: PDG's variables are of order 1e3 and its Lagrangian of 1e5-1e6, where a step
    of 1e-6 leaves the difference to round-off (eps |f| / h ~ 1e-4)."""
    h = H * max(1.0, np.max(np.abs(x)))
    return (f(x + h * d) - f(x - h * d)) / (2 * h)


@pytest.fixture(scope="module", params=toast_rt.problems())
def case(request):
    p = toast_rt.Problem(request.param)
    rng = np.random.default_rng(0)
    theta = p.sample(5, 1)[0]
    w = p.cold_start(theta) + 0.01 * rng.standard_normal(p.n_w)
    lam = rng.standard_normal(p.n_g)
    nu = rng.standard_normal(p.n_w)
    return p, theta, w, lam, nu, rng


def close(a, b, tol=1e-5):
    a, b = np.asarray(a), np.asarray(b)
    assert np.max(np.abs(a - b)) <= tol * max(1.0, np.max(np.abs(b))), (a, b)


def test_objective_gradient(case):
    p, theta, w, lam, nu, rng = case
    d = rng.standard_normal(p.n_w)
    close(p.objective_gradient(theta, w) @ d, fd(lambda x: p.objective(theta, x), w, d))


def test_constraint_products(case):
    p, theta, w, lam, nu, rng = case
    d, v = rng.standard_normal(p.n_w), rng.standard_normal(p.n_g)
    jd = p.constraints_jvp(theta, w, d)
    close(jd, fd(lambda x: p.constraints(theta, x), w, d))
    close(v @ jd, p.constraints_vjp(theta, w, v) @ d, 1e-12)


def test_lagrangian_derivatives(case):
    p, theta, w, lam, nu, rng = case
    dw, dl, dn = p.lagrangian_derivatives(theta, w, lam, nu)
    L = p.lagrangian
    d = rng.standard_normal(p.n_w)
    close(dw @ d, fd(lambda x: L(theta, x, lam, nu), w, d))
    e = rng.standard_normal(p.n_g)
    close(dl @ e, fd(lambda x: L(theta, w, x, nu), lam, e))
    close(dn @ d, fd(lambda x: L(theta, w, lam, x), nu, d))


def test_stationarity_residual_and_hessian_product(case):
    p, theta, w, lam, nu, rng = case
    r = p.lagrangian_gradient(theta, w, lam, nu)
    close(r, p.objective_gradient(theta, w) + p.constraints_vjp(theta, w, lam) + nu, 1e-12)
    v = rng.standard_normal(p.n_w)
    hv = p.hessian_vector_product(theta, w, lam, v)
    zero = np.zeros(p.n_w)
    close(hv, fd(lambda x: p.lagrangian_gradient(theta, x, lam, zero), w, v), 1e-4)


def test_rollout_vjp(case):
    p, theta, w, lam, nu, rng = case
    u = np.concatenate([w[t * (p.nx + p.nu) + p.nx:(t + 1) * (p.nx + p.nu)] for t in range(p.nodes - 1)])
    gw = rng.standard_normal(p.n_w)
    gu = p.rollout_vjp(theta, u, gw)
    d = rng.standard_normal(u.size)
    lo, hi = p.bounds[0], p.bounds[1]
    # Away from the control bounds (the vjp is zero on clipped controls).
    ulo = np.concatenate([lo[t * (p.nx + p.nu) + p.nx:(t + 1) * (p.nx + p.nu)] for t in range(p.nodes - 1)])
    uhi = np.concatenate([hi[t * (p.nx + p.nu) + p.nx:(t + 1) * (p.nx + p.nu)] for t in range(p.nodes - 1)])
    inside = (u - ulo > 1e-3) & (uhi - u > 1e-3)
    assert inside.any(), "every control at a bound: the check would compare nothing"
    d = d * inside
    close(gu @ d, fd(lambda x: gw @ p.rollout(theta, x), u, d))


def test_frames_round_trip(case):
    p, theta, w, lam, nu, rng = case
    t, fw, fl, fn = p.to_frame(theta, w, lam, nu)
    bw, bl, bn = p.from_frame(theta, fw, fl, fn)
    close(bw, w, 1e-12)
    close(bl, lam, 1e-12)
    close(bn, nu, 1e-12)
