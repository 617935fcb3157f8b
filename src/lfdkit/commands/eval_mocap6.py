"""``lfdkit evaluate mocap6 --data DIR``: the BP-AR-HMM on the Mocap6 benchmark (Fox et al. 2009).

Reports the normalised Hamming distance after Hungarian matching of modes to the 12 true
behaviours, the adjusted Rand index, boundary F1 (within 5 frames = 0.5 s), the modes found, the
kept chain's log-likelihood and the seconds per iteration.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import typer

from lfdkit.commands.evaluate import evaluate_app


def evaluate_mocap6(directory: str | os.PathLike, *, n_iter: int = 1000, n_chains: int = 5,
                    n_workers: int = 1, seed: int = 0, verbose: bool = False,
                    **params: Any) -> dict[str, Any]:
    """Fit :class:`~lfdkit.segment.bparhmm.BPARHMM` on Mocap6 and score it (module docstring)."""
    from lfdkit.data.mocap6 import load_mocap6
    from lfdkit.segment import metrics
    from lfdkit.segment.bparhmm import BPARHMM

    demos = load_mocap6(directory)
    model = BPARHMM(n_iter=n_iter, n_chains=n_chains, n_workers=n_workers, random_state=seed,
                    verbose=verbose, **params).fit(demos)
    true = [metrics.labels_from_segments(d.truth, len(d)) for d in demos]
    s = metrics.summary(true, model.labels_, tol=5)
    per_chain = [metrics.hamming(true, lab) for lab in model.chain_labels_]
    return {"hamming": s["hamming"], "ari": s["ari"], "boundary_f1": s["boundary_f1"],
            "modes": model.n_modes_, "true_behaviours": s["n_true_labels"],
            "loglik": model.loglik_, "score": model.score_, "chain": model.chain_,
            "chain_scores": model.chain_scores_, "chain_hamming": per_chain,
            "seconds_per_iter": model.seconds_per_iter_,
            "cpu_seconds_per_iter": model.cpu_seconds_per_iter_,
            "wall_seconds": model.wall_seconds_, "n_iter": n_iter, "n_chains": n_chains,
            "n_workers": n_workers, "seed": seed}


@evaluate_app.command("mocap6")
def mocap6(
    data: Path = typer.Option(..., "--data", help="Directory of the Mocap6 .dat files."),
    iters: int = typer.Option(1000, "--iters", help="MCMC iterations per chain."),
    chains: int = typer.Option(5, "--chains", help="Chains; the best-scoring one is kept."),
    workers: int = typer.Option(1, "--workers", help="Worker processes."),
    seed: int = typer.Option(0, "--seed"),
    as_json: bool = typer.Option(False, "--json", help="Print JSON."),
) -> None:
    """BP-AR-HMM on Mocap6: Hamming distance, ARI, modes, log-likelihood, seconds/iteration."""
    r = evaluate_mocap6(data, n_iter=iters, n_chains=chains, n_workers=workers, seed=seed,
                        verbose=not as_json)
    if as_json:
        typer.echo(json.dumps(r, indent=1))
        return
    typer.echo(f"Mocap6 ({r['n_chains']} chains x {r['n_iter']} iterations, seed {r['seed']}): "
               f"Hamming {r['hamming']:.3f}, ARI {r['ari']:.3f}, boundary F1 "
               f"{r['boundary_f1']:.3f}, {r['modes']} modes ({r['true_behaviours']} true), "
               f"log-lik {r['loglik']:.1f}, {1000 * r['seconds_per_iter']:.1f} ms/iteration "
               f"({1000 * r['cpu_seconds_per_iter']:.1f} ms CPU)")


def register(app: typer.Typer) -> None:
    """The command is added to the ``evaluate`` group on import."""
