"""toast-rt from Python (docs/python.md).

The problems of toast-rt's registry with their NLP's functions and exact derivatives,
the five TOAST losses with their exact gradients (the trainer's own code), IPOPT
solves, datasets, models and predictions, as NumPy arrays. Everything refused raises
``ToastError`` (a ``ValueError``) with the one-line message the command line prints.
``toast_rt.torch`` (only with PyTorch installed) has the losses as autograd Functions.
"""

from ._native import (
    Dataset,
    Model,
    Normalization,
    Predictor,
    Problem,
    Solution,
    ToastError,
    __version__,
    problems,
)
from .losses import LOSSES, BatchLoss, TrainingSet

__all__ = [
    "LOSSES",
    "BatchLoss",
    "Dataset",
    "Model",
    "Normalization",
    "Predictor",
    "Problem",
    "Solution",
    "ToastError",
    "TrainingSet",
    "__version__",
    "predict",
    "problems",
]


def predict(model, theta):
    """The warm start ``(w, lam, nu)`` a model (a ``Model`` or its stem) predicts for theta.

    Loads the model each call: keep ``Model(stem).predictor()`` for many predictions.
    """
    if not isinstance(model, Model):
        model = Model(model)
    return model.predictor().predict(theta)
