"""What a robustness study found: counts, rates and error percentiles, as a dict and as lines for people.

:func:`summarize` reads trial lines (:func:`~.run.run_study` or :func:`~.records.read_records`)
into one JSON-ready dict; :func:`summary_lines` says it in a few lines. A two-wheeler's study
(lines with ``cross_track_max_m``) also counts the trials that stayed balanced within the
cross-track threshold, beside the success rate.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Mapping, Sequence

import numpy as np

from .study import CROSS_TRACK_TOLERANCE_M, MOTIONS, STUDY_MOTIONS, SUCCESS_ERROR_M
from .trials import ERROR_KINDS, FALL_CAUSES, is_infrastructure

__all__ = ["summarize", "summary_lines"]


def _percentiles(values: Sequence[float]) -> dict:
    if not values:
        return {"p50": None, "p90": None, "p99": None, "max": None}
    p50, p90, p99 = np.percentile(values, [50, 90, 99])
    return {"p50": float(p50), "p90": float(p90), "p99": float(p99), "max": float(max(values))}


def _cross_track(records: Sequence[dict], judged: int, tolerance: float) -> dict:
    """Trials balanced with ``cross_track_max_m`` <= ``tolerance`` [m], their share of the judged trials, and
    the percentiles of ``cross_track_max_m`` and ``cross_track_rmse_m`` over the balanced trials [m]."""
    balanced = [r for r in records if r["balanced"] and r.get("cross_track_max_m") is not None]
    within = sum(r["cross_track_max_m"] <= tolerance for r in balanced)
    return {"cross_track_within": within, "cross_track_rate": within / judged if judged else None,
            "cross_track_max_m": _percentiles([r["cross_track_max_m"] for r in balanced]),
            "cross_track_rmse_m": _percentiles([r["cross_track_rmse_m"] for r in balanced
                                                if r.get("cross_track_rmse_m") is not None])}


def _tally(records: Sequence[dict], cross_track: float | None = None) -> dict:
    succeeded = sum(bool(r["success"]) for r in records)
    lost = sum(is_infrastructure(r) for r in records)
    judged = len(records) - lost
    errors = [r["tail_max_error_m"] for r in records if r["balanced"] and r["tail_max_error_m"] is not None]
    planar = {} if cross_track is None else _cross_track([r for r in records if not is_infrastructure(r)], judged,
                                                         cross_track)
    return {
        "trials": len(records), "succeeded": succeeded, "infrastructure": lost,
        "success_rate": succeeded / judged if judged else None,
        "tail_error_m": _percentiles(errors),
        "falls": dict(Counter(r["fall"]["cause"] for r in records if r["fall"])),
        "missed": sum(bool(r["balanced"]) and not r["success"] for r in records),
        "errors": dict(Counter(r["error"]["kind"] for r in records if r["error"])),
        **planar,
    }


def summarize(records: Sequence[dict], cross_track_tolerance: float | None = None) -> dict:
    """What the trials found, as one JSON-ready dict.

    Keys: ``trials``, ``succeeded``, ``infrastructure`` (trials without a result because of the
    infrastructure, :func:`~.trials.is_infrastructure`: run them again with ``resume``), ``success_rate``
    (over the other trials, a trial that raised counted as not succeeded), ``tail_error_m`` (``p50``, ``p90``, ``p99``, ``max`` of ``tail_max_error_m`` over
    the balanced trials [m]), ``falls`` (count per cause of :data:`~.trials.FALL_CAUSES`), ``missed``
    (balanced, but ``tail_max_error_m`` above the tolerance), ``errors`` (count per kind of
    :data:`~.trials.ERROR_KINDS`), ``success_error_m`` (the success threshold [m]), ``delay_s`` (the
    trials' input delay [s]), ``trial_wall_s``
    (``median``, ``max`` and ``total`` wall time of one trial [s]) and ``by_motion`` (the same
    counts per motion).

    A two-wheeler's study (some line has ``cross_track_max_m``) adds ``cross_track_tolerance_m``
    (the threshold [m]: ``cross_track_tolerance``, else the lines' own, else
    :data:`~.study.CROSS_TRACK_TOLERANCE_M`), and to the totals and each motion ``cross_track_within``
    (trials balanced with ``cross_track_max_m`` at most the threshold), ``cross_track_rate`` (their
    share of the trials ``success_rate`` counts) and the percentiles of ``cross_track_max_m`` and
    ``cross_track_rmse_m`` over the balanced trials [m].
    """
    walls = [float(r["wall_s"]) for r in records]
    named = dict.fromkeys(r["motion"] for r in records)
    known = (*MOTIONS, *STUDY_MOTIONS)
    motions = [m for m in known if m in named] + [m for m in named if m not in known]
    planar = any("cross_track_max_m" in r for r in records)
    tolerance = None
    if planar:
        stored = next((r["cross_track_tolerance_m"] for r in records if "cross_track_tolerance_m" in r),
                      CROSS_TRACK_TOLERANCE_M)
        tolerance = float(stored if cross_track_tolerance is None else cross_track_tolerance)
    return {
        **_tally(records, tolerance),
        **({"cross_track_tolerance_m": tolerance} if planar else {}),
        "success_error_m": records[0].get("tolerance_m", SUCCESS_ERROR_M) if records else SUCCESS_ERROR_M,
        "delay_s": records[0].get("delay_s", 0.0) if records else 0.0,
        "trial_wall_s": {"median": float(np.median(walls)) if walls else None, "max": max(walls, default=None),
                         "total": float(sum(walls))},
        "by_motion": {m: _tally([r for r in records if r["motion"] == m], tolerance) for m in motions},
    }


def _g(x) -> str:
    return "—" if x is None else f"{x:.2g}"


def _counts(counts: Mapping[str, int], names: Sequence[str]) -> str:
    return ", ".join(f"{counts.get(n, 0)} {n}" for n in names)


def summary_lines(summary: dict, wall_s: float | None = None) -> list[str]:
    """The summary for people: success rate, error percentiles, falls by cause, then one line per motion."""
    rate = summary["success_rate"]
    e = summary["tail_error_m"]
    lost = summary.get("infrastructure", 0)
    judged = summary["trials"] - lost
    lines = [
        f"{summary['succeeded']}/{judged} trials succeeded"
        + ("" if rate is None else f" ({100 * rate:.1f} %)")
        + f": tracked (balanced, largest error over the judged window <= {summary['success_error_m']:g} m)"
        + (f"; {lost} more without a result because of the infrastructure (run them again with --resume)"
           if lost else ""),
        f"  judged error [m] (balanced trials): median {_g(e['p50'])}, p90 {_g(e['p90'])}, p99 {_g(e['p99'])}, "
        f"max {_g(e['max'])}",
        f"  falls: {_counts(summary['falls'], FALL_CAUSES)}; balanced but not tracking (off by > {summary['success_error_m']:g} m): "
        f"{summary['missed']}",
        f"  trials without a result: {_counts(summary['errors'], ERROR_KINDS)}",
    ]
    if "cross_track_tolerance_m" in summary:
        share = summary["cross_track_rate"]
        c = summary["cross_track_max_m"]
        lines[2:2] = [  # after the success rate's own error percentiles
            f"{summary['cross_track_within']}/{judged} trials kept the cross-track error <= "
            f"{1e3 * summary['cross_track_tolerance_m']:g} mm" + ("" if share is None else f" ({100 * share:.1f} %)")
            + ": balanced, and the largest distance from the path over the judged window within it",
            f"  cross-track max [m] (balanced trials): median {_g(c['p50'])}, p90 {_g(c['p90'])}, p99 {_g(c['p99'])}, "
            f"max {_g(c['max'])}",
        ]
    if summary.get("delay_s"):
        lines.insert(1, f"  every input reached the actuators {1e3 * summary['delay_s']:g} ms after it was computed")
    for motion, t in summary["by_motion"].items():
        falls = sum(t["falls"].values())
        planar = (f", {t['cross_track_within']} within {1e3 * summary['cross_track_tolerance_m']:g} mm cross-track"
                  if "cross_track_within" in t else "")
        lines.append(f"  {motion:<18} {t['succeeded']}/{t['trials']} succeeded{planar}, median error "
                     f"{_g(t['tail_error_m']['p50'])} m, max {_g(t['tail_error_m']['max'])} m, {falls} fell")
    w = summary["trial_wall_s"]
    timing = f"  one trial: median {_g(w['median'])} s, max {_g(w['max'])} s; {w['total']:.0f} s summed"
    if wall_s is not None:
        timing += f"; this run took {wall_s:.0f} s"
    lines.append(timing)
    return lines
