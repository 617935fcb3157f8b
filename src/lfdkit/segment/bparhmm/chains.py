"""Several MCMC chains, serially or in worker processes, with identical results either way.

Chain ``c`` of a run seeded ``s`` draws from ``SeedSequence(s).spawn(n_chains)[c]``: its numbers
depend on the seed and its index only, never on which process runs it or in what order. Each
chain limits BLAS to one thread (its matrices are small; oversubscribed BLAS threads slow such
samplers down by orders of magnitude).
"""

from __future__ import annotations

import contextlib
import multiprocessing as mp
import os
import queue as queue_mod
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor

import numpy as np

from lfdkit.segment.bparhmm.sampler import ChainResult, Data, SamplerConfig, run_chain

__all__ = ["chain_seeds", "run_chains"]

Progress = Callable[[int, int, float, int], None]
"""``progress(chain, iteration, loglik, n_modes)``."""


def chain_seeds(random_state: int | None, n_chains: int) -> list[np.random.SeedSequence]:
    """The seed of each chain (module docstring)."""
    return np.random.SeedSequence(random_state).spawn(n_chains)


def _one(data: Data, cfg: SamplerConfig, seed: np.random.SeedSequence, index: int,
         q: object | None, every: int) -> ChainResult:
    from threadpoolctl import threadpool_limits

    cb = None
    if q is not None:
        def cb(it: int, ll: float, k: int) -> None:
            if it % every == every - 1 or it == cfg.n_iter - 1:
                q.put((index, it, ll, k))  # type: ignore[attr-defined]
    with threadpool_limits(1):
        return run_chain(data, cfg, seed, cb)


def run_chains(data: Data, cfg: SamplerConfig, seeds: list[np.random.SeedSequence],
               n_workers: int = 1, progress: Progress | None = None) -> list[ChainResult]:
    """Run one chain per seed on ``n_workers`` processes (1 = in this process)."""
    if n_workers <= 1 or len(seeds) == 1:
        out = []
        for c, s in enumerate(seeds):
            def cb(it: int, ll: float, k: int, c: int = c) -> None:
                if progress is not None:
                    progress(c, it, ll, k)
            from threadpoolctl import threadpool_limits

            with threadpool_limits(1):
                out.append(run_chain(data, cfg, s, cb))
        return out
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    os.environ.setdefault("MKL_NUM_THREADS", "1")
    ctx = mp.get_context("spawn")
    with contextlib.ExitStack() as stack:
        q = None
        if progress is not None:
            q = stack.enter_context(ctx.Manager()).Queue()
        with ProcessPoolExecutor(max_workers=min(n_workers, len(seeds)), mp_context=ctx) as ex:
            futs = [ex.submit(_one, data, cfg, s, c, q, 5) for c, s in enumerate(seeds)]
            while q is not None and not all(f.done() for f in futs):
                try:
                    c, it, ll, k = q.get(timeout=0.2)
                    progress(c, it, ll, k)
                except queue_mod.Empty:
                    pass
            results = [f.result() for f in futs]
            while q is not None:
                try:
                    c, it, ll, k = q.get_nowait()
                    progress(c, it, ll, k)
                except queue_mod.Empty:
                    break
    return results
