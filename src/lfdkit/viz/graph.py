"""Drawing a sequence graph: nodes in the order the demonstrations first visit them, labelled
with their primitives and frames; edges with the number of demonstrations that took them.
Drawing an FSA (:func:`draw_fsa`), before and after semantic splitting."""

from __future__ import annotations

import os

import numpy as np

from lfdkit.structure.sequence_graph import END, SequenceGraph
from lfdkit.structure.skill import Skill

__all__ = ["draw_fsa", "draw_sequence_graph"]


def _node_label(skill: Skill, node: dict[str, str]) -> str:
    lines = []
    for entity, label in node.items():
        d = skill.primitives.get(entity, {}).get(label, {})
        if entity == "hand":
            lines.append(f"hand: {'open' if d.get('opening', 1) >= 0.5 else 'close'}")
        else:
            ctrl = ""
            if entity == "position":
                modes = d.get("attractor", {}).get("modes_", [])
                ctrl = " F" + "".join("xyz"[i] for i, m in enumerate(modes) if m == "force") \
                    if "force" in modes else ""
            lines.append(f"{label}@{d.get('frame', '?')}{ctrl}")
    return "\n".join(lines)


def draw_sequence_graph(skill: Skill, out: str | os.PathLike) -> None:
    """Write a PNG (or any matplotlib format) of the skill's sequence graph."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import FancyArrowPatch

    g = SequenceGraph.from_dict(skill.structure)
    order: list[int] = []
    for runs in g.visits_:
        for node, _, _ in runs:
            if node not in order:
                order.append(node)
    order += [i for i in range(len(g.nodes_)) if i not in order]
    n = len(order)
    cols = min(n, 5)
    pos = {node: (k % cols * 3.0, -(k // cols) * 2.2) for k, node in enumerate(order)}
    last_row = -((n - 1) // cols) * 2.2
    pos[END] = (0.0, last_row - 2.2)
    fig, ax = plt.subplots(figsize=(3.0 * cols + 1, 2.2 * ((n - 1) // cols + 2) + 0.5))
    for node, (x, y) in pos.items():
        text = "END" if node == END else f"node {node}\n" + _node_label(skill, g.nodes_[node])
        starts = g.start_nodes_.count(node) if node != END else 0
        face = "#d9ead3" if starts else ("#eeeeee" if node == END else "#cfe2f3")
        ax.text(x, y, text, ha="center", va="center", fontsize=7,
                bbox={"boxstyle": "round", "fc": face, "ec": "#444444"})
    for (i, j), count in g.edges_.items():
        (x0, y0), (x1, y1) = pos[i], pos[j]
        rad = 0.6 if i == j else (0.25 if np.hypot(x1 - x0, y1 - y0) > 3.5 else 0.15)
        ax.add_patch(FancyArrowPatch((x0, y0), (x1, y1), connectionstyle=f"arc3,rad={rad}",
                                     arrowstyle="-|>", mutation_scale=12, color="#555555",
                                     shrinkA=28, shrinkB=28))
        # the count at the arc's middle (arc3's Bezier at t = 1/2): the two directions of a
        # pair of nodes bow to opposite sides, and so do their labels
        dx, dy = x1 - x0, y1 - y0
        ax.text((x0 + x1) / 2 + 0.5 * rad * dy, (y0 + y1) / 2 - 0.5 * rad * dx, str(count),
                fontsize=7, color="#aa0000", ha="center", va="center",
                bbox={"boxstyle": "round,pad=0.1", "fc": "white", "ec": "none"})
    xs = [p[0] for p in pos.values()]
    ys = [p[1] for p in pos.values()]
    ax.set_xlim(min(xs) - 1.6, max(xs) + 1.6)
    ax.set_ylim(min(ys) - 1.0, max(ys) + 1.0)
    ax.axis("off")
    ax.set_title(f"{skill.task}: sequence graph ({n} nodes; green = start, edge labels = "
                 "demos)", fontsize=9)
    fig.tight_layout()
    fig.savefig(out, dpi=120)
    plt.close(fig)


def _fsa_panel(ax, fsa, title: str) -> None:
    from matplotlib.patches import FancyArrowPatch

    from lfdkit.structure.fsa import END, START

    # layer: the median position of the node's exemplars in their demos (START 0, END last)
    layer = {START: 0.0}
    for n in range(len(fsa.nodes_)):
        where = [k + 1 for seq in fsa.assignment_ for k, m in enumerate(seq) if m == n]
        layer[n] = float(np.median(where))
    layer[END] = max(layer.values()) + 1.0
    rows: dict[float, list[int]] = {}
    for n in sorted(layer, key=lambda n: (layer[n], n)):
        rows.setdefault(layer[n], []).append(n)
    pos = {}
    for r, (_, nodes) in enumerate(sorted(rows.items())):
        for c, n in enumerate(nodes):
            pos[n] = ((c - (len(nodes) - 1) / 2) * 3.0, -r * 1.6)
    for n, (x, y) in pos.items():
        if n in (START, END):
            text, face = fsa.node_name(n), "#eeeeee"
        else:
            frames = ", ".join(fsa.frames(n))
            text = f"{fsa.node_name(n)}\n[{frames}]  x{len(fsa.exemplars(n))}"
            face = "#f4cccc" if fsa.nodes_[n].name != fsa.nodes_[n].label else "#cfe2f3"
        ax.text(x, y, text, ha="center", va="center", fontsize=7,
                bbox={"boxstyle": "round", "fc": face, "ec": "#444444"})
    for (i, j), count in fsa.edges_.items():
        (x0, y0), (x1, y1) = pos[i], pos[j]
        if i == j:
            ax.add_patch(FancyArrowPatch((x0 + 0.6, y0 + 0.15), (x0 + 0.6, y0 - 0.15),
                                         connectionstyle="arc3,rad=-1.8", arrowstyle="-|>",
                                         mutation_scale=10, color="#555555"))
            ax.text(x0 + 1.1, y0, str(count), fontsize=7, color="#aa0000")
            continue
        rad = 0.35 if y1 >= y0 else (0.2 if abs(y1 - y0) > 1.7 else 0.0)
        ax.add_patch(FancyArrowPatch((x0, y0), (x1, y1), connectionstyle=f"arc3,rad={rad}",
                                     arrowstyle="-|>", mutation_scale=10, color="#555555",
                                     shrinkA=14, shrinkB=14))
        ax.text((x0 + x1) / 2 + 0.15, (y0 + y1) / 2, str(count), fontsize=7, color="#aa0000")
    xs = [p[0] for p in pos.values()]
    ys = [p[1] for p in pos.values()]
    ax.set_xlim(min(xs) - 2.0, max(xs) + 2.0)
    ax.set_ylim(min(ys) - 0.8, max(ys) + 0.8)
    ax.axis("off")
    ax.set_title(title, fontsize=9)


def draw_fsa(skill_or_fsa, out: str | os.PathLike, *, before: bool = True) -> None:
    """Write a drawing of an FSA skill like Niekum et al. (2013), Fig. 3: nodes labelled with
    their motion category (``.a``/``.b`` after semantic splits, red) and frames, with the
    number of exemplars; edges with the number of demonstrated transitions. With ``before``
    (and splits made) the FSA before splitting is drawn beside it."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from lfdkit.structure.fsa import FSA

    if isinstance(skill_or_fsa, Skill):
        if skill_or_fsa.kind != "fsa":
            raise ValueError(f"draw_fsa draws FSA skills; this one is {skill_or_fsa.kind!r}")
        fsa, task = FSA.from_dict(skill_or_fsa.structure), skill_or_fsa.task
    else:
        fsa, task = skill_or_fsa, "FSA"
    panels = [(fsa, f"{task}: FSA ({len(fsa.nodes_)} nodes, {len(fsa.splits_)} splits)")]
    if before and fsa.splits_:
        basic = fsa.unsplit()
        panels.insert(0, (basic, f"{task}: before splitting ({len(basic.nodes_)} nodes)"))
    depth = max(len(s) for s in fsa.assignment_) + 2
    fig, axes = plt.subplots(1, len(panels), figsize=(6.0 * len(panels), 1.3 * depth + 1),
                             squeeze=False)
    for ax, (f, title) in zip(axes[0], panels, strict=True):
        _fsa_panel(ax, f, title)
    fig.tight_layout()
    fig.savefig(out, dpi=120)
    plt.close(fig)
