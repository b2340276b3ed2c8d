"""The figure of a robustness study: success rate and judged error against the size of the model error.

matplotlib is optional (``pip install 'shapeplan[plot]'``) and imported only when
:func:`plot_study` is called. The trial lines are a study's (:mod:`shapeplan.loop.robustness`).

    >>> from shapeplan.view.plots import save_figure
    >>> from shapeplan.view.study_plots import plot_study
    >>> save_figure(plot_study(records), "study.png")  # doctest: +SKIP
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..loop.robustness.study import MOTIONS, SUCCESS_ERROR_M

__all__ = ["plot_study"]


def plot_study(records: Sequence[dict], bins: int = 8):
    """A figure of the study: success rate (top) and judged error (bottom) against model-error magnitude.

    The magnitude of a trial's model error is its largest relative error, ``max |mismatch|``.
    Falls are marked at the top of the error panel. Needs matplotlib (``pip install 'shapeplan[plot]'``).

    Args:
        records: Trial lines (:func:`~shapeplan.loop.robustness.run.run_study` or
            :func:`~shapeplan.loop.robustness.records.read_records`).
        bins: Number of magnitude bins of the success-rate panel.

    Returns:
        The matplotlib figure.
    """
    try:
        import matplotlib.pyplot as plt
    except ImportError as exc:
        raise ImportError("plot_study needs matplotlib, which is not installed; install it with: "
                          "pip install 'shapeplan[plot]'") from exc
    judged = [r for r in records if r["error"] is None]
    size = np.array([max(abs(v) for v in r["inputs"]["mismatch"]) for r in judged])
    ok = np.array([bool(r["success"]) for r in judged])
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(7, 6), sharex=True, layout="constrained")
    edges = np.linspace(0.0, max(size.max(initial=0.0), 1e-9), bins + 1)
    which = np.clip(np.digitize(size, edges, right=True) - 1, 0, bins - 1)  # bins (lo, hi]
    centres = 0.5 * (edges[:-1] + edges[1:])
    counts = np.bincount(which, minlength=bins)
    rates = np.bincount(which, weights=ok, minlength=bins) / np.maximum(counts, 1)
    top.bar(centres[counts > 0], 100 * rates[counts > 0], width=0.9 * (edges[1] - edges[0]), color="C0")
    for x, rate, n in zip(centres, rates, counts):
        if n:
            top.annotate(f"{n}", (x, 100 * rate), ha="center", va="bottom", fontsize=8)
    top.set_ylim(0, 110)
    top.set_ylabel("success rate [%]")
    top.set_title(f"{len(judged)} trials (number per bin on the bars)")
    balanced = np.array([bool(r["balanced"]) and r["tail_max_error_m"] is not None for r in judged], dtype=bool)
    named = dict.fromkeys(r["motion"] for r in judged)  # the paper's first, then the study's own (figure8-turns)
    for motion in [m for m in MOTIONS if m in named] + [m for m in named if m not in MOTIONS]:
        mine = balanced & np.array([r["motion"] == motion for r in judged], dtype=bool)
        if mine.any():
            bottom.scatter(size[mine], [judged[i]["tail_max_error_m"] for i in np.flatnonzero(mine)], s=10,
                           label=motion)
    bottom.axhline(SUCCESS_ERROR_M, color="0.3", linestyle="--", linewidth=1, label="success threshold")
    fell = ~np.array([bool(r["balanced"]) for r in judged], dtype=bool)
    if fell.any():
        bottom.scatter(size[fell], np.full(fell.sum(), 2 * SUCCESS_ERROR_M), marker="x", color="C3", label="fell")
    bottom.set_yscale("log")
    bottom.set_xlabel("model error magnitude max |relative error| [-]")
    bottom.set_ylabel("largest error over the judged window [m]")
    bottom.legend(fontsize=8)
    return fig
