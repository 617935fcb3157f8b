"""BP-AR-HMM benchmark (issue 8): quality and speed on Mocap6, synthetic recovery, memory,
side by side with the peers that install here.

Targets: Mocap6 Hamming <= 0.30 (best of 5 chains x 1000 iterations); <= 25 ms per iteration on
Mocap6 on one core (CPU time of a chain's process; BLAS limited to one thread); synthetic
switching-AR ARI >= 0.9; peak memory < 1 GB for 100 demos x 2000 steps x 12 dimensions.

    python benchmarks/bench_bparhmm.py [--iters 1000 --chains 5 --workers 2 --data DIR --json]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_DATA = ROOT.parent / "shared" / "data" / "mocap6"


def mocap6_bparhmm(data: Path, iters: int, chains: int, workers: int, seed: int) -> dict:
    from lfdkit.commands.eval_mocap6 import evaluate_mocap6

    return evaluate_mocap6(data, n_iter=iters, n_chains=chains, n_workers=workers, seed=seed)


def mocap6_hmmlearn(data: Path, seed: int) -> dict:
    """hmmlearn's GaussianHMM with 12 states (the true number), same preprocessing."""
    try:
        from hmmlearn.hmm import GaussianHMM
    except ImportError as err:
        return {"error": f"hmmlearn not installed ({err})"}
    import warnings

    from threadpoolctl import threadpool_limits

    from lfdkit.data.mocap6 import load_mocap6
    from lfdkit.segment import metrics
    from lfdkit.segment.bparhmm.preprocess import standardise

    demos = load_mocap6(data)
    series, _ = standardise([d.channels["joints"] for d in demos], smooth=1.0)
    X = np.concatenate(series)
    lengths = [len(s) for s in series]
    best = None
    t0 = time.process_time()
    with threadpool_limits(1), warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for r in range(5):
            m = GaussianHMM(n_components=12, covariance_type="full", n_iter=100,
                            random_state=seed + r).fit(X, lengths)
            ll = m.score(X, lengths)
            if best is None or ll > best[0]:
                best = (ll, m)
    cpu = time.process_time() - t0
    ll, m = best
    pred = m.predict(X, lengths)
    true = np.concatenate([metrics.labels_from_segments(d.truth, len(d)) for d in demos])
    return {"hamming": metrics.hamming(true, pred), "ari": metrics.ari(true, pred),
            "modes": int(len(np.unique(pred))), "loglik": float(ll), "cpu_seconds": cpu,
            "note": "best of 5 EM restarts x 100 iterations, 12 full-covariance states"}


def pyhsmm_status() -> dict:
    try:
        import pyhsmm  # noqa: F401
    except ImportError as err:
        return {"error": f"pyhsmm not importable ({err}); `pip install pyhsmm` fails to build "
                         "(its setup needs 'future'; its Cython extensions predate NumPy 2), so "
                         "no side-by-side run"}
    return {"error": "pyhsmm importable but not wired into this benchmark"}


def synthetic(iters: int, seed: int) -> dict:
    from lfdkit.segment import metrics
    from lfdkit.segment.bparhmm import BPARHMM
    from lfdkit.segment.bparhmm.synthetic import switching_ar

    demos, truth = switching_ar(n_demos=5, n_steps=400, n_modes=5, d=4, seed=seed)
    m = BPARHMM(n_iter=iters, smooth=0.0, random_state=seed).fit(demos)
    return {"ari": metrics.ari(truth["z"], m.labels_),
            "hamming": metrics.hamming(truth["z"], m.labels_), "modes": m.n_modes_,
            "true_modes": 5, "cpu_ms_per_iter": 1000 * m.cpu_seconds_per_iter_}


_MEMORY_CHILD = """
import resource, sys, time
import numpy as np
from lfdkit.data import Demonstration
from lfdkit.segment.bparhmm import BPARHMM
from lfdkit.segment.bparhmm.synthetic import switching_ar
n_demos, n_steps, d, iters = map(int, sys.argv[1:5])
demos, _ = switching_ar(n_demos=n_demos, n_steps=n_steps, n_modes=8, d=d, seed=0,
                        min_run=50, max_run=300)
t0 = time.process_time()
m = BPARHMM(n_iter=iters, random_state=0).fit(demos)
cpu = time.process_time() - t0
print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0, cpu / iters, m.n_modes_)
"""


def memory(n_demos: int, n_steps: int, d: int, iters: int) -> dict:
    out = subprocess.run([sys.executable, "-c", _MEMORY_CHILD, str(n_demos), str(n_steps),
                          str(d), str(iters)], capture_output=True, text=True, check=False)
    if out.returncode != 0:
        return {"error": out.stderr.strip()[-500:]}
    mb, spi, k = out.stdout.split()
    return {"peak_mb": float(mb), "cpu_s_per_iter": float(spi), "modes": int(k),
            "demos": n_demos, "steps": n_steps, "dims": d, "iters": iters}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", type=Path, default=DEFAULT_DATA)
    ap.add_argument("--iters", type=int, default=1000)
    ap.add_argument("--chains", type=int, default=5)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--synthetic-iters", type=int, default=300)
    ap.add_argument("--memory-iters", type=int, default=3)
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args(argv)
    res: dict = {"config": {"iters": a.iters, "chains": a.chains, "workers": a.workers,
                            "seed": a.seed, "cpus": os.cpu_count()}}
    if a.data.is_dir():
        res["mocap6"] = mocap6_bparhmm(a.data, a.iters, a.chains, a.workers, a.seed)
        res["mocap6_hmmlearn"] = mocap6_hmmlearn(a.data, a.seed)
    else:
        res["mocap6"] = {"skipped": f"Mocap6 data not found at {a.data} (pass --data DIR)"}
    res["pyhsmm"] = pyhsmm_status()
    res["synthetic"] = synthetic(a.synthetic_iters, a.seed)
    res["memory"] = memory(100, 2000, 12, a.memory_iters)
    mo, sy, me = res["mocap6"], res["synthetic"], res["memory"]
    res["targets"] = {
        "mocap6_hamming<=0.30": None if "hamming" not in mo else mo["hamming"] <= 0.30,
        "mocap6_ms_per_iter<=25": None if "hamming" not in mo
        else 1000 * mo["cpu_seconds_per_iter"] <= 25.0,
        "synthetic_ari>=0.9": sy["ari"] >= 0.9,
        "memory<1GB": None if "peak_mb" not in me else me["peak_mb"] < 1024.0,
    }
    if a.json:
        print(json.dumps(res, indent=1))
        return 0
    print(f"BP-AR-HMM benchmark ({a.chains} chains x {a.iters} iterations, {a.workers} workers, "
          f"seed {a.seed}, {os.cpu_count()} CPUs)")
    print(f"{'case':<34}{'Hamming':>9}{'ARI':>7}{'modes':>7}{'log-lik':>11}{'ms/iter':>10}")
    if "hamming" in mo:
        print(f"{'Mocap6 bparhmm (best chain)':<34}{mo['hamming']:>9.3f}{mo['ari']:>7.3f}"
              f"{mo['modes']:>7d}{mo['loglik']:>11.1f}{1000 * mo['cpu_seconds_per_iter']:>10.1f}")
        hl = res["mocap6_hmmlearn"]
        if "hamming" in hl:
            print(f"{'Mocap6 hmmlearn GaussianHMM(12)':<34}{hl['hamming']:>9.3f}{hl['ari']:>7.3f}"
                  f"{hl['modes']:>7d}{hl['loglik']:>11.1f}{'-':>10}")
        else:
            print(f"{'Mocap6 hmmlearn':<34}  {hl['error']}")
        print(f"{'Mocap6 pyhsmm':<34}  {res['pyhsmm']['error']}")
        print(f"  chain scores {[round(s, 1) for s in mo['chain_scores']]}, kept chain "
              f"{mo['chain']}; chain Hamming (sampled z) "
              f"{[round(h, 3) for h in mo['chain_hamming']]}")
        print(f"  wall {mo['wall_seconds']:.1f} s "
              f"({1000 * mo['seconds_per_iter']:.1f} ms/iter wall per chain)")
    else:
        print(f"Mocap6: {mo['skipped']}")
    print(f"{'synthetic switching AR (5 modes)':<34}{sy['hamming']:>9.3f}{sy['ari']:>7.3f}"
          f"{sy['modes']:>7d}{'':>11}{sy['cpu_ms_per_iter']:>10.1f}")
    if "peak_mb" in me:
        print(f"memory, 100 demos x 2000 steps x 12 dims: peak {me['peak_mb']:.0f} MB, "
              f"{me['cpu_s_per_iter']:.2f} s CPU/iteration, {me['modes']} modes after "
              f"{me['iters']} iterations")
    else:
        print(f"memory: {me['error']}")
    print("targets: " + ", ".join(f"{k} {'met' if v else 'MISSED' if v is False else 'n/a'}"
                                  for k, v in res["targets"].items()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
