"""The five TOAST losses over a batch, in NumPy: what ``toast_rt.torch`` wraps.

The numbers come from Rust (``Problem.loss``, the trainer's own batch loss: the mean of
the per-sample losses and the exact gradient of that mean with respect to the raw
prediction vectors). This module adds no math: it holds a loss's settings, and turns a
dataset into training targets the way ``toast-predictor train`` does (its solved
training records, optionally in the canonical frame, the normalization fit on them).
"""

from __future__ import annotations

from typing import Optional, Tuple

import numpy as np

LOSSES = ("mse", "primal-mse", "lagrangian", "lagrangian-grad", "lagrangian-mse")


class BatchLoss:
    """One of the five losses with its weights, for one problem and normalization.

    ``loss(theta, pred, target_pred, target_w, l_star)`` returns ``(value, grad)``:
    the batch's mean loss and its gradient with respect to ``pred`` (same shape).
    """

    def __init__(self, problem, normalization, kind: str = "lagrangian-mse", beta_l: float = 0.1,
                 beta_grad: float = 0.01, l_unit: float = 1.0):
        if kind not in LOSSES:
            # The Rust side refuses it too, with the same message; failing here is earlier.
            from ._native import ToastError
            raise ToastError(f"unknown loss `{kind}` (known: {', '.join(LOSSES)})")
        self.problem = problem
        self.normalization = normalization
        self.kind = kind
        self.beta_l = float(beta_l)
        self.beta_grad = float(beta_grad)
        self.l_unit = float(l_unit)

    def __repr__(self) -> str:
        return (f"BatchLoss({self.problem.name!r}, {self.kind!r}, beta_l={self.beta_l}, "
                f"beta_grad={self.beta_grad}, l_unit={self.l_unit})")

    def __call__(self, theta, pred, target_pred, target_w, l_star) -> Tuple[float, np.ndarray]:
        return self.problem.loss(self.kind, self.normalization, theta, pred, target_pred, target_w,
                                 l_star, beta_l=self.beta_l, beta_grad=self.beta_grad,
                                 l_unit=self.l_unit)

    @staticmethod
    def backward(grad: np.ndarray, grad_output) -> np.ndarray:
        """The gradient of ``grad_output * loss`` with respect to ``pred``: the chain rule
        an autograd Function's backward applies to the Rust gradient."""
        return np.asarray(grad_output, dtype=np.float64) * grad


class TrainingSet:
    """A dataset's solved records as the trainer sees them.

    Rows ``theta`` (the world's), ``theta_net`` (in the network's frame when ``frame``),
    ``theta_norm`` (the network's float32 input), and the targets ``target_pred``,
    ``target_w`` and ``l_star`` (``Problem.target``), for the records ``rows`` (default:
    the solved training split). ``normalization`` is fit on these rows unless given
    (give the training set's to a validation or test set).
    """

    def __init__(self, dataset, problem=None, rows=None, frame: bool = True,
                 dual_clip: Optional[float] = None, normalization=None):
        problem = problem if problem is not None else dataset.problem()
        if rows is None:
            rows = dataset.solved_split()[0]
        rows = np.asarray(rows, dtype=np.int64)
        theta, w, lam, nu = dataset.theta[rows], dataset.w[rows], dataset.lam[rows], dataset.nu[rows]
        net = np.empty_like(theta)
        if frame:
            for k in range(len(rows)):
                net[k], w[k], lam[k], nu[k] = problem.to_frame(theta[k], w[k], lam[k], nu[k])
        else:
            net[:] = theta
        if normalization is None:
            normalization = problem.fit_normalization(net, w, lam, nu, dual_clip=dual_clip)
        self.problem = problem
        self.rows = rows
        self.frame = frame
        self.dual_clip = dual_clip
        self.normalization = normalization
        self.theta = theta
        self.theta_net = net
        self.theta_norm = np.stack([normalization.theta(t) for t in net]) if len(rows) else \
            np.zeros((0, problem.n_theta), dtype=np.float32)
        self.target_pred = np.zeros((len(rows), problem.n_pred))
        self.target_w = w
        self.l_star = np.zeros(len(rows))
        for k in range(len(rows)):
            self.target_pred[k], self.l_star[k] = problem.target(net[k], w[k], lam[k], nu[k],
                                                                 dual_clip=dual_clip)

    def __len__(self) -> int:
        return len(self.rows)

    def batch(self, idx):
        """``(theta_net, target_pred, target_w, l_star)`` of the rows ``idx``: a loss's
        arguments besides the prediction."""
        return self.theta_net[idx], self.target_pred[idx], self.target_w[idx], self.l_star[idx]
