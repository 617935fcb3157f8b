"""NPI benchmark: training time, generalisation and inference speed against the targets.

Loads the models under ``build/npi`` (``lfdkit npi train ... -o build/npi/<task>``), training
the missing ones first (each within the 15-minute budget), then prints one line per target:

    python benchmarks/bench_npi.py [--models build/npi] [-n 10]

Training time is what the model's own training took (stored in its npi.json, on the machine
that trained it); speed is measured here, single-threaded.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--models", type=Path, default=Path("build/npi"))
    parser.add_argument("-n", type=int, default=10, help="problems per length")
    parser.add_argument("--no-train", action="store_true")
    args = parser.parse_args(argv)

    import torch

    from lfdkit.programs.npi.experiment import accuracy
    from lfdkit.programs.npi.model import NumpyCore
    from lfdkit.programs.npi.report import ensure_models

    torch.set_num_threads(1)
    models = ensure_models(args.models, recipes=("addition", "sort", "canon", "max"),
                           train=not args.no_train)
    rows = []

    def line(metric, value, target, ok):
        rows.append(ok)
        print(f"{metric:<44} {value:>12}   target {target:<10} {'ok' if ok else 'MISSED'}")

    steps = seconds = cpu = 0.0
    for recipe, name in (("addition", "addition"), ("sort", "sort"), ("canon", "canon"),
                         ("max", "max")):
        if recipe not in models:
            print(f"{recipe}: no model (train it with `lfdkit npi train {recipe}`)")
            continue
        model, meta = models[recipe]
        secs = meta["train"]["seconds"]
        line(f"{recipe}: training time", f"{secs:.0f} s", "< 900 s", secs < 900)
        core = NumpyCore(model)
        if name == "addition":
            checks = [("1-20", range(1, 21), max(1, args.n // 2), 1.0),
                      ("100", [100], args.n, 1.0), ("500", [500], args.n, 1.0),
                      ("1000", [1000], args.n, 1.0)]
        elif name == "sort":
            checks = [("2-20", range(2, 21), max(1, args.n // 2), 1.0),
                      ("60", [60], args.n, 0.9)]
        elif name == "canon":  # random poses of seen and of unseen cars
            checks = [("any (seen cars)", [None], 20 * args.n, 0.89, "canon"),
                      ("any (unseen cars)", [None], 20 * args.n, 0.88, "canon-unseen")]
        else:
            checks = [("2-20", range(2, 21), max(1, args.n // 2), 1.0)]
        for label, lengths, n, target, *task in checks:
            task = task[0] if task else name
            results = [accuracy(core, task, k, n) for k in lengths]
            acc = sum(r["accuracy"] * r["n"] for r in results) / sum(r["n"] for r in results)
            steps += sum(r["steps"] for r in results)
            seconds += sum(r["seconds"] for r in results)
            cpu += sum(r["cpu_seconds"] for r in results)
            total = sum(r["n"] for r in results)
            what = "pose" if name == "canon" else "length"
            line(f"{name}: accuracy at {what} {label} ({total})", f"{100 * acc:.1f}%",
                 f">= {100 * target:.0f}%", acc >= target)
        base_dir = args.models / str(meta.get("base"))
        if name == "max" and (base_dir / "npi.json").is_file():
            from lfdkit.programs.npi import checkpoint

            before = NumpyCore(checkpoint.load(base_dir)[0])  # the model MAX was added to
            for old in (t for t in meta["tasks"] if t != "max"):
                sizes, n = ((None,), 5 * args.n) if old.startswith("canon") else ((5, 20), args.n)
                after = [accuracy(core, old, k, n)["accuracy"] for k in sizes]
                ref = [accuracy(before, old, k, n)["accuracy"] for k in sizes]
                drop = 100 * (sum(ref) - sum(after)) / len(sizes)
                line(f"{old} after adding MAX: drop vs {base_dir.name}", f"{drop:.1f} pt",
                     "<= 1 pt", drop <= 1.0)
    if seconds:
        rate = steps / seconds
        line("inference speed, wall clock (runs above)", f"{rate:,.0f} steps/s", ">= 1000",
             rate >= 1000)
        print(f"{'inference speed per CPU second':<44} {steps / max(cpu, 1e-9):>8,.0f} steps/s"
              f"   (this process's CPU time; the cores are shared)")
    return 0 if all(rows) else 1


if __name__ == "__main__":
    sys.exit(main())
