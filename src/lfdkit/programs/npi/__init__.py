"""Neural Programmer-Interpreters (Reed & de Freitas 2016).

Parts, one idea per file:

- :mod:`.trace`: calls, steps and the :class:`~.trace.Tracer` that records reference programs;
- :mod:`.addition`, :mod:`.sort`: environments and their reference programs (addition scratch
  pad; array for bubble sort and MAX); :mod:`.tasks` names the tasks;
- :mod:`.model`: the NPI (torch) and :class:`~.model.NumpyCore` for fast inference;
- :mod:`.interpreter`: Algorithm 1 with an explicit call stack and depth / step limits;
- :mod:`.train`: per-call batches, adaptive curriculum, frozen-core training of new programs;
- :mod:`.checkpoint`: model folders, safetensors + JSON; :mod:`.experiment`, :mod:`.report`:
  recipes and the paper's experiments; :mod:`.seq2seq`: the flat LSTM baseline.

Importing this package needs NumPy only; the model, training and checkpoints need torch.
"""
