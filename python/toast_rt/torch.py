"""The five TOAST losses as ``torch.autograd.Function``s (needs PyTorch).

Forward and backward run in Rust, in float64, outside the graph: the forward returns
the batch's mean loss (``toast_rt.BatchLoss``, the trainer's own batch loss) and keeps
its exact gradient with respect to the prediction; the backward scales that gradient by
the incoming one. Predictions of any floating dtype and device are accepted (the
gradient comes back in the prediction's dtype and device).
"""

from __future__ import annotations

import numpy as np
import torch as _torch

from .losses import BatchLoss

__all__ = ["ToastLossFunction", "ToastLoss", "toast_loss", "prediction_from_outputs"]


class ToastLossFunction(_torch.autograd.Function):
    """``ToastLossFunction.apply(pred, loss, theta, target_pred, target_w, l_star)``."""

    @staticmethod
    def forward(ctx, pred, loss, theta, target_pred, target_w, l_star):  # noqa: D401
        p = pred.detach().to("cpu", _torch.float64).numpy()
        value, grad = loss(_np(theta), p, _np(target_pred), _np(target_w), _np(l_star))
        ctx.save_for_backward(_torch.from_numpy(np.ascontiguousarray(grad)).to(pred.device, pred.dtype))
        return pred.new_tensor(value)

    @staticmethod
    def backward(ctx, grad_output):
        (grad,) = ctx.saved_tensors
        return grad_output * grad, None, None, None, None, None


def _np(x):
    if isinstance(x, _torch.Tensor):
        return x.detach().to("cpu", _torch.float64).numpy()
    return np.asarray(x, dtype=np.float64)


def toast_loss(pred, loss: BatchLoss, theta, target_pred, target_w, l_star):
    """The batch's mean loss as a tensor whose backward is the exact gradient from Rust."""
    return ToastLossFunction.apply(pred, loss, theta, target_pred, target_w, l_star)


class ToastLoss(_torch.nn.Module):
    """``ToastLoss(BatchLoss(...))(pred, theta, target_pred, target_w, l_star)``."""

    def __init__(self, loss: BatchLoss):
        super().__init__()
        self.loss = loss

    def forward(self, pred, theta, target_pred, target_w, l_star):
        return toast_loss(pred, self.loss, theta, target_pred, target_w, l_star)


def prediction_from_outputs(y, problem, normalization, dual_feasible: bool = True):
    """The raw prediction vectors from a network's outputs ``y`` (``[batch, steps * width]``, one plan),
    as the trainer maps them: ``pred_mean + pred_scale * y[:, slot] / 2``, then, when
    ``dual_feasible``, ``free * p + s * relu(s * p)`` with ``s`` the problem's dual signs."""
    slot = _torch.as_tensor(problem.slot.astype(np.int64), device=y.device)
    mean = _torch.as_tensor(normalization.pred_mean, dtype=y.dtype, device=y.device)
    half = _torch.as_tensor(0.5 * normalization.pred_scale, dtype=y.dtype, device=y.device)
    p = y.reshape(y.shape[0], -1).index_select(1, slot) * half + mean
    if not dual_feasible:
        return p
    s = _torch.as_tensor(problem.dual_signs, dtype=y.dtype, device=y.device)
    free = (s == 0).to(y.dtype)
    return p * free + _torch.relu(p * s) * s
