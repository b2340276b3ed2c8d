"""Threads of the batched dynamics: one by default unless the batch is large and the cores idle."""

from __future__ import annotations

import numpy as np
import pytest

import shapeplan
from shapeplan.model import threads as threads_module
from shapeplan.model.threads import rnea_threads


@pytest.fixture
def load(monkeypatch):
    """Set the cores' busy fraction the policy sees."""
    monkeypatch.delenv("SHAPEPLAN_THREADS", raising=False)

    def set_busy(fraction: float) -> None:
        monkeypatch.setattr(threads_module._LOAD, "busy_fraction", lambda: fraction)

    return set_busy


def test_small_batches_run_on_one_thread(load):
    load(0.0)
    assert rnea_threads(threads_module._PARALLEL_MIN - 1) == 1


def test_large_batches_use_two_threads_only_on_idle_cores(load, monkeypatch):
    monkeypatch.setattr(threads_module, "_CORES", 2)
    load(0.0)
    assert rnea_threads(threads_module._PARALLEL_MIN) == 2
    load(threads_module._BUSY_MAX + 0.01)
    assert rnea_threads(10**6) == 1
    monkeypatch.setattr(threads_module, "_CORES", 1)
    load(0.0)
    assert rnea_threads(10**6) == 1


def test_environment_fixes_the_threads(monkeypatch):
    monkeypatch.setenv("SHAPEPLAN_THREADS", "1")
    assert rnea_threads(10**6) == 1
    monkeypatch.setenv("SHAPEPLAN_THREADS", "2")
    assert rnea_threads(1) == 2
    for bad in ("0", "-1", "two", "1.5"):
        monkeypatch.setenv("SHAPEPLAN_THREADS", bad)
        with pytest.raises(shapeplan.InputError, match="SHAPEPLAN_THREADS must be a positive integer") as info:
            rnea_threads(10)
        assert info.value.option == "SHAPEPLAN_THREADS"


def test_busy_fraction_is_the_busy_share_of_the_ticks_between_two_looks(monkeypatch):
    # /proc/stat read twice: 500 of 1000 new ticks busy is half busy; the first look uses the load average
    ticks = iter([(100.0, 1000.0), (600.0, 2000.0)])
    load = threads_module._CoreLoad()
    monkeypatch.setattr(load, "_ticks", lambda: next(ticks))
    monkeypatch.setattr(threads_module.os, "getloadavg", lambda: (0.25 * threads_module._CORES, 0.0, 0.0))
    assert load.busy_fraction() == pytest.approx(0.25, abs=1e-15)
    load._checked = -np.inf  # past the cache's lifetime
    assert load.busy_fraction() == pytest.approx(0.5, abs=1e-15)


def test_one_and_two_threads_give_the_same_dynamics(monkeypatch):
    system = shapeplan.load("cartpole")
    rng = np.random.default_rng(0)
    N = threads_module._PARALLEL_MIN + 3
    q, dq, ddq = (rng.uniform(-0.5, 0.5, (N, system.n)) for _ in range(3))
    out = {}
    for threads in ("1", "2"):
        monkeypatch.setenv("SHAPEPLAN_THREADS", threads)
        out[threads] = system.inverse_dynamics(q, dq, ddq)
    np.testing.assert_array_equal(out["1"], out["2"])


def test_cli_reports_a_bad_thread_count_as_bad_input(monkeypatch, capsys):
    from shapeplan.cli import main

    monkeypatch.setenv("SHAPEPLAN_THREADS", "many")
    assert main(["plan", "cartpole", "line"]) == 2
    assert "SHAPEPLAN_THREADS" in capsys.readouterr().err
