"""The warm-up before a worker's first job (sim.warmup): the engines' kernels compiled side by side, one process
per engine, then loaded into the calling process from numba's cache. A fresh worker's start on two cores took
the sum of the engines' compile times (65.5 s here: mass-spring 42.8 s, ANCF 22.7 s) and takes about the longest
(45.0-45.8 s; sixteenth session); tests/service/test_warm_worker.py starts a real worker from an empty cache."""

from __future__ import annotations

import logging

import numba

from sim import jit, warmup


def test_an_engine_whose_process_fails_is_reported_and_the_others_are_compiled():
    assert warmup.compile_in_processes(["mass_spring", "no_such_engine"]) == ["no_such_engine"]


def test_the_warm_up_in_processes_loads_every_engine_here_and_says_which_process_failed(monkeypatch, caplog):
    monkeypatch.setattr(warmup, "usable_cores", lambda: 2)
    monkeypatch.setattr(jit, "cache_is_empty", lambda: True)  # as on a first start
    with caplog.at_level(logging.WARNING, logger="sim.warmup"):
        seconds = warmup.warm_up_in_processes(["mass_spring", "no_such_engine"])
    assert set(seconds) == {"mass_spring"}  # the unknown engine fails here too, logged, as warm_up does
    assert "compiling the kernels of no_such_engine in a process of its own failed" in caplog.text


def test_a_filled_cache_is_loaded_here_without_other_processes(monkeypatch):
    """With the kernels in numba's cache the processes would only load them twice: a warm start took 1.7-2.1 s
    alone and 3.4-3.8 s with them (measured)."""
    monkeypatch.setattr(warmup, "usable_cores", lambda: 2)
    assert not jit.cache_is_empty()  # this test session's start filled it

    def started(*_args):
        raise AssertionError("compile_in_processes was called with a filled cache")

    monkeypatch.setattr(warmup, "compile_in_processes", started)
    assert set(warmup.warm_up_in_processes()) == {"mass_spring", "ancf"}


def test_the_cache_is_empty_until_numba_writes_an_index(monkeypatch, tmp_path):
    monkeypatch.setattr(numba.config, "CACHE_DIR", str(tmp_path))
    assert jit.cache_is_empty()
    (tmp_path / "ancf_0123").mkdir()
    (tmp_path / "ancf_0123" / "kernel.advance-10.py311.nbi").write_bytes(b"")
    assert not jit.cache_is_empty()
