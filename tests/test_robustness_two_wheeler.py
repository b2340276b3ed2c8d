"""Robustness studies of a two-wheeler that steers: trials in the plane, 2D pushes, cross-track figures."""

from __future__ import annotations

import contextlib
import io
import json
import math

import numpy as np
import pytest

from shapeplan.cli import main
from shapeplan.errors import TrajectoryError
from shapeplan.loop.robustness import (
    CROSS_TRACK_FIELDS,
    CROSS_TRACK_TOLERANCE_M,
    MOTIONS,
    TWO_WHEELER_MOTIONS,
    Study,
    draw,
    nominal,
    read_records,
    study_motion,
    summarize,
    summary_lines,
)
from shapeplan.planning.trajectories import paper_motion
from shapeplan.planning.trajectories.curves import FigureEight

#: Four short trials of the segway on the line (1 s of its plan, pushed during its pre-actuation), and the
#: same study on the command line: one run of worker processes serves every test below.
STUDY = Study("segway", trials=4, seed=1, motions=("line",), duration=1.0, mismatch=0.1, delay=0.005,
              cross_track_tolerance=0.04)
CLI = ["robustness", "segway", "--motion", "line", "--trials", "4", "--seed", "1", "--duration", "1.0",
       "--mismatch", "0.1", "--delay", "0.005", "--cross-track-tolerance", "0.04", "--workers", "2", "--json"]


@pytest.fixture(scope="module")
def cli_run(tmp_path_factory):
    """(exit code, printed summary, the study file's lines) of the study run by ``shapeplan robustness``."""
    out = tmp_path_factory.mktemp("segway") / "segway.jsonl"
    printed = io.StringIO()
    with contextlib.redirect_stdout(printed):
        code = main([*CLI, "--out", str(out)])
    return code, json.loads(printed.getvalue()), read_records(out)


@pytest.fixture(scope="module")
def records(cli_run):
    return cli_run[2]


def test_a_study_of_a_two_wheeler_records_its_cross_track_figures(records):
    assert sorted(r["id"] for r in records) == [0, 1, 2, 3]  # in the order the workers finished them
    for r in records:
        assert r["error"] is None and r["balanced"] and r["delay_s"] == 0.005
        assert r["cross_track_tolerance_m"] == 0.04
        for field in CROSS_TRACK_FIELDS:
            assert isinstance(r[field], float) and 0 <= r[field] < 0.05
        assert r["cross_track_max_m"] <= r["cross_track_max_run_m"]


def test_a_two_wheeler_is_pushed_in_any_direction_of_the_plane(records):
    mass = nominal("segway").mass
    for r in records:
        inputs = draw(STUDY, r["id"])
        size = inputs.push_per_kg * mass
        expected = [size * math.cos(inputs.push_angle), size * math.sin(inputs.push_angle)]
        assert r["inputs"]["impulse"] == pytest.approx(expected, rel=1e-15, abs=1e-15)
    angles = [math.atan2(*r["inputs"]["impulse"][::-1]) for r in records]
    assert min(abs(math.sin(a)) for a in angles) > 1e-3  # a sideways part: not the planar robots' +-x


def test_the_study_file_reads_back_as_it_was_returned(records, tmp_path):
    path = tmp_path / "again.jsonl"
    path.write_text("".join(json.dumps(r) + "\n" for r in records))
    assert read_records(path) == records


def test_a_two_wheeler_runs_the_figure8_with_turns_by_default_and_other_robots_the_paper_motions():
    assert Study("segway", trials=1).motions == TWO_WHEELER_MOTIONS == ("figure8-turns",)
    assert Study("segway", trials=1).cross_track_tolerance == CROSS_TRACK_TOLERANCE_M == 0.05
    assert Study("cartpole", trials=1).motions == MOTIONS
    t = np.linspace(0.0, 60.0, 7)
    expected = FigureEight.with_turns(radius=1.0, speed=0.5).evaluate(t, 2)
    assert np.array_equal(study_motion("figure8-turns").evaluate(t, 2), expected)
    with pytest.raises(TrajectoryError, match="unknown motion 'figure8-turns'"):
        paper_motion("figure8-turns")  # the paper's registry is unchanged


def test_an_unknown_motion_names_both_lists():
    from shapeplan.errors import InputError

    with pytest.raises(InputError, match="paper motions .*line.* or its own .*figure8-turns"):
        Study("segway", trials=1, motions=("spiral",))


def line(index, motion="figure8-turns", *, cross=None, balanced=True, error=None):
    """A two-wheeler's trial line with just what the summary reads."""
    return {"id": index, "motion": motion, "inputs": {}, "balanced": None if error else balanced,
            "success": bool(balanced and not error), "tail_max_error_m": None if error else 0.001,
            "fall": None if balanced or error else {"cause": "lean", "t_s": 1.0},
            "error": None if error is None else {"kind": error, "message": ""}, "wall_s": 1.0,
            "cross_track_tolerance_m": 0.05, "cross_track_max_m": cross, "cross_track_rmse_m": cross and cross / 2}


def test_the_cross_track_fraction_counts_balanced_trials_within_the_threshold():
    records = [line(0, cross=0.01), line(1, cross=0.05), line(2, cross=0.06), line(3, cross=0.001, balanced=False),
               line(4, error="timeout"), line(5, error="exception"), line(6, "line", cross=0.02)]
    s = summarize(records)
    # judged: all but the timed-out one (6); within 50 mm and balanced: 0.01, 0.05 (equal counts), 0.02
    assert (s["trials"], s["infrastructure"], s["cross_track_within"]) == (7, 1, 3)
    assert s["cross_track_rate"] == 0.5 and s["cross_track_tolerance_m"] == 0.05
    assert s["cross_track_max_m"]["p50"] == 0.035 and s["cross_track_max_m"]["max"] == 0.06  # of 0.01 0.02 0.05 0.06
    assert s["cross_track_rmse_m"]["max"] == 0.03
    motion = s["by_motion"]["figure8-turns"]
    assert (motion["cross_track_within"], motion["cross_track_rate"]) == (2, 0.4)
    assert s["by_motion"]["line"]["cross_track_rate"] == 1.0
    assert list(s["by_motion"]) == ["line", "figure8-turns"]
    looser = summarize(records, 0.06)
    assert (looser["cross_track_within"], looser["cross_track_rate"]) == (4, 4 / 6)
    text = "\n".join(summary_lines({**s, "delay_s": 0.005}))
    assert "3/6 trials kept the cross-track error <= 50 mm (50.0 %)" in text
    assert "5 ms after it was computed" in text
    assert "2 within 50 mm cross-track" in text


def test_other_robots_summaries_have_no_cross_track_keys():
    s = summarize([{k: v for k, v in line(0, "line", cross=0.0).items() if not k.startswith("cross_track")}])
    assert not any(k.startswith("cross_track") for k in s)
    assert "cross-track" not in "\n".join(summary_lines(s))


def test_cli_runs_a_two_wheeler_study_with_a_delay_and_says_its_cross_track_share(cli_run):
    code, s, records = cli_run
    assert code == 0 and (s["robot"], s["trials"], s["succeeded"]) == ("segway", 4, 4)
    assert (s["delay_s"], s["cross_track_tolerance_m"], s["cross_track_within"], s["cross_track_rate"]) == \
        (0.005, 0.04, 4, 1.0)
    assert s["cross_track_max_m"]["max"] == max(r["cross_track_max_m"] for r in records)


def test_the_study_figure_shows_the_study_s_own_motions():
    pytest.importorskip("matplotlib")
    from shapeplan.view.study_plots import plot_study

    records = [{**line(i, cross=0.01), "inputs": {"mismatch": [0.02 * i, 0.0, 0.0]}} for i in range(3)]
    bottom = plot_study(records).axes[1]
    assert "figure8-turns" in [t.get_text() for t in bottom.get_legend().get_texts()]


def test_planar_keeps_a_two_wheelers_study_along_its_heading(tmp_path):
    """``--planar`` reaches the study's robot: the paper motions along the heading, no cross-track fields."""
    assert Study("segway", trials=1, drive="planar").motions == MOTIONS
    assert Study("segway", trials=1, drive="planar").source.load().differential is None
    out = tmp_path / "planar.jsonl"
    with contextlib.redirect_stdout(io.StringIO()) as printed, contextlib.redirect_stderr(io.StringIO()):
        code = main(["robustness", "segway", "--planar", "--motion", "line", "--trials", "1", "--duration", "1",
                     "--workers", "1", "--out", str(out), "--json"])
    assert code in (0, 1) and json.loads(printed.getvalue())["trials"] == 1
    [record] = read_records(out)
    assert record["motion"] == "line" and not any(field in record for field in CROSS_TRACK_FIELDS)
