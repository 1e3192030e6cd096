"""A small 1D CNN on the synchronous residual (PyTorch, CPU), wrapped as a scikit-learn estimator.

Input: recordings × angles, the tachometer-aligned synchronous residual of
:mod:`gearbench.bench.signals_input` (``input_kind = "tsa"``).  The signal is periodic in the
pinion angle, so every convolution pads circularly; a global max and mean pool make the score
insensitive to where along the revolution the pattern sits.

    conv(1→c, 9) → ReLU → maxpool 2 → conv(c→2c, 9) → ReLU → maxpool 2 → conv(2c→2c, 9) → ReLU
    → [global max, global mean] → linear(4c → 1)

Training: Adam, binary cross-entropy (detection) or L1 loss on depth in mm (regression), inputs
scaled by the training set's standard deviation, at most ``epochs`` epochs.  With validation data
(``fit(X, y, X_val, y_val)``, as the benchmark runner passes them) training stops early: after
every epoch the validation loss (the same loss) is computed, training stops when it has not
improved for ``patience`` epochs, and the weights of the best epoch are restored
(``best_epoch_``, ``val_loss_curve_``).  Without validation data every epoch runs and the last
weights are kept.  The benchmark's declared search (:mod:`baselines.registry`) is channels ×
learning rate, chosen on the validation units by the runner.

Deterministic: torch's deterministic algorithms, one thread, generator and weights seeded with
``random_state``.  torch is imported lazily (``pip install 'gearbench[deep]'``).
"""

from __future__ import annotations

import numpy as np
from sklearn.base import BaseEstimator, ClassifierMixin, RegressorMixin
from sklearn.utils.validation import check_is_fitted, validate_data

from ._targets import binary_classes


def _torch():
    try:
        import torch
    except ModuleNotFoundError as exc:  # pragma: no cover
        raise ModuleNotFoundError("the CNN baseline needs PyTorch: pip install 'gearbench[deep]' "
                                  "(torch==2.13.0)") from exc
    return torch


_MIN_LENGTH = 64


def _net(channels: int):
    torch = _torch()
    nn = torch.nn

    class Net(nn.Module):
        def __init__(self):
            super().__init__()
            c = channels
            kw = {"kernel_size": 9, "padding": 4, "padding_mode": "circular"}
            self.body = nn.Sequential(nn.Conv1d(1, c, **kw), nn.ReLU(), nn.MaxPool1d(2),
                                      nn.Conv1d(c, 2 * c, **kw), nn.ReLU(), nn.MaxPool1d(2),
                                      nn.Conv1d(2 * c, 2 * c, **kw), nn.ReLU())
            self.head = nn.Linear(4 * c, 1)

        def forward(self, x):
            if x.shape[1] < _MIN_LENGTH:  # tile the period: circular padding needs a long enough signal
                x = x.repeat(1, -(-_MIN_LENGTH // x.shape[1]))
            h = self.body(x.unsqueeze(1))
            return self.head(torch.cat([h.amax(dim=2), h.mean(dim=2)], dim=1)).squeeze(1)

    return Net()


class _CNNBase(BaseEstimator):
    input_kind = "tsa"

    def __init__(self, channels=8, epochs=30, patience=4, batch_size=64, learning_rate=3e-3, weight_decay=1e-4,
                 random_state=0):
        self.channels = channels
        self.epochs = epochs
        self.patience = patience
        self.batch_size = batch_size
        self.learning_rate = learning_rate
        self.weight_decay = weight_decay
        self.random_state = random_state

    def _check_params(self):
        for name in ("channels", "epochs", "patience", "batch_size"):
            val = getattr(self, name)
            if not isinstance(val, (int, np.integer)) or val < 1:
                raise ValueError(f"{name} = {val!r} must be an integer >= 1")
        if not self.learning_rate > 0:
            raise ValueError(f"learning_rate = {self.learning_rate!r} must be > 0")

    def _fit(self, X, y, loss_name, X_val=None, y_val=None):
        torch = _torch()
        self._check_params()
        torch.use_deterministic_algorithms(True)
        threads = torch.get_num_threads()
        torch.set_num_threads(1)
        try:
            gen = torch.Generator().manual_seed(int(self.random_state))
            torch.manual_seed(int(self.random_state))
            self.scale_ = float(np.std(X)) or 1.0
            xt = torch.tensor(X / self.scale_, dtype=torch.float32)
            yt = torch.tensor(y, dtype=torch.float32)
            net = _net(self.channels)
            opt = torch.optim.Adam(net.parameters(), lr=self.learning_rate, weight_decay=self.weight_decay)
            loss_fn = torch.nn.BCEWithLogitsLoss() if loss_name == "bce" else torch.nn.L1Loss()
            if X_val is not None:
                xv = torch.tensor(X_val / self.scale_, dtype=torch.float32)
                yv = torch.tensor(y_val, dtype=torch.float32)
            n = xt.shape[0]
            self.loss_curve_, self.val_loss_curve_ = [], []
            best, best_state, since = np.inf, None, 0
            for epoch in range(self.epochs):
                net.train()
                perm = torch.randperm(n, generator=gen)
                total = 0.0
                for i in range(0, n, self.batch_size):
                    idx = perm[i:i + self.batch_size]
                    opt.zero_grad()
                    loss = loss_fn(net(xt[idx]), yt[idx])
                    loss.backward()
                    opt.step()
                    total += loss.item() * idx.numel()
                self.loss_curve_.append(total / n)
                if X_val is None:
                    continue
                net.eval()
                with torch.no_grad():
                    v = float(loss_fn(net(xv), yv))
                self.val_loss_curve_.append(v)
                if v < best:
                    best, since, self.best_epoch_ = v, 0, epoch
                    best_state = {k: t.detach().clone() for k, t in net.state_dict().items()}
                else:
                    since += 1
                    if since >= self.patience:
                        break
            if best_state is not None:
                net.load_state_dict(best_state)
            else:
                self.best_epoch_ = len(self.loss_curve_) - 1
            net.eval()
            self.net_ = net
            self.state_ = {k: v.detach().clone() for k, v in net.state_dict().items()}
        finally:
            torch.set_num_threads(threads)
        return self

    def _validation(self, X_val, y_val):
        if (X_val is None) != (y_val is None):
            raise ValueError("X_val and y_val must be given together")
        if X_val is None:
            return None, None
        X_val = validate_data(self, X_val, reset=False, dtype=np.float32)
        y_val = np.asarray(y_val)
        if y_val.shape != (X_val.shape[0],):
            raise ValueError(f"y_val has shape {y_val.shape}, expected ({X_val.shape[0]},) to match X_val")
        return X_val, y_val

    def __getstate__(self):
        state = dict(self.__dict__)
        state.pop("net_", None)  # the module's class is built lazily; the weights are in state_
        return state

    def _module(self):
        if getattr(self, "net_", None) is None:
            net = _net(self.channels)
            net.load_state_dict(self.state_)
            net.eval()
            self.net_ = net
        return self.net_

    def _forward(self, X):
        torch = _torch()
        check_is_fitted(self, "state_")
        X = validate_data(self, X, reset=False, dtype=np.float32)
        with torch.no_grad():
            return self._module()(torch.tensor(X / self.scale_, dtype=torch.float32)).numpy().astype(float)


class CNNDetector(ClassifierMixin, _CNNBase):
    """Crack detector: score = logit of P(cracked)."""

    task_kinds = ("detect",)

    def fit(self, X, y, X_val=None, y_val=None):
        """Fit on (X, y); ``X_val, y_val`` (optional, both or neither) stop training early."""
        X, y = validate_data(self, X, y, dtype=np.float32)
        self.classes_ = binary_classes(self, y)
        X_val, y_val = self._validation(X_val, y_val)
        if y_val is not None:
            y_val = (y_val == self.classes_[1]).astype(np.float32)
        return self._fit(X, (y == self.classes_[1]).astype(np.float32), "bce", X_val, y_val)

    def __sklearn_tags__(self):
        tags = super().__sklearn_tags__()
        tags.classifier_tags.multi_class = False
        return tags

    def decision_function(self, X):
        return self._forward(X)

    def predict_proba(self, X):
        p = 1.0 / (1.0 + np.exp(-self.decision_function(X)))
        return np.column_stack([1 - p, p])

    def predict(self, X):
        s = self.decision_function(X)
        return self.classes_[(s > 0).astype(int)]


class CNNDepthRegressor(RegressorMixin, _CNNBase):
    """Crack-depth regressor (mm), L1 loss."""

    task_kinds = ("depth",)

    def fit(self, X, y, X_val=None, y_val=None):
        """Fit on (X, y); ``X_val, y_val`` (optional, both or neither) stop training early."""
        X, y = validate_data(self, X, y, dtype=np.float32, y_numeric=True)
        X_val, y_val = self._validation(X_val, y_val)
        if y_val is not None:
            y_val = y_val.astype(np.float32)
        return self._fit(X, np.asarray(y, dtype=np.float32), "l1", X_val, y_val)

    def predict(self, X):
        return self._forward(X)
