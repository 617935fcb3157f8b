"""Switching vector-AR data drawn from the BP-AR-HMM's generative model, with ground truth.

``switching_ar`` draws ``n_modes`` stable AR(1) modes ``A_k = rho_k Q_k`` (``Q_k`` a random
rotation, ``rho_k`` in [0.9, 0.99]), noise ``Sigma = noise^2 I``, a feature vector per demo (each
mode on with probability 0.6, at least two on), and sticky state sequences whose runs last
``min_run`` to ``max_run`` frames; ``y_t = A_{z_t} y_{t-1} + e_t``.
"""

from __future__ import annotations

import numpy as np
from scipy.stats import special_ortho_group

from lfdkit.data.demonstration import TRUTH, Demonstration
from lfdkit.data.mocap6 import labels_to_segments

__all__ = ["switching_ar"]


def switching_ar(n_demos: int = 4, n_steps: int = 300, n_modes: int = 4, d: int = 3,
                 noise: float = 0.1, min_run: int = 30, max_run: int = 80,
                 seed: int = 0) -> tuple[list[Demonstration], dict]:
    """Demos (channel ``joints`` ``(n_steps, d)``, ground truth under ``"truth"``) and a dict
    with ``A (n_modes, d, d)``, ``features (n_demos, n_modes)`` and ``z`` (per demo ``(T,)``)."""
    rng = np.random.default_rng(seed)
    A = np.stack([rng.uniform(0.9, 0.99) * special_ortho_group.rvs(d, random_state=rng)
                  for _ in range(n_modes)]) if d > 1 else rng.uniform(-0.99, 0.99,
                                                                      (n_modes, 1, 1))
    F = rng.random((n_demos, n_modes)) < 0.6
    for i in range(n_demos):
        while F[i].sum() < min(2, n_modes):
            F[i, rng.integers(n_modes)] = True
    demos, zs = [], []
    for i in range(n_demos):
        act = np.flatnonzero(F[i])
        z = np.empty(n_steps, dtype=np.int64)
        t, prev = 0, -1
        while t < n_steps:
            choices = act[act != prev] if len(act) > 1 else act
            k = int(rng.choice(choices))
            n = int(rng.integers(min_run, max_run + 1))
            z[t:t + n] = k
            t += n
            prev = k
        y = np.empty((n_steps, d))
        y[0] = rng.normal(0.0, 1.0, d)
        e = rng.normal(0.0, noise, (n_steps, d))
        for t in range(1, n_steps):
            y[t] = A[z[t]] @ y[t - 1] + e[t]
            if t > 0 and z[t] != z[t - 1]:
                y[t] += rng.normal(0.0, 1.0, d)  # a kick at each switch keeps the motion alive
        demos.append(Demonstration.from_arrays(
            np.arange(n_steps) * 0.1, {"joints": y}, task="switching_ar", seed=seed,
            source="import", annotations={TRUTH: labels_to_segments(z)}, name=f"demo_{i}"))
        zs.append(z)
    return demos, {"A": A, "features": F, "z": zs}
