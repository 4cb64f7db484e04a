"""The same run in this process, on a two-process pool, on any Executor and on a
real local Dask cluster (loopback): identical run directories."""

from __future__ import annotations

import concurrent.futures as cf
from pathlib import Path
from typing import Any

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from gpdsl.cli import main
from gpdsl.evolution import executors as X
from gpdsl.evolution.engine import evolve
from tests.conftest import examples
from tests.evolve_support import WALKER2, assert_same_run, write_program

ARGS = ["--population", "14", "--generations", "4", "--seed", "2"]
OPTIONS: dict[str, Any] = {"population": 14, "generations": 4, "seed": 2}


@pytest.fixture(scope="module")
def program(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return write_program(tmp_path_factory.mktemp("program"))


@pytest.fixture(scope="module")
def inline_run(program: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("inline") / "run"
    evolve(str(program), "walker", "tree", out=out, workers=1, seed_controllers=["trot"],
           **OPTIONS)
    return out


def test_two_processes_give_the_in_process_run(program: Path, inline_run: Path,
                                               tmp_path: Path) -> None:
    out = tmp_path / "run"
    assert main(["evolve", str(program), "--creature", "walker", "--genome", "tree", *ARGS,
                 "--seed-controller", "trot", "--workers", "2", "--out", str(out),
                 "-q"]) == 0
    assert_same_run(out, inline_run)
    timing = (out / "timing.jsonl").read_text()
    assert '"workers": 2' in timing and "2 processes" in timing


def test_any_executor_gives_the_same_run(program: Path, inline_run: Path,
                                         tmp_path: Path) -> None:
    out = tmp_path / "run"
    with cf.ThreadPoolExecutor(3) as pool:
        evolve(str(program), "walker", "tree", out=out, executor=pool,
               seed_controllers=["trot"], **OPTIONS)
        assert pool.submit(abs, -1).result() == 1  # not shut down: it is the caller's
    assert_same_run(out, inline_run)


def test_local_dask_cluster_gives_the_same_run(program: Path, inline_run: Path,
                                               tmp_path: Path) -> None:
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  host="127.0.0.1", dashboard_address=None,
                                  silence_logs=40) as cluster:
        address = cluster.scheduler_address
        assert address.startswith("tcp://127.0.0.1:")
        out = tmp_path / "run"
        assert main(["evolve", str(program), "--creature", "walker", "--genome", "tree",
                     *ARGS, "--seed-controller", "trot", "--out", str(out), "-q",
                     "--executor", "dask://" + address[len("tcp://"):]]) == 0
        with distributed.Client(address) as client:
            assert len(client.scheduler_info()["workers"]) == 2
    assert_same_run(out, inline_run)
    assert "dask tcp://127.0.0.1:" in (out / "timing.jsonl").read_text()


def test_workers_evaluate_source_and_wire_text_exactly_as_the_parent(program: Path) -> None:
    import gpdsl
    from gpdsl.syntax import wire

    module = gpdsl.check(gpdsl.load(program))
    creature = module.creature("walker")
    assert creature is not None
    texts, wires, expected = [], [], []
    for name in ("trot", "march"):
        decl = module.find(name)
        texts.append(gpdsl.format(decl))
        wires.append(wire.encode(decl))  # type: ignore[arg-type]
        r = gpdsl.evaluate(creature, decl)  # type: ignore[arg-type]
        expected.append((r.fitness, r.invalid, r.measures))
    assert X.evaluate_texts(gpdsl.format(creature), "walker", texts, None) == expected
    assert X.evaluate_wire(gpdsl.format(creature), "walker", wires, None) == expected
    # Strict checks change no valid fitness nor measure: they only read the world.
    assert X.evaluate_wire(gpdsl.format(creature), "walker", wires, None, True) == expected


@settings(max_examples=examples(500))
@given(st.integers(0, 5000), st.integers(1, 64))
def test_batches_cover_the_work_evenly(n: int, workers: int) -> None:
    size = X.batch_size(n, workers)
    assert 1 <= size <= X.MAX_BATCH
    tasks = -(-n // size)
    # enough tasks to keep every worker busy, unless batches are already minimal
    assert tasks >= min(n, workers) or size == 1


@pytest.mark.parametrize("text", ["process", "dask://127.0.0.1:8786", "tcp://h:1",
                                  "dask://[::1]:8786"])
def test_executor_addresses_accepted(text: str) -> None:
    assert X.parse_executor(text) == text


@pytest.mark.parametrize("text", ["threads", "dask://host", "dask://:80", "dask://h:0",
                                  "dask://h:99999", "dask://h:x", ""])
def test_executor_addresses_rejected(text: str) -> None:
    with pytest.raises(ValueError):
        X.parse_executor(text)


def test_unreachable_dask_scheduler_is_a_clear_error(tmp_path: Path, capsys) -> None:
    import socket

    with socket.socket() as s:  # a port nobody listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    program = write_program(tmp_path, WALKER2)
    out = tmp_path / "run"
    code = main(["evolve", str(program), "--creature", "walker", "--genome", "tree",
                 "--out", str(out), "-q", "--executor", f"dask://127.0.0.1:{port}"])
    assert code == 1
    err = capsys.readouterr().err
    assert "cannot connect to the Dask scheduler" in err and "Traceback" not in err
    assert not out.exists()


def test_this_process_and_a_pool_count_each_evaluation_once(program: Path) -> None:
    """The end of a generation redoes queued pool batches here: results stay in
    submission order, equal to the inline ones, and progress counts each
    evaluation once whoever finished it first."""
    import threading

    import numpy as np

    import gpdsl
    from gpdsl.evolution.breed import initial_population
    from gpdsl.evolution.options import Options

    creature = gpdsl.check(gpdsl.load(program)).creature("walker")
    assert creature is not None
    names = [f"n{i}" for i in range(12)]
    pop = initial_population(creature, "tree", [], Options().replace(population=12),
                             np.random.default_rng(5), names)
    items = [(ind.text, ind.genotype) for ind in pop]
    inline = X.InlineEvaluator(creature, 1.0).evaluate(items, lambda n: None)
    shared = X.open_evaluator(creature, 1.0, workers=2)
    counted: list[int] = []
    lock = threading.Lock()

    def done(n: int) -> None:
        with lock:
            counted.append(n)

    try:
        for _ in range(3):
            assert shared.evaluate(items, done) == inline
    finally:
        shared.close()  # joins the pool's threads: every callback has run
    assert sum(counted) == 3 * len(items)
