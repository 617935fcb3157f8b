"""``lfdkit plot-segments``: a segmentation drawn over a demo's signals."""

from __future__ import annotations

from pathlib import Path

import typer

from lfdkit.errors import LfdkitError


def plot_segments(file: Path = typer.Argument(..., help="HDF5 demo file."),
                  seg: Path = typer.Argument(None, help="Segmentation JSON (default: the "
                                             "demo's ground truth)."),
                  demo: int = typer.Option(0, "--demo", help="Which demo (index)."),
                  out: Path = typer.Option(..., "-o", "--output", help="Image to write.")
                  ) -> None:
    """Draw a demo's position, wrench, orientation and hand with the segments as bands."""
    from lfdkit.data.store import DemoStore
    from lfdkit.segment.base import Segmentation
    from lfdkit.viz.segments import plot_segmentation

    d = DemoStore(file, create=False).read(demo)
    if seg is None:
        segments, what = d.truth, "ground truth"
    else:
        s = Segmentation.load(seg)
        if d.name not in s.demos:
            raise LfdkitError(f"{seg}: has no segments for {d.name} (has {s.demos[:5]}...)")
        segments, what = s[d.name], s.method
    plot_segmentation(d, segments, out, title=f"{d.name}: {what}")
    typer.echo(f"wrote {out}")


def register(app: typer.Typer) -> None:
    app.command(name="plot-segments")(plot_segments)
