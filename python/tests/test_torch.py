"""toast_rt.torch: the losses as autograd Functions (skipped without PyTorch)."""

import numpy as np
import pytest

torch = pytest.importorskip("torch")

import toast_rt  # noqa: E402
from toast_rt import BatchLoss  # noqa: E402
from toast_rt.torch import ToastLoss, prediction_from_outputs, toast_loss  # noqa: E402
from test_losses import batch  # noqa: E402,F401


@pytest.mark.parametrize("kind", toast_rt.LOSSES)
def test_the_function_is_the_trainers_batch_loss(rover, batch, kind):  # noqa: F811
    theta, pred, tp, tw, ls, norm = batch
    loss = BatchLoss(rover, norm, kind, beta_l=0.1, beta_grad=0.01)
    value, grad = loss(theta, pred, tp, tw, ls)
    p = torch.tensor(pred, dtype=torch.float64, requires_grad=True)
    out = toast_loss(p, loss, theta, tp, tw, ls)
    (2.0 * out).backward()
    assert abs(out.item() - value) <= 1e-9 * abs(value)
    assert np.max(np.abs(p.grad.numpy() - 2.0 * grad)) <= 1e-9 * np.max(np.abs(grad))
    m = ToastLoss(loss)
    assert abs(m(p, theta, tp, tw, ls).item() - value) <= 1e-9 * abs(value)


def test_outputs_map_to_predictions_as_the_engine_maps_them():
    from conftest import ROOT
    m = toast_rt.Model(ROOT / "models" / "rover-ff-lagrangian-mse")
    p = m.problem()
    theta = p.sample(3, 1)[0]
    pr = m.predictor(repair=0, floor_duals=False)
    y = torch.tensor(pr.network_outputs(theta), dtype=torch.float64)[None]
    pred = prediction_from_outputs(y, p, m.normalization, m.dual_feasible)[0].numpy()
    u, lam, nu = p.split_prediction(pred)
    w, lam2, nu2 = pr.predict(theta)
    t, fw, fl, fn = p.to_frame(theta, w, lam2, nu2)
    assert np.max(np.abs(fl - lam)) <= 1e-5 * max(1.0, np.max(np.abs(lam)))
