"""Pictures of results for people: the connectedness locus with the path over it."""

from __future__ import annotations

import numpy as np

from ..maths.locus import Locus

__all__ = ["locus_figure", "load_matplotlib"]

CONNECTED_COLOUR = "#3a9a6e"
DISCONNECTED_COLOUR = "#e3d3c4"


def load_matplotlib() -> None:
    """Import what `locus_figure` draws with (0.4 s), in this process now: before it forks
    workers that draw, rather than in each of them."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.backends.backend_agg  # noqa: F401
    import matplotlib.colors  # noqa: F401
    import matplotlib.figure  # noqa: F401
    import matplotlib.lines  # noqa: F401
    import matplotlib.patches  # noqa: F401


def locus_figure(locus: Locus, *, title: str, path_u: np.ndarray | None = None,
                 path_v: np.ndarray | None = None, width_px: int = 900) -> np.ndarray:
    """The locus as an RGB image: u across, v up, with the path, start and end drawn over it."""
    load_matplotlib()
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.colors import ListedColormap
    from matplotlib.figure import Figure
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    dpi = 100
    figure = Figure(figsize=(width_px / dpi, width_px / dpi * 0.82), dpi=dpi)
    axes = figure.add_axes([0.09, 0.09, 0.60, 0.80])
    step = 0.5 / (len(locus.u) - 1)
    axes.imshow(locus.connected.astype(int), origin="lower", interpolation="nearest",
                extent=(-step, 1 + step, -step, 1 + step),
                cmap=ListedColormap([DISCONNECTED_COLOUR, CONNECTED_COLOUR]), vmin=0, vmax=1)
    handles = [Patch(color=CONNECTED_COLOUR, label="connected"),
               Patch(color=DISCONNECTED_COLOUR, label="disconnected")]
    if path_u is not None:
        axes.plot(path_u, path_v, color="#1b2a6b", linewidth=2.2, zorder=3)
        axes.plot(path_u[::max(1, len(path_u) // 24)], path_v[::max(1, len(path_u) // 24)],
                  "o", color="#1b2a6b", markersize=3, zorder=3)
        handles.append(Line2D([], [], color="#1b2a6b", linewidth=2.2, label="animation path"))
    axes.plot([0], [0], "o", color="white", markeredgecolor="black", markersize=11, zorder=4)
    axes.plot([1], [1], "s", color="black", markeredgecolor="white", markersize=10, zorder=4)
    handles.append(Line2D([], [], marker="o", color="white", markeredgecolor="black",
                          linestyle="", markersize=10, label="start: initial IFS (0, 0)"))
    handles.append(Line2D([], [], marker="s", color="black", linestyle="", markersize=9,
                          label="end: final IFS (1, 1)"))
    axes.set_xlim(-step, 1 + step)
    axes.set_ylim(-step, 1 + step)
    axes.set_xlabel("u: linear part")
    axes.set_ylabel("v: translation")
    axes.set_title(title, fontsize=11)
    axes.set_aspect("equal")
    figure.legend(handles=handles, loc="center left", bbox_to_anchor=(0.71, 0.5), frameon=False,
                  fontsize=10, title=f"{len(locus.u)} x {len(locus.v)} grid\n"
                  f"tolerance {locus.tolerance:g} x diam(A)")
    canvas = FigureCanvasAgg(figure)
    canvas.draw()
    return np.asarray(canvas.buffer_rgba())[..., :3].copy()
