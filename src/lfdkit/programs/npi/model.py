"""The NPI model (Reed & de Freitas 2016, Sec. 3), in torch for learning and NumPy for running.

Notation of the paper, one step of one call of program ``i`` with arguments ``a``:

- ``s_t = f_enc(e_t, a)``: a domain encoder maps the observation ``e_t`` (categorical features,
  one-hot) and the call's three integer arguments to a state vector; one encoder per domain;
- ``x_t = MLP([s_t; p])`` with ``p = M_prog[i]``: the fusion MLP feeds the core;
- ``h_t = f_lstm(x_t, h_{t-1})``: a 2-layer LSTM of 256 units, ``h_0 = 0`` for every call;
- ``r_t = f_end(h_t)`` (stop probability), ``k_t = f_prog(h_t)`` (a key),
  ``a_{t+1} = f_arg(h_t)`` (three integers, each the argmax of its own softmax);
- the next program is ``argmax_j M_key[j] . k_t`` over the programs of the domain.

Initialisation and normalisation (what keeps ADD1 off chance): the encoder's first layer is an
embedding sum of the one-hot features with unit-variance rows, its output is layer-normalised,
linear layers are Xavier-initialised, the LSTM's recurrent weights orthogonal with forget-gate
bias 1, and program embeddings and keys are unit-variance Gaussian.

Domains whose observations are images (canonicalisation) use :class:`ImageEncoder`, a small
CNN, instead: ``NPIConfig.images`` maps them to the image shape ``(channels, height, width)``
and their observations are the uint8 pixels, flattened.

Program names are qualified by domain, ``"addition/ADD1"``; ``"ACT"`` is shared by all domains.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

import numpy as np
import torch
from torch import nn

from lfdkit.programs.npi.trace import ACT


@dataclass
class NPIConfig:
    """Sizes of an NPI model and the program table it was built with."""

    domains: dict[str, list[int]]           # domain -> obs_sizes (cardinality of each feature)
    programs: list[str] = field(default_factory=lambda: [ACT])  # qualified names; ACT first
    state_dim: int = 128
    prog_dim: int = 64
    key_dim: int = 32
    hidden: int = 256
    layers: int = 2
    n_args: int = 3
    arg_depth: int = 10
    head_hidden: int = 128
    images: dict[str, list[int]] = field(default_factory=dict)  # domain -> (C, H, W)

    def to_dict(self) -> dict:
        return asdict(self)

    def domain_programs(self, domain: str) -> list[int]:
        """Indices of the programs a run in ``domain`` may call (its own, and ACT)."""
        return [j for j, n in enumerate(self.programs)
                if n == ACT or n.split("/", 1)[0] == domain]


class Encoder(nn.Module):
    """``f_enc``: (obs (..., F) ints, args (..., 3) ints) -> state (..., state_dim)."""

    def __init__(self, obs_sizes: list[int], n_args: int, arg_depth: int, state_dim: int):
        super().__init__()
        sizes = list(obs_sizes) + [arg_depth] * n_args
        self.register_buffer("offsets", torch.tensor(np.cumsum([0] + sizes[:-1]),
                                                     dtype=torch.long), persistent=False)
        self.n_obs = len(obs_sizes)
        self.arg_depth = arg_depth
        self.table = nn.Parameter(torch.randn(sum(sizes), state_dim) / np.sqrt(len(sizes)))
        self.bias = nn.Parameter(torch.zeros(state_dim))
        self.out = nn.Linear(state_dim, state_dim)
        self.norm = nn.LayerNorm(state_dim)
        nn.init.xavier_uniform_(self.out.weight)
        nn.init.zeros_(self.out.bias)

    def forward(self, obs: torch.Tensor, args: torch.Tensor) -> torch.Tensor:
        feats = torch.cat([obs[..., : self.n_obs], args.clamp(0, self.arg_depth - 1)], dim=-1)
        first = self.table[feats + self.offsets].sum(-2) + self.bias
        return self.norm(self.out(torch.relu(first)))


class ImageEncoder(nn.Module):
    """``f_enc`` for rendered views: (obs (..., C*H*W) uint8 pixels, args (..., 3)) -> state.

    Three stride-2 convolutions (16, 32, 64 channels; 32x32 -> 4x4) with ReLU, a linear
    layer to ``state_dim``, plus an embedding sum of the arguments, layer-normalised.
    Pixels are scaled to [-0.5, 0.5]; convolutions are He-initialised.
    """

    def __init__(self, image_shape: list[int], n_args: int, arg_depth: int, state_dim: int):
        super().__init__()
        c, h, w = image_shape
        self.image_shape = (c, h, w)
        self.n_obs = c * h * w
        self.arg_depth = arg_depth
        self.conv = nn.Sequential(nn.Conv2d(c, 16, 5, stride=2, padding=2), nn.ReLU(),
                                  nn.Conv2d(16, 32, 3, stride=2, padding=1), nn.ReLU(),
                                  nn.Conv2d(32, 64, 3, stride=2, padding=1), nn.ReLU())
        for layer in self.conv:
            if isinstance(layer, nn.Conv2d):
                nn.init.kaiming_normal_(layer.weight, nonlinearity="relu")
                nn.init.zeros_(layer.bias)
        self.fc = nn.Linear(64 * ((h + 7) // 8) * ((w + 7) // 8), state_dim)
        nn.init.xavier_uniform_(self.fc.weight)
        nn.init.zeros_(self.fc.bias)
        self.register_buffer("offsets", torch.arange(n_args) * arg_depth, persistent=False)
        self.args_table = nn.Parameter(torch.randn(n_args * arg_depth, state_dim) / np.sqrt(4))
        self.norm = nn.LayerNorm(state_dim)

    def images(self, pixels: torch.Tensor) -> torch.Tensor:
        """(N, C*H*W) pixels -> (N, state_dim) features (before the arguments are added)."""
        x = pixels.float().view(-1, *self.image_shape) / 255.0 - 0.5
        return self.fc(self.conv(x).flatten(1))

    def forward(self, obs: torch.Tensor, args: torch.Tensor,
                valid: torch.Tensor | None = None) -> torch.Tensor:
        """``valid`` (..., ) bool (optional): only those positions are encoded (rest zero)."""
        lead = obs.shape[:-1]
        a = self.args_table[args.clamp(0, self.arg_depth - 1) + self.offsets].sum(-2)
        if valid is None:
            feats = self.images(obs.reshape(-1, self.n_obs)).view(*lead, -1)
            return self.norm(torch.relu(feats) + a)
        out = obs.new_zeros((*lead, a.shape[-1]), dtype=torch.float32)
        out[valid] = self.norm(torch.relu(self.images(obs[valid])) + a[valid])
        return out


def _mlp(n_in: int, n_hidden: int, n_out: int) -> nn.Sequential:
    net = nn.Sequential(nn.Linear(n_in, n_hidden), nn.ReLU(), nn.Linear(n_hidden, n_out))
    for layer in (net[0], net[2]):
        nn.init.xavier_uniform_(layer.weight)
        nn.init.zeros_(layer.bias)
    return net


class NPI(nn.Module):
    """The Neural Programmer-Interpreter: encoders, program memory, core and heads."""

    def __init__(self, config: NPIConfig, seed: int = 0):
        super().__init__()
        gen_state = torch.random.get_rng_state()
        torch.manual_seed(seed)
        self.config = c = config
        self.enc = nn.ModuleDict({
            d: ImageEncoder(c.images[d], c.n_args, c.arg_depth, c.state_dim) if d in c.images
            else Encoder(s, c.n_args, c.arg_depth, c.state_dim)
            for d, s in sorted(c.domains.items())})
        n = len(c.programs)
        self.m_prog = nn.Parameter(torch.randn(n, c.prog_dim))
        self.m_key = nn.Parameter(torch.randn(n, c.key_dim))
        self.fuse = nn.Linear(c.state_dim + c.prog_dim, c.hidden)
        nn.init.xavier_uniform_(self.fuse.weight)
        nn.init.zeros_(self.fuse.bias)
        self.lstm = nn.LSTM(c.hidden, c.hidden, c.layers, batch_first=True)
        for name, p in self.lstm.named_parameters():
            if name.startswith("weight_hh"):
                for g in range(4):
                    nn.init.orthogonal_(p.data[g * c.hidden:(g + 1) * c.hidden])
            elif name.startswith("weight_ih"):
                nn.init.xavier_uniform_(p.data)
            else:
                nn.init.zeros_(p.data)
                if name.startswith("bias_ih"):
                    p.data[c.hidden:2 * c.hidden] = 1.0
        self.f_end = _mlp(c.hidden, c.head_hidden, 1)
        self.f_prog = _mlp(c.hidden, c.head_hidden, c.key_dim)
        self.f_arg = _mlp(c.hidden, c.head_hidden, c.n_args * c.arg_depth)
        torch.random.set_rng_state(gen_state)

    def index(self, name: str) -> int:
        return self.config.programs.index(name)

    def add_programs(self, names: list[str], seed: int = 0,
                     like: dict[str, str] | None = None) -> list[int]:
        """Add program slots (new rows of M_prog and M_key); returns their indices.

        ``like`` maps a new program to an existing one whose embedding its own starts from
        (its key is always new and random).
        """
        g = torch.Generator().manual_seed(seed)
        c = self.config
        new = [n for n in names if n not in c.programs]
        emb = torch.randn(len(new), c.prog_dim, generator=g)
        for i, name in enumerate(new):
            if like and name in like:
                emb[i] = self.m_prog.data[c.programs.index(like[name])]
        key = torch.randn(len(new), c.key_dim, generator=g)
        self.m_prog = nn.Parameter(torch.cat([self.m_prog.data, emb]))
        self.m_key = nn.Parameter(torch.cat([self.m_key.data, key]))
        c.programs = c.programs + new
        return [c.programs.index(n) for n in names]

    def domain_mask(self, domain: str) -> torch.Tensor:
        """(n_programs,) bool: which programs a run in ``domain`` may call."""
        mask = torch.zeros(len(self.config.programs), dtype=torch.bool)
        mask[self.config.domain_programs(domain)] = True
        return mask

    def forward(self, domain: list[str], prog: torch.Tensor, args: torch.Tensor,
                obs: torch.Tensor, lengths: torch.Tensor | None = None):
        """Teacher-forced run of a batch of calls, each from ``h = 0``.

        ``domain``: B names; ``prog`` (B,) program indices; ``args`` (B, 3); ``obs`` (B, T, F)
        padded observations. Returns ``end`` (B, T) logits, ``prog`` (B, T, n_programs) logits
        (programs of other domains at -inf) and ``args`` (B, T, 3, arg_depth) logits.
        With ``lengths`` (B,) the LSTM skips the padding (packed sequences; same numbers).
        """
        b, t, _ = obs.shape
        c = self.config
        state = obs.new_zeros((b, t, c.state_dim), dtype=torch.float32)
        mask = torch.zeros(b, len(c.programs), dtype=torch.bool)
        for d in sorted(set(domain)):
            rows = torch.tensor([i for i, x in enumerate(domain) if x == d])
            enc = self.enc[d]
            a = args[rows, None, :].expand(-1, t, -1)
            if isinstance(enc, ImageEncoder):  # the CNN skips the padding
                valid = None if lengths is None else torch.arange(t)[None, :] < lengths[rows, None]
                state[rows] = enc(obs[rows, :, : enc.n_obs], a, valid)
            else:
                state[rows] = enc(obs[rows, :, : enc.n_obs], a)
            mask[rows] = self.domain_mask(d)
        p = self.m_prog[prog][:, None, :].expand(-1, t, -1)
        x = torch.relu(self.fuse(torch.cat([state, p], dim=-1)))
        if lengths is None:
            h, _ = self.lstm(x)
        else:
            packed = nn.utils.rnn.pack_padded_sequence(x, lengths, batch_first=True,
                                                       enforce_sorted=False)
            h, _ = nn.utils.rnn.pad_packed_sequence(self.lstm(packed)[0], batch_first=True,
                                                    total_length=t)
        end = self.f_end(h)[..., 0]
        logits = self.f_prog(h) @ self.m_key.T
        logits = logits.masked_fill(~mask[:, None, :], float("-inf"))
        arg_logits = self.f_arg(h).view(b, t, c.n_args, c.arg_depth)
        return end, logits, arg_logits


class NumpyCore:
    """The trained NPI evaluated one step at a time in NumPy (float32), for fast inference.

    Gives the same numbers as :meth:`NPI.forward` up to float rounding.
    """

    def __init__(self, model: NPI):
        c = self.config = model.config
        g = {k: v.detach().cpu().numpy().astype(np.float32) for k, v in model.state_dict().items()}
        self.enc = {}
        self.image_enc = {}
        for d, enc in model.enc.items():
            if isinstance(enc, ImageEncoder):  # the CNN runs in torch (once per new view)
                self.image_enc[d] = enc
                continue
            self.enc[d] = (enc.offsets.numpy(), enc.n_obs, g[f"enc.{d}.table"],
                           g[f"enc.{d}.bias"], g[f"enc.{d}.out.weight"].T.copy(),
                           g[f"enc.{d}.out.bias"], g[f"enc.{d}.norm.weight"],
                           g[f"enc.{d}.norm.bias"])
        wf = g["fuse.weight"]
        self.fuse_s = wf[:, : c.state_dim].T.copy()
        self.fuse_p = (model.m_prog.detach().numpy() @ wf[:, c.state_dim:].T) + g["fuse.bias"]
        self.lstm = []
        for k in range(c.layers):
            w = np.concatenate([g[f"lstm.weight_ih_l{k}"], g[f"lstm.weight_hh_l{k}"]], 1).T
            self.lstm.append((w.copy(), g[f"lstm.bias_ih_l{k}"] + g[f"lstm.bias_hh_l{k}"]))
        heads = []
        for name in ("f_end", "f_prog", "f_arg"):
            heads.append((g[f"{name}.0.weight"], g[f"{name}.0.bias"], g[f"{name}.2.weight"],
                          g[f"{name}.2.bias"]))
        # The three heads share their input: stack the first layers into one matrix.
        self.head_w1 = np.concatenate([h[0] for h in heads]).T.copy()
        self.head_b1 = np.concatenate([h[1] for h in heads])
        self.head_w2 = [h[2].T.copy() for h in heads]
        self.head_b2 = [h[3] for h in heads]
        self.m_key = g["m_key"]
        self.masks = {d: np.array(c.domain_programs(d)) for d in c.domains}
        self._inputs: dict = {}

    def zero_state(self) -> np.ndarray:
        """(layers, 2, hidden) zeros: LSTM (h, c) per layer, the state every call starts in."""
        return np.zeros((self.config.layers, 2, self.config.hidden), dtype=np.float32)

    def encode(self, domain: str, obs: np.ndarray, args) -> np.ndarray:
        if domain in self.image_enc:
            enc = self.image_enc[domain]
            with torch.no_grad():
                s = enc(torch.as_tensor(np.asarray(obs)[None, : enc.n_obs]),
                        torch.as_tensor(np.asarray(args, dtype=np.int64)[None]))
            return s[0].numpy()
        offsets, n_obs, table, b1, w2, b2, gamma, beta = self.enc[domain]
        feats = np.concatenate([np.asarray(obs[:n_obs], dtype=np.int64),
                                np.clip(np.asarray(args, dtype=np.int64), 0,
                                        self.config.arg_depth - 1)])
        z = np.maximum(table[feats + offsets].sum(0) + b1, 0.0) @ w2 + b2
        mu = z.mean()
        var = ((z - mu) ** 2).mean()
        return (z - mu) / np.sqrt(var + 1e-5) * gamma + beta

    def step(self, domain: str, prog: int, args, obs: np.ndarray, state: np.ndarray):
        """One NPI step in place on ``state``; returns (r, next program index, next args).

        The core's input depends only on (domain, program, arguments, observation), a small
        set in every domain, so it is cached.
        """
        key = (domain, prog, tuple(args), np.asarray(obs).tobytes())
        x = self._inputs.get(key)
        if x is None:
            s = self.encode(domain, obs, args)
            x = np.maximum(s @ self.fuse_s + self.fuse_p[prog], 0.0)
            if len(self._inputs) > 200_000:
                self._inputs.clear()
            self._inputs[key] = x
        hdim = self.config.hidden
        for k, (w, b) in enumerate(self.lstm):
            z = np.concatenate([x, state[k, 0]]) @ w + b
            i = 1.0 / (1.0 + np.exp(-z[:hdim]))
            f = 1.0 / (1.0 + np.exp(-z[hdim:2 * hdim]))
            gg = np.tanh(z[2 * hdim:3 * hdim])
            o = 1.0 / (1.0 + np.exp(-z[3 * hdim:]))
            cell = f * state[k, 1] + i * gg
            x = o * np.tanh(cell)
            state[k, 0] = x
            state[k, 1] = cell
        hid = np.maximum(x @ self.head_w1 + self.head_b1, 0.0)
        n = self.config.head_hidden
        end = hid[:n] @ self.head_w2[0] + self.head_b2[0]
        key = hid[n:2 * n] @ self.head_w2[1] + self.head_b2[1]
        arg = (hid[2 * n:] @ self.head_w2[2] + self.head_b2[2]).reshape(self.config.n_args, -1)
        r = 1.0 / (1.0 + np.exp(-float(end[0])))
        allowed = self.masks[domain]
        nxt = int(allowed[np.argmax(self.m_key[allowed] @ key)])
        return r, nxt, tuple(int(v) for v in arg.argmax(1))
