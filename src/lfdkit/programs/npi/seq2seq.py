"""The flat baseline: a sequence-to-sequence LSTM trained on the same problems, no traces.

An encoder LSTM reads the problem as a token sequence, reversed (Sutskever et al. 2014: the
first answer tokens then sit next to the input they depend on), and a decoder LSTM, started
from the encoder's final state, writes the answer token by token (teacher forcing in training,
greedy decoding at test time, answer length given). Training stops once every one of a sample
of its training problems is solved (or at the time limit), so a poor curve is not
undertraining. Tokens:

- addition: one token per column, least significant first, ``11 * d1 + d2`` (11 = blank);
  the answer has one digit per column plus one;
- sort: the digits in order; the answer is the sorted digits.

Being flat, it has no reason to generalise beyond its training lengths; the NPI curves are
plotted against it (Reed & de Freitas 2016, Fig. 4).
"""

from __future__ import annotations

import time

import numpy as np
import torch
from torch import nn

from lfdkit.programs.npi.tasks import TASKS

N_IN = {"addition": 121, "sort": 10}


def encode(task: str, problem) -> tuple[list[int], list[int]]:
    """(input tokens, answer tokens) of one problem."""
    if task == "addition":
        a, b = (str(x)[::-1] for x in problem)
        n = max(len(a), len(b))
        cols = [(int(a[i]) if i < len(a) else 10) * 11 + (int(b[i]) if i < len(b) else 10)
                for i in range(n)]
        total = str(problem[0] + problem[1])[::-1].ljust(n + 1, "0")
        return cols, [int(c) for c in total]
    return list(problem), sorted(problem)


class Seq2Seq(nn.Module):
    """Encoder-decoder LSTM (one layer each) over digit tokens."""

    def __init__(self, task: str, hidden: int = 256, seed: int = 0):
        super().__init__()
        torch.manual_seed(seed)
        self.task = task
        self.embed_in = nn.Embedding(N_IN[task], 64)
        self.embed_out = nn.Embedding(11, 64)  # 10 digits + start token
        self.enc = nn.LSTM(64, hidden, batch_first=True)
        self.dec = nn.LSTM(64, hidden, batch_first=True)
        self.head = nn.Linear(hidden, 10)

    def forward(self, src: torch.Tensor, src_len: torch.Tensor, tgt_in: torch.Tensor):
        packed = nn.utils.rnn.pack_padded_sequence(self.embed_in(src), src_len,
                                                   batch_first=True, enforce_sorted=False)
        _, state = self.enc(packed)
        out, _ = self.dec(self.embed_out(tgt_in), state)
        return self.head(out)

    @torch.no_grad()
    def solve(self, problem) -> list[int]:
        src, tgt = encode(self.task, problem)
        _, state = self.enc(self.embed_in(torch.tensor([src[::-1]])))
        tok = torch.tensor([[10]])
        out = []
        for _ in range(len(tgt)):
            h, state = self.dec(self.embed_out(tok), state)
            tok = self.head(h).argmax(-1)
            out.append(int(tok))
        return out


def _batch(task: str, problems: list):
    pairs = [encode(task, p) for p in problems]
    s_len = max(len(s) for s, _ in pairs)
    t_len = max(len(t) for _, t in pairs)
    src = torch.zeros(len(pairs), s_len, dtype=torch.long)
    tgt = torch.full((len(pairs), t_len), -100, dtype=torch.long)
    tgt_in = torch.full((len(pairs), t_len), 10, dtype=torch.long)
    for i, (s, t) in enumerate(pairs):
        src[i, : len(s)] = torch.tensor(s[::-1])
        tgt[i, : len(t)] = torch.tensor(t)
        tgt_in[i, 1: len(t)] = torch.tensor(t[:-1])
    return src, torch.tensor([len(s) for s, _ in pairs]), tgt_in, tgt


def train_seq2seq(task: str, problems: list, *, iterations: int = 20000, batch_size: int = 64,
                  seed: int = 0, max_seconds: float | None = None, lr: float = 2e-3,
                  check_every: int = 250, check_n: int = 200) -> Seq2Seq:
    """Train the baseline on ``problems`` (the NPI's training problems).

    Every ``check_every`` iterations the per-sequence accuracy on ``check_n`` of the
    training problems is measured (``model.train_accuracy_``); training stops when it is 1.
    """
    torch.set_num_threads(1)
    model = Seq2Seq(task, seed=seed)
    opt = torch.optim.Adam(model.parameters(), lr=lr)
    rng = np.random.default_rng(seed)
    check = [problems[i] for i in rng.choice(len(problems), min(check_n, len(problems)),
                                             replace=False)]
    model.train_accuracy_ = 0.0
    model.iterations_ = 0
    start = time.perf_counter()
    for it in range(1, iterations + 1):
        model.iterations_ = it
        pick = rng.choice(len(problems), size=batch_size)
        src, src_len, tgt_in, tgt = _batch(task, [problems[i] for i in pick])
        logits = model(src, src_len, tgt_in)
        loss = nn.functional.cross_entropy(logits.flatten(0, 1), tgt.flatten())
        opt.zero_grad()
        loss.backward()
        nn.utils.clip_grad_norm_(model.parameters(), 1.0)
        opt.step()
        if it % check_every == 0:
            model.train_accuracy_ = float(np.mean([model.solve(p) == encode(task, p)[1]
                                                   for p in check]))
            if model.train_accuracy_ == 1.0:
                break
        if max_seconds is not None and time.perf_counter() - start > max_seconds:
            break
    model.seconds_ = time.perf_counter() - start
    return model


def seq2seq_accuracy(model: Seq2Seq, length: int, n: int, seed: int = 1234) -> float:
    """Per-sequence accuracy on ``n`` fresh problems of size ``length``."""
    task = model.task
    rng = np.random.default_rng([seed, length, list(TASKS).index(task)])
    ok = 0
    for _ in range(n):
        problem = TASKS[task].sample(rng, length)
        ok += model.solve(problem) == encode(task, problem)[1]
    return ok / n
