"""Learning an NPI from execution traces (Reed & de Freitas 2016, Sec. 3.2).

Every call of every trace is one training sequence (each starts from ``h = 0``), so batches
are made of calls ("per-call batching"). The loss of a step is the binary cross-entropy of the
stop bit plus, on steps that call something, the cross-entropy of the next program (softmax
over ``M_key . k``) and of each of its three arguments.

Adaptive curriculum (the paper's Sec. 4.1): the program of each batch row is drawn with
probability ``softmax(err / (temperature * max err))`` over the programs' current step error
rates (scaled by the largest, so a program at 2% error still stands out from those at 0%),
re-estimated every ``eval_every`` iterations on a sample of their calls; a call of that program
is then drawn uniformly.

New programs with a frozen core (Sec. 4.5): :func:`freeze_except` leaves only the named rows of
``M_prog`` and ``M_key`` trainable; the gradient of every other row and parameter is zero, so
Adam leaves them bit-for-bit unchanged.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import torch
from torch import nn

from lfdkit.programs.npi.model import NPI
from lfdkit.programs.npi.trace import ACT, Trace


@dataclass
class CallSet:
    """All calls of a list of traces, stored flat (one row per step); calls grouped by program.

    Per call: ``domain``, ``prog`` (n_calls,), ``args`` (n_calls, 3), ``start`` and ``length``
    (n_calls,) into the step arrays. Per step: ``obs`` (n_steps, F_max) uint8 (symbols or
    pixels) and the targets ``end`` (n_steps,), ``next_prog`` (n_steps,), ``next_args``
    (n_steps, 3).
    """

    domain: list[str]
    prog: np.ndarray
    args: np.ndarray
    start: np.ndarray
    length: np.ndarray
    obs: np.ndarray
    end: np.ndarray
    next_prog: np.ndarray
    next_args: np.ndarray
    by_program: dict[int, np.ndarray] = field(default_factory=dict)

    @classmethod
    def from_traces(cls, traces: list[Trace], programs: list[str],
                    distinct: bool = True) -> CallSet:
        """The calls of ``traces``; with ``distinct``, each different call once.

        Many calls repeat exactly (a COMPSWAP of the same digits in the same pointer
        context, an LGOTO of the same car from the same view): keeping one of each makes a
        program's batches and checks cover its rare contexts as often as its common ones.
        """
        index = {name: j for j, name in enumerate(programs)}
        seen: set = set()

        def qualify(domain: str, name: str) -> int:
            return index[name if name == ACT else f"{domain}/{name}"]

        domains, prog, args, length = [], [], [], []
        obs, end, next_prog, next_args = [], [], [], []
        for tr in traces:
            for call in tr.calls:
                if distinct:
                    key = (tr.domain, call.program, call.args,
                           b"".join(np.asarray(st.obs).tobytes() for st in call.steps),
                           tuple((st.end, st.prog, st.args) for st in call.steps))
                    if key in seen:
                        continue
                    seen.add(key)
                domains.append(tr.domain)
                prog.append(qualify(tr.domain, call.program))
                args.append(call.args)
                length.append(len(call.steps))
                for step in call.steps:
                    obs.append(step.obs)
                    end.append(step.end)
                    next_prog.append(0 if step.end else qualify(tr.domain, step.prog))
                    next_args.append(step.args)
        f_max = max(len(o) for o in obs)
        obs_arr = np.zeros((len(obs), f_max), dtype=np.uint8)
        for i, o in enumerate(obs):
            obs_arr[i, : len(o)] = o
        length_arr = np.array(length, dtype=np.int64)
        prog_arr = np.array(prog, dtype=np.int64)
        out = cls(domains, prog_arr, np.array(args, dtype=np.int64).reshape(-1, 3),
                  np.concatenate([[0], np.cumsum(length_arr)[:-1]]), length_arr, obs_arr,
                  np.array(end, dtype=np.float32), np.array(next_prog, dtype=np.int64),
                  np.array(next_args, dtype=np.int64).reshape(-1, 3))
        out.by_program = {int(p): np.flatnonzero(prog_arr == p) for p in np.unique(prog_arr)}
        return out

    def batch(self, rows: np.ndarray) -> dict:
        """Padded tensors of the calls ``rows``: ``obs`` (B, T, F), targets (B, T[, 3])."""
        lens = self.length[rows]
        t = int(lens.max())
        valid = np.arange(t)[None, :] < lens[:, None]
        idx = np.where(valid, self.start[rows, None] + np.arange(t)[None, :], 0)
        return {"domain": [self.domain[i] for i in rows],
                "prog": torch.from_numpy(self.prog[rows]),
                "args": torch.from_numpy(self.args[rows]),
                "obs": torch.from_numpy(self.obs[idx].astype(np.int64)),
                "valid": torch.from_numpy(valid),
                "lengths": torch.from_numpy(lens),
                "end": torch.from_numpy(np.where(valid, self.end[idx], 0.0).astype(np.float32)),
                "next_prog": torch.from_numpy(self.next_prog[idx]),
                "next_args": torch.from_numpy(self.next_args[idx])}


def step_losses(model: NPI, b: dict, guard: list[int] | None = None, margin: float = 2.0):
    """Per-step loss (B, T) and per-step correctness (B, T) of a teacher-forced batch.

    ``guard`` (optional): programs whose keys must not capture these calls; a step that
    calls another program also pays ``max(0, z_guard - z_target + margin)``, ``z`` the
    key logits (used on old calls replayed while new programs are learned).
    """
    end, logits, arg_logits = model(b["domain"], b["prog"], b["args"], b["obs"], b["lengths"])
    call = 1.0 - b["end"]
    bce = nn.functional.binary_cross_entropy_with_logits(end, b["end"], reduction="none")
    tgt = torch.where(b["valid"], b["next_prog"], torch.zeros_like(b["next_prog"]))
    logp = torch.log_softmax(logits, -1).clamp_min(-1e4)
    ce_prog = -logp.gather(-1, tgt[..., None])[..., 0]
    ce_args = nn.functional.cross_entropy(arg_logits.flatten(0, 2), b["next_args"].flatten(),
                                          reduction="none").view_as(b["next_args"]).sum(-1)
    loss = bce + call * (ce_prog + ce_args)
    if guard:
        z_tgt = logits.gather(-1, tgt[..., None])[..., 0].clamp_min(-1e4)
        hinge = torch.relu(logits[..., guard].max(-1).values - z_tgt + margin)
        loss = loss + call * hinge
    with torch.no_grad():
        ok_end = (end > 0) == (b["end"] > 0.5)
        ok_call = (logits.argmax(-1) == tgt) & (arg_logits.argmax(-1) == b["next_args"]).all(-1)
        ok = ok_end & (ok_call | (b["end"] > 0.5))
    return loss, ok


def freeze_except(model: NPI, rows: list[int], key_rows: list[int] | None = None) -> None:
    """Train only rows ``rows`` of M_prog and ``rows + key_rows`` of M_key; freeze the rest.

    ``key_rows`` are old programs whose keys were never learned: a top-level program such as
    BUBBLESORT is never called in its own traces, so its key is still the random initial one,
    which a frozen ``f_prog`` need not be able to reach when MAX must call it.
    """
    for p in model.parameters():
        p.requires_grad_(False)
    n = len(model.config.programs)
    for p, trained in ((model.m_prog, rows), (model.m_key, list(rows) + list(key_rows or []))):
        keep = torch.zeros(n, 1)
        keep[trained] = 1.0
        p.requires_grad_(True)
        p.register_hook(lambda g, keep=keep: g * keep)


def called_programs(data: CallSet) -> set[int]:
    """Programs that some step of ``data`` calls (whose keys training on it learns)."""
    return {int(p) for p in np.unique(data.next_prog[data.end < 0.5])}


@dataclass
class TrainLog:
    """What training did: iterations, seconds, and per-program step error at each check."""

    iterations: int = 0
    seconds: float = 0.0
    history: list = field(default_factory=list)

    def last_errors(self) -> dict[str, float]:
        return self.history[-1]["errors"] if self.history else {}


def program_errors(model: NPI, data: CallSet, rng: np.random.Generator,
                   per_program: int = 4096) -> dict[int, float]:
    """Teacher-forced step error rate of each program on up to ``per_program`` of its calls."""
    errs = {}
    with torch.no_grad():
        for p, rows in data.by_program.items():
            pick = rows if len(rows) <= per_program else rng.choice(rows, per_program, False)
            b = data.batch(pick)
            _, ok = step_losses(model, b)
            errs[p] = float(1.0 - ok[b["valid"]].float().mean())
    return errs


def fit(model: NPI, data: CallSet, *, iterations: int = 20000, batch_size: int = 64,
        lr: float = 1e-3, seed: int = 0, eval_every: int = 100, temperature: float = 0.5,
        patience: int = 5, max_seconds: float | None = None, replay: CallSet | None = None,
        guard: list[int] | None = None,
        callback: Callable[[int, dict[str, float]], None] | None = None) -> TrainLog:
    """Train ``model`` on ``data`` with the adaptive curriculum; returns a :class:`TrainLog`.

    The learning rate drops to a third at the first check without errors. Stops after
    ``iterations``, after ``max_seconds``, or once every program's step error has been 0 for
    ``patience`` checks in a row; then restores the parameters of the latest check
    with the lowest summed error (the error rates bounce as Adam keeps moving). ``replay``
    (optional) adds calls of old programs to each batch (for new programs learned with a
    frozen core: the new keys must not capture old calls); its batches draw a program
    uniformly, then one of its calls, and ``guard`` (the trainable keys) adds a margin
    against capture (:func:`step_losses`); guarded keys are also held within the largest
    norm of the other keys. ``callback(iteration,
    {program: error})`` is called at every check.
    """
    rng = np.random.default_rng(seed)
    torch.manual_seed(seed)
    params = [p for p in model.parameters() if p.requires_grad]
    opt = torch.optim.Adam(params, lr=lr)
    progs = sorted(data.by_program)
    weights = np.full(len(progs), 1.0 / len(progs))
    log = TrainLog()
    start = time.perf_counter()
    clean = 0
    best = None
    tuned = False
    for it in range(1, iterations + 1):
        chosen = rng.choice(len(progs), size=batch_size, p=weights)
        rows = np.array([rng.choice(data.by_program[progs[k]]) for k in chosen])
        b = data.batch(rows)
        loss, _ = step_losses(model, b)
        total = (loss * b["valid"]).sum() / b["valid"].sum()
        if replay is not None:
            rprogs = sorted(replay.by_program)
            rb = replay.batch(np.array([rng.choice(replay.by_program[rprogs[k]]) for k in
                                        rng.choice(len(rprogs), size=batch_size // 2)]))
            rloss, _ = step_losses(model, rb, guard)
            total = total + (rloss * rb["valid"]).sum() / rb["valid"].sum()
        opt.zero_grad()
        total.backward()
        nn.utils.clip_grad_norm_(params, 1.0)
        opt.step()
        if guard:  # a trained key may not outgrow the learned ones and win by its size
            with torch.no_grad():
                keys = model.m_key
                others = [j for j in range(len(keys)) if j not in guard]
                cap = keys[others].norm(dim=1).max()
                norms = keys[guard].norm(dim=1, keepdim=True)
                keys[guard] = keys[guard] * torch.clamp(cap / norms, max=1.0)
        log.iterations = it
        out_of_time = max_seconds is not None and time.perf_counter() - start > max_seconds
        if it % eval_every == 0 or it == iterations or out_of_time:
            errs = program_errors(model, data, rng)
            if replay is not None:
                errs.update({k: v for k, v in program_errors(model, replay, rng, 512).items()
                             if k not in errs})
            named = {model.config.programs[p]: e for p, e in errs.items()}
            log.seconds = time.perf_counter() - start
            log.history.append({"iteration": it, "seconds": round(log.seconds, 2),
                                "loss": float(total.detach()), "errors": named})
            e = np.array([errs[p] for p in progs])
            z = np.exp((e - e.max()) / (temperature * max(e.max(), 1e-9)))
            weights = z / z.sum()
            if callback is not None:
                callback(it, named)
            score = sum(errs.values())
            if best is None or score <= best[0]:
                best = (score, {k: v.detach().clone() for k, v in model.state_dict().items()})
            clean = clean + 1 if all(v == 0.0 for v in errs.values()) else 0
            if clean == 1 and not tuned:  # first clean check: smaller steps from now on
                tuned = True
                for group in opt.param_groups:
                    group["lr"] = lr / 3
            if clean >= patience:
                break
            if out_of_time:
                break
    if best is not None:  # the parameters of the check with the fewest errors
        model.load_state_dict(best[1])
        log.history.append({**log.history[-1], "restored": True,
                            "errors": next(h["errors"] for h in reversed(log.history)
                                           if sum(h["errors"].values()) == best[0])})
    log.seconds = time.perf_counter() - start
    return log
