"""Robustness studies: per-trial seeds, identical lines from every engine, resume, dead and hung workers."""

from __future__ import annotations

import io
import json
import subprocess
import sys

import numpy as np
import pytest

import shapeplan
from shapeplan.loop import robustness
from shapeplan.loop.robustness import engines
from shapeplan.cli import main
from shapeplan.planning.trajectories import paper_motion
from shapeplan.view.study_plots import plot_study
from shapeplan.loop.robustness import (
    PUSH_MIN_FRACTION,
    SUCCESS_ERROR_M,
    ProgressBar,
    Study,
    draw,
    push_window,
    read_records,
    run_study,
    run_trial,
    summarize,
)

#: Tiny trials: the cart-pole on the line and the circle, 0.3 s each (about 0.1 s of simulation).
STUDY = Study("cartpole", trials=4, seed=3, motions=("line", "circle"), duration=0.3)
CLI = ["robustness", "cartpole", "--motion", "line", "--motion", "circle", "--trials", "4", "--seed", "3",
       "--duration", "0.3"]


def without_wall_time(records):
    return [{k: v for k, v in r.items() if k != "wall_s"} for r in sorted(records, key=lambda r: r["id"])]


@pytest.fixture(scope="module")
def reference():
    """The study's lines, computed in this process, one trial after another."""
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("SHAPEPLAN_THREADS", "1")  # as in every worker
        return [run_trial(STUDY, i) for i in range(STUDY.trials)]


def _local_cluster():
    """Two single-threaded Dask workers on the loopback; a task that kills a worker fails at once."""
    dask = pytest.importorskip("dask")
    distributed = pytest.importorskip("distributed")
    with dask.config.set({"distributed.scheduler.allowed-failures": 0}):
        with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                                      dashboard_address=None) as local:
            yield local


@pytest.fixture(scope="module")
def cluster():
    """One cluster for the tests that leave it whole."""
    yield from _local_cluster()


# --- draws ---


def test_a_trial_draws_from_its_own_spawned_seed():
    for index in (0, 2, 3):
        rng = np.random.default_rng(np.random.SeedSequence(3).spawn(4)[index])
        mismatch = rng.uniform(-0.2, 0.2, size=3)
        assert draw(STUDY, index).mismatch == tuple(mismatch)
        assert draw(STUDY, index).noise == rng.uniform(0.0, 1e-3)
    bigger = Study("cartpole", trials=1000, seed=3, motions=("line", "circle"), duration=0.3)
    assert draw(bigger, 2) == draw(STUDY, 2)  # trial 2 does not depend on how many trials there are
    assert draw(Study("cartpole", trials=4, seed=4), 2) != draw(STUDY, 2)


def test_draws_fill_their_ranges():
    study = Study("cartpole", trials=400, seed=0, mismatch=0.1, noise=2e-3, push_max=0.5)
    drawn = [draw(study, i) for i in range(study.trials)]
    mismatch = np.array([d.mismatch for d in drawn])
    assert np.abs(mismatch).max() <= 0.1 and np.abs(mismatch).max() > 0.099
    assert abs(mismatch.mean()) < 0.01  # centred: 1200 uniforms of sd 0.058, sd of the mean 0.0017
    pushes = np.array([d.push_per_kg for d in drawn])
    assert pushes.min() >= PUSH_MIN_FRACTION * 0.5 and pushes.max() <= 0.5
    assert max(d.noise for d in drawn) <= 2e-3


def test_push_window_is_the_benchmarks_for_full_runs():
    circle, line = robustness.nominal_plan("cartpole", "circle"), robustness.nominal_plan("cartpole", "line")  # the study's plans
    # two laps of the 20 s circle: pushes in the first 15 s, 5 s before the judged last lap
    assert push_window(circle, 40.0) == (0.0, 15.0)
    # the whole line plan (22 s with pre- and post-actuation): the benchmark's table says [0.0, 6.6]
    lo, hi = push_window(line, float(line.t[-1] - line.t[0]))
    assert lo == 0.0 and hi == pytest.approx(6.6, abs=0.05)
    # a run shorter than a lap is judged whole: the push lands in its first half
    assert push_window(circle, 0.3) == (0.0, pytest.approx(0.15, abs=1e-12))
    # a short line run ends in the pre-actuation: the push lands before the last 20 %, with time to recover
    lo, hi = push_window(line, 2.0)
    assert lo == line.t[0] and lo < hi < line.t[0] + 0.8 * 2.0


# --- one trial ---


def test_a_quiet_trial_is_simulate_on_the_nominal_model():
    quiet = Study("cartpole", trials=1, motions=("line",), mismatch=0.0, noise=0.0, push_max=0.0, duration=0.3)
    line = run_trial(quiet, 0)
    system = shapeplan.load("cartpole")
    r = shapeplan.simulate(system, shapeplan.plan(system, paper_motion("line"), motion="line"), duration=0.3)
    assert line["inputs"]["impulse"] is None and line["inputs"]["mismatch"] == [0.0, 0.0, 0.0]
    assert line["balanced"] is True and line["error"] is None
    assert line["tail_max_error_m"] == r.tail_max_error_m
    assert line["rmse_m"] == r.rmse_m
    assert line["success"] == (r.tail_max_error_m < SUCCESS_ERROR_M)


def test_a_trial_line_holds_its_draws_and_its_push(reference):
    line = reference[1]
    drawn = draw(STUDY, 1)
    assert (line["id"], line["motion"], line["seed"]) == (1, "circle", 3)
    assert line["inputs"]["mismatch"] == list(drawn.mismatch)
    assert line["inputs"]["noise"] == drawn.noise
    # cart-pole: 1.1 kg in all, a planar robot, so one impulse component of the drawn size
    assert abs(line["inputs"]["impulse"][0]) == pytest.approx(drawn.push_per_kg * 1.1, rel=1e-12)
    assert 0.0 <= line["inputs"]["push_time_s"] <= 0.15
    assert line["fall"] is None and line["balanced"] is True
    assert 0 < line["tail_max_error_m"] <= line["max_error_m"]
    json.dumps(line, allow_nan=False)


def test_a_fall_is_recorded_with_its_cause_and_time():
    # pushes of 0.8-2 m/s x mass knock the cart-pole over (it survives 0.1 m/s x mass)
    shoved = Study("cartpole", trials=2, motions=("circle",), push_max=2.0, duration=1.0)
    for index in range(shoved.trials):
        line = run_trial(shoved, index)
        assert line["balanced"] is False and line["success"] is False
        assert line["fall"]["cause"] == "lean"
        # the fall comes after the push, within the run, and the message says when
        assert line["inputs"]["push_time_s"] < line["fall"]["t_s"] <= 1.0
        assert f"fell at t = {line['fall']['t_s']:.3f} s" in line["message"]
    assert summarize([run_trial(shoved, 0)])["falls"] == {"lean": 1}


# --- engines ---


def test_two_workers_write_the_lines_of_one_process(tmp_path, reference, capsys):
    # (one worker: test_resume_runs_only_the_missing_trials; a Dask cluster: the next test)
    pytest.importorskip("matplotlib")
    figure = tmp_path / "study.png"
    assert main([*CLI, "--out", str(tmp_path / "two.jsonl"), "--workers", "2", "--json", "--plot", str(figure)]) in (0, 1)
    captured = capsys.readouterr()
    summary = json.loads(captured.out)
    assert "trials," not in captured.err  # no progress bar when stderr is not a terminal
    assert figure.read_bytes()[:4] == b"\x89PNG"
    assert without_wall_time(read_records(tmp_path / "two.jsonl")) == without_wall_time(reference)
    assert summary["trials"] == 4 and summary["succeeded"] == sum(r["success"] for r in reference)


def test_the_embedded_engine_does_not_import_dask(tmp_path):
    probe = ("import sys\n"
             "from shapeplan.loop.robustness import Study, run_study\n"
             "if __name__ == '__main__':\n"
             f"    lines = run_study(Study('cartpole', trials=1, motions=('circle',), duration=0.05), {str(tmp_path / 's.jsonl')!r})\n"
             "    print(len(lines), 'distributed' in sys.modules, 'dask' in sys.modules)\n")
    script = tmp_path / "probe.py"
    script.write_text(probe)
    result = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=120, check=True)
    assert result.stdout.split() == ["1", "False", "False"]


def test_a_dask_cluster_writes_the_same_lines(tmp_path, reference, cluster, capsys):
    out = tmp_path / "dask.jsonl"
    main([*CLI, "--out", str(out), "--scheduler", cluster.scheduler_address, "--json"])
    assert json.loads(capsys.readouterr().out)["trials"] == 4
    assert without_wall_time(read_records(out)) == without_wall_time(reference)


def test_a_dead_and_a_hung_worker_cost_only_their_trials(tmp_path, reference):
    records = run_study(STUDY, tmp_path / "faults.jsonl", workers=2, trial_timeout=2.0,
                        inject={1: "exit", 2: "hang"})
    errors = {r["id"]: r["error"]["kind"] for r in records if r["error"]}
    assert errors == {1: "worker-died", 2: "timeout"}
    assert records[2]["wall_s"] >= 2.0 and records[1]["success"] is False
    assert records[2]["inputs"] == reference[2]["inputs"]  # an error line still says what the trial drew
    kept = [r for r in records if r["id"] in (0, 3)]
    assert without_wall_time(kept) == without_wall_time([reference[0], reference[3]])
    assert summarize(records)["errors"] == {"worker-died": 1, "timeout": 1}


def test_dask_dead_and_hung_workers_cost_only_their_trials(tmp_path, reference, cluster):
    records = run_study(STUDY, tmp_path / "faults.jsonl", scheduler=cluster.scheduler_address, trial_timeout=2.0,
                        inject={0: "exit", 3: "hang"})
    assert {r["id"]: r["error"]["kind"] for r in records if r["error"]} == {0: "worker-died", 3: "timeout"}
    kept = [r for r in records if r["id"] in (1, 2)]
    assert without_wall_time(kept) == without_wall_time([reference[1], reference[2]])


# --- the study file ---


def test_resume_runs_only_the_missing_trials(tmp_path, reference, capsys):
    out = tmp_path / "study.jsonl"
    head = "".join(json.dumps(r) + "\n" for r in reference[:2])
    out.write_text(head + '{"id": 2, "robot": "cartp')  # the run stopped while writing trial 2
    assert main([*CLI, "--out", str(out), "--resume", "--workers", "1", "--json"]) in (0, 1)
    assert json.loads(capsys.readouterr().out)["trials"] == 4
    text = out.read_text()
    assert text.startswith(head)  # trials 0 and 1 were kept as they were, not run again
    assert without_wall_time(read_records(out)) == without_wall_time(reference)
    # nothing left to run: the file stays as it is
    assert main([*CLI, "--out", str(out), "--resume", "--json"]) in (0, 1)
    assert out.read_text() == text


def test_resume_refuses_the_file_of_another_study(tmp_path, reference, capsys):
    out = tmp_path / "study.jsonl"
    out.write_text("".join(json.dumps(r) + "\n" for r in reference[:2]))
    before = out.read_text()
    assert main([*CLI[:-4], "--seed", "4", "--duration", "0.3", "--out", str(out), "--resume"]) == 2
    assert "--resume" in capsys.readouterr().err
    assert out.read_text() == before


def test_an_existing_study_file_is_not_overwritten(tmp_path, capsys):
    out = tmp_path / "study.jsonl"
    out.write_text("mine\n")
    assert main([*CLI, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "exists" in err and "--resume" in err and "--force" in err
    assert out.read_text() == "mine\n"
    assert main([*CLI, "--out", str(out), "--resume"]) == 2  # not a study's lines either
    assert "not a trial line" in capsys.readouterr().err and out.read_text() == "mine\n"


@pytest.mark.parametrize("extra, flag", [
    (["--trials", "0"], "--trials"),
    (["--trials", "1000000000000"], "--trials"),
    (["--workers", "100000"], "--workers"),
    (["--motion", "spiral"], "--motion"),
    (["--mismatch", "1.5"], "--mismatch"),
    (["--noise", "-1e-3"], "--noise"),
    (["--workers", "0"], "--workers"),
    (["--trial-timeout", "0"], "--trial-timeout"),
    (["--trial-timeout", "1e300"], "--trial-timeout"),
    (["--scheduler", "localhost:8786"], "--scheduler"),
    (["--scheduler", "tcp://127.0.0.1:1"], "--scheduler"),  # nothing listens there
])
def test_bad_input_exits_2_naming_the_option(tmp_path, capsys, monkeypatch, extra, flag):
    monkeypatch.setattr(engines, "CONNECT_TIMEOUT_S", 1.0)
    out = tmp_path / "study.jsonl"
    assert main([*CLI, *extra, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert flag in err and "Traceback" not in err
    assert not out.exists()


def test_minus_zero_is_zero():
    study = Study("cartpole", trials=1, mismatch=-0.0, noise=-0.0, push_max=-0.0)
    assert (study.mismatch, study.noise, study.push_max) == (0.0, 0.0, 0.0)
    assert draw(study, 0).mismatch == (0.0, 0.0, 0.0) and draw(study, 0).noise == 0.0


def test_unknown_robot_exits_2(tmp_path, capsys):
    assert main(["robustness", "no_such_robot", "--trials", "1", "--out", str(tmp_path / "s.jsonl")]) == 2
    assert "no_such_robot" in capsys.readouterr().err


# --- what a study found ---


def line(index, motion="line", *, tail=None, fall=None, error=None, mismatch=(0.1, 0.0, 0.0)):
    balanced = None if error else fall is None
    return {"id": index, "motion": motion, "inputs": {"mismatch": list(mismatch)}, "balanced": balanced,
            "success": bool(balanced and tail < SUCCESS_ERROR_M), "tail_max_error_m": tail,
            "fall": None if fall is None else {"cause": fall, "t_s": 1.0},
            "error": None if error is None else {"kind": error, "message": ""}, "wall_s": 1.0 + index}


def test_summary_counts_and_percentiles():
    records = [line(0, tail=0.001), line(1, tail=0.003), line(2, "circle", tail=0.05), line(3, "circle", fall="lean"),
               line(4, error="timeout"), line(5, tail=0.002, mismatch=(0.0, -0.15, 0.0))]
    s = summarize(records)
    assert (s["trials"], s["succeeded"], s["missed"], s["infrastructure"]) == (6, 3, 1, 1)
    assert s["success_rate"] == pytest.approx(0.6, abs=1e-15)  # the timed-out trial is the infrastructure's
    assert s["falls"] == {"lean": 1} and s["errors"] == {"timeout": 1}
    # balanced trials' errors 0.001, 0.002, 0.003, 0.05: median 0.0025, max 0.05
    assert s["tail_error_m"]["p50"] == pytest.approx(0.0025, abs=1e-15)
    assert s["tail_error_m"]["max"] == 0.05
    assert s["by_motion"]["circle"]["trials"] == 2 and s["by_motion"]["circle"]["succeeded"] == 0
    assert s["trial_wall_s"]["total"] == pytest.approx(21.0, abs=1e-12)
    text = "\n".join(robustness.summary_lines(s))
    assert "3/5 trials succeeded (60.0 %)" in text and "1 lean" in text and "1 timeout" in text
    assert "1 more without a result because of the infrastructure (run them again with --resume)" in text


def test_figure_shows_success_rate_against_model_error(tmp_path):
    pytest.importorskip("matplotlib")
    import matplotlib

    matplotlib.use("Agg")
    # magnitudes 0.1 (2 successes, 1 fall) and 0.2 (1 miss): rates 2/3 and 0
    records = [line(0, tail=0.001, mismatch=(0.1, 0, 0)), line(1, tail=0.002, mismatch=(0, -0.1, 0)),
               line(2, fall="lean", mismatch=(0, 0, 0.1)), line(3, tail=0.05, mismatch=(0.2, 0, 0)),
               line(4, error="worker-died", mismatch=(0.2, 0, 0))]
    fig = plot_study(records, bins=2)
    heights = [bar.get_height() for bar in fig.axes[0].patches]
    assert heights == pytest.approx([100 * 2 / 3, 0.0], abs=1e-9)
    from shapeplan.view.plots import save_figure

    path = save_figure(fig, tmp_path / "study.png")
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_progress_bar_counts_trials():
    stream = io.StringIO()
    bar = ProgressBar(stream=stream)
    bar({"success": True}, 3, 4)  # resumed: two trials were in the file already
    assert stream.getvalue().endswith("] 3/4 trials, 0 not succeeded, 0 s left ")
    assert "#" * 22 + "." * 8 in stream.getvalue()
    bar({"success": False}, 4, 4)
    assert stream.getvalue().endswith("4/4 trials, 1 not succeeded, 0 s left \n")


# --- infrastructure: lost workers are not robot failures ---


def _children() -> list[int]:
    """Process ids of the embedded engine's workers: this process's spawned children (not the resource tracker)."""
    import os
    from pathlib import Path

    me, out = os.getpid(), []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
            command = (stat.parent / "cmdline").read_bytes()
        except OSError:
            continue
        if int(fields[1]) == me and b"spawn_main" in command and b"resource_tracker" not in command:
            out.append(int(stat.parent.name))
    return out


@pytest.fixture
def fresh_cluster():
    """A cluster of its own for a test that takes it apart."""
    yield from _local_cluster()


LONG = Study("cartpole", trials=40, seed=3, motions=("line",), duration=0.3)


def test_a_cluster_whose_workers_all_go_stops_in_bounded_time_keeping_its_trials(tmp_path, fresh_cluster, capsys):
    import threading
    import time

    out = tmp_path / "gone.jsonl"
    started = time.monotonic()
    gone = lambda record, done, total: done == 3 and threading.Thread(target=fresh_cluster.scale, args=(0,)).start()
    with pytest.raises(shapeplan.errors.InfrastructureError,
                       match=r"cannot run trials for 1\d s: it has no worker left; start workers with `dask worker "
                             r"tcp://127\.0\.0\.1:\d+`; the \d+ of 40 trials finished are in .*gone\.jsonl: continue "
                             r"with --resume"):
        run_study(LONG, out, scheduler=fresh_cluster.scheduler_address, progress=gone)
    assert time.monotonic() - started < robustness.NO_WORKER_S + 30  # not the 140 s of silence it once was
    kept = [r for r in read_records(out) if not robustness.is_infrastructure(r)]
    assert len(kept) >= 3  # the finished trials stay, as they were computed
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("SHAPEPLAN_THREADS", "1")
        assert without_wall_time(kept[:3]) == without_wall_time([run_trial(LONG, r["id"]) for r in kept[:3]])
    # workers back: --resume runs what is missing and what the lost workers took with them
    fresh_cluster.scale(2)
    fresh_cluster.wait_for_workers(2)
    records = run_study(LONG, out, scheduler=fresh_cluster.scheduler_address, resume=True)
    assert [r["id"] for r in records] == list(range(40))
    assert not any(robustness.is_infrastructure(r) or r["error"] for r in records)


def test_the_cli_says_the_cluster_is_gone_and_exits_2(tmp_path, fresh_cluster, capsys, monkeypatch):
    import threading

    original = robustness.run_study

    def losing(*args, **kwargs):
        kwargs["progress"] = lambda r, done, t: done == 1 and threading.Thread(target=fresh_cluster.scale,
                                                                              args=(0,)).start()
        return original(*args, **kwargs)

    monkeypatch.setattr(robustness, "run_study", losing)
    out = tmp_path / "cli.jsonl"
    code = main(["robustness", "cartpole", "--motion", "line", "--trials", "40", "--seed", "3", "--duration", "0.3",
                 "--out", str(out), "--scheduler", fresh_cluster.scheduler_address])
    assert code == 2
    err = capsys.readouterr().err
    assert "it has no worker left" in err and "continue with --resume" in err
    assert read_records(out)


def test_a_lost_worker_is_the_infrastructure_s_and_resume_runs_its_trial_again(tmp_path, fresh_cluster, capsys):
    import os
    import signal
    import threading
    import time

    import distributed

    out = tmp_path / "one.jsonl"
    study = Study("cartpole", trials=12, seed=3, motions=("line",), duration=0.3)
    spy = distributed.Client(fresh_cluster.scheduler_address, set_as_default=False)
    killed = []

    def kill_the_stuck_worker():
        # trial 3 hangs (injected); the worker that keeps the same task for a second is the one holding it
        first = {w: set(k) for w, k in spy.processing().items()}
        time.sleep(1.0)
        stuck = [w for w, keys in spy.processing().items() if keys and set(keys) == first.get(w)]
        pid = spy.run(os.getpid, workers=stuck[:1])[stuck[0]]
        os.kill(pid, signal.SIGKILL)  # the worker process dies, as an out-of-memory kill would do it
        killed.append(stuck[0])

    def progress(record, done, total):
        if done == 5 and not killed:
            threading.Thread(target=kill_the_stuck_worker).start()

    try:
        records = run_study(study, out, scheduler=fresh_cluster.scheduler_address, progress=progress,
                            inject={3: "hang"})
    finally:
        spy.close()
    assert killed
    lost = [r for r in records if robustness.is_infrastructure(r)]
    assert [r["id"] for r in lost] == [3] and lost[0]["error"]["kind"] == "worker-died"
    s = summarize(records)
    judged = [r for r in records if not robustness.is_infrastructure(r)]
    assert s["infrastructure"] == 1 and s["trials"] == 12
    # what the infrastructure lost is not a robot failure: the rate is over the trials with a result
    assert s["success_rate"] == pytest.approx(sum(r["success"] for r in judged) / 11, abs=1e-15)
    again = run_study(study, out, scheduler=fresh_cluster.scheduler_address, resume=True)
    assert not any(robustness.is_infrastructure(r) or r["error"] for r in again)
    assert without_wall_time([r for r in again if r["id"] != 3]) == without_wall_time(judged)
    assert len(out.read_text().splitlines()) == 13  # only trial 3 ran again


def test_a_killed_local_worker_is_the_infrastructure_s_and_resume_reruns_only_that(tmp_path, reference):
    import os
    import signal

    out = tmp_path / "killed.jsonl"
    killed = []

    def kill(record, done, total):
        if done == 1 and not killed:
            for pid in _children():
                try:
                    os.kill(pid, signal.SIGKILL)
                    killed.append(pid)
                except ProcessLookupError:
                    pass

    study = Study("cartpole", trials=6, seed=3, motions=("line", "circle"), duration=0.3)
    records = run_study(study, out, workers=2, progress=kill)
    assert killed
    lost = {r["id"] for r in records if robustness.is_infrastructure(r)}
    assert lost and all(r["error"]["kind"] == "worker-died" and r["infrastructure"] for r in records if r["id"] in lost)
    # a robot failure is never run again: mark one trial as fallen, then resume
    lines = [json.loads(text) for text in out.read_text().splitlines()]
    fallen = next(r for r in lines if r["id"] not in lost)
    fallen.update(balanced=False, success=False, fall={"cause": "lean", "t_s": 0.1})
    out.write_text("".join(json.dumps(r) + "\n" for r in lines))
    again = run_study(study, out, workers=2, resume=True)
    assert {r["id"] for r in again if robustness.is_infrastructure(r) or r["error"]} == set()
    assert next(r for r in again if r["id"] == fallen["id"])["fall"] == {"cause": "lean", "t_s": 0.1}
    assert len(again) == 6 and len(out.read_text().splitlines()) == 6 + len(lost)  # only the lost ones ran again
