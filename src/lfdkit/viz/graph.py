"""Drawing a sequence graph: nodes in the order the demonstrations first visit them, labelled
with their primitives and frames; edges with the number of demonstrations that took them."""

from __future__ import annotations

import os

import numpy as np

from lfdkit.structure.sequence_graph import END, SequenceGraph
from lfdkit.structure.skill import Skill

__all__ = ["draw_sequence_graph"]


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
        rad = 0.6 if i == j else (0.25 if np.hypot(x1 - x0, y1 - y0) > 3.5 else 0.1)
        ax.add_patch(FancyArrowPatch((x0, y0), (x1, y1), connectionstyle=f"arc3,rad={rad}",
                                     arrowstyle="-|>", mutation_scale=12, color="#555555",
                                     shrinkA=28, shrinkB=28))
        ax.text((x0 + x1) / 2, (y0 + y1) / 2 + 0.15, str(count), fontsize=7, color="#aa0000")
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
