"""The paper's experiments: Table 1 and the generalisation curves, from saved model folders.

:func:`ensure_models` loads ``addition``, ``sort``, ``canon``, ``multi`` and ``max`` from a
root folder, training (and saving) the ones that are missing; :func:`table_1` and
:func:`curves` measure them. Everything is seeded; the same seeds give the same numbers.
"""

from __future__ import annotations

from pathlib import Path

from lfdkit.programs.npi import checkpoint
from lfdkit.programs.npi.experiment import TRAIN_MINUTES, accuracy, train_task
from lfdkit.programs.npi.model import NumpyCore

TABLE_LENGTHS = {"addition": (2, 5, 10, 15, 20), "sort": (2, 5, 10, 15, 20),
                 "canon": (None,), "canon-unseen": (None,), "max": (2, 5, 10, 15, 20)}
SINGLE_MODEL = {"addition": "addition", "sort": "sort", "canon": "canon",
                "canon-unseen": "canon"}  # the single-task model of each task
CURVE_LENGTHS = {"addition": (5, 10, 20, 50, 100, 500, 1000), "sort": (5, 10, 20, 30, 40, 60)}


def ensure_models(root: Path, *, recipes=("addition", "sort", "canon", "multi", "max"),
                  seed: int = 0, train: bool = True, minutes: float | None = None,
                  trainer=None) -> dict:
    """``{recipe: (model, meta)}`` for the recipes found in (or trained into) ``root``.

    ``max`` extends the ``multi`` model when there is one, else the ``sort`` model. Each
    training gets ``minutes`` (default: the recipe's :data:`TRAIN_MINUTES`, else 14).
    """
    def budget(recipe: str) -> float:
        return 60.0 * (minutes if minutes is not None else TRAIN_MINUTES.get(recipe, 14.0))

    trainer = trainer or (lambda recipe, base: train_task(recipe, seed=seed, base=base,
                                                          max_seconds=budget(recipe)))
    models = {}
    for recipe in recipes:
        folder = Path(root) / recipe
        if (folder / checkpoint.META).is_file():
            models[recipe] = checkpoint.load(folder)
            continue
        if not train:
            continue
        base = None
        if recipe == "max":
            src = "multi" if "multi" in models else "sort"
            if src not in models:
                continue
            base, _ = checkpoint.load(Path(root) / src)
            models[recipe] = trainer(recipe, base)
            models[recipe][1]["base"] = src
        else:
            models[recipe] = trainer(recipe, None)
        checkpoint.save(models[recipe][0], folder, models[recipe][1])
    return models


def table_1(models: dict, n: int = 20, seed: int = 1234) -> dict:
    """Per-sequence accuracy (%) of each task for the single, multi and +max models."""
    columns = {"single": None, "multi": models.get("multi"), "+max": models.get("max")}
    out = {}
    for task in TABLE_LENGTHS:
        row = {}
        for col, entry in columns.items():
            if col == "single":
                entry = models.get(SINGLE_MODEL.get(task))
            if entry is None or task not in entry[1].get("tasks", []):
                row[col] = None
                continue
            core = NumpyCore(entry[0])
            accs = [accuracy(core, task, k, n, seed=seed)["accuracy"]
                    for k in TABLE_LENGTHS[task]]
            row[col] = round(100 * sum(accs) / len(accs), 1)
        out[task] = row
    return out


def curves(models: dict, baselines: dict, n: int = 20, seed: int = 1234) -> dict:
    """Accuracy (%) against problem size, NPI (single-task models) and seq2seq."""
    from lfdkit.programs.npi.seq2seq import seq2seq_accuracy

    out = {}
    for task, lengths in CURVE_LENGTHS.items():
        if task not in models:
            continue
        core = NumpyCore(models[task][0])
        out[task] = {"lengths": list(lengths),
                     "npi": [round(100 * accuracy(core, task, k, n, seed=seed)["accuracy"], 1)
                             for k in lengths]}
        if task in baselines:
            out[task]["seq2seq"] = [round(100 * seq2seq_accuracy(baselines[task], k, n,
                                                                seed=seed), 1)
                                    for k in lengths]
    return out


def plot_curves(data: dict, path: Path) -> Path:
    """Write the generalisation curves as a PNG."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, max(len(data), 1), figsize=(5 * max(len(data), 1), 3.6))
    axes = [axes] if len(data) <= 1 else list(axes)
    for ax, (task, d) in zip(axes, data.items(), strict=False):
        for key, style in (("npi", "o-"), ("seq2seq", "s--")):
            if key in d:
                ax.plot(d["lengths"], d[key], style, label=key.upper() if key == "npi"
                        else "seq2seq LSTM")
        ax.set_xscale("log")
        ax.set_ylim(-5, 105)
        ax.set_xlabel("digits" if task == "addition" else "array length")
        ax.set_ylabel("per-sequence accuracy (%)")
        ax.set_title(task)
        ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path
