"""The driver loop of ``run_suite``: rows as episodes return, Ctrl-C, one retry, engine options."""

from __future__ import annotations

import json
import logging
import os
import sys
import textwrap
import time

import pytest
from stipp_testing import Process, wait_for

from stipp_planner.errors import ConfigError
from stipp_planner.experiments.cli import main
from stipp_planner.experiments.engine_factory import make_engine
from stipp_planner.experiments.runner import episode_key, read_episodes, run_suite
from stipp_planner.experiments.suites import Scenario, Setting, Suite
from stipp_planner.planning.config import PlannerConfig

# The quick suite's advection half with 3 episodes per planner: 9 informed episodes of 0.2 to
# 0.7 s here and a coverage run, in process (workers=1) or on a pool of 2. Iteration caps bind,
# so a recomputed episode is equal.
SERIAL_SCRIPT = textwrap.dedent("""
    import json, sys
    from stipp_planner.experiments.runner import run_suite
    from stipp_planner.experiments.suites import Suite, advection_scenario
    if __name__ == "__main__":  # the pool's spawned workers import this file too
        sc = advection_scenario(quick=True)
        suite = Suite("serial", (sc,), episodes=3, seed=5, fit_iterations=2,
                      fit_dense_points=10).with_max_wall_time(600.0)
        try:
            report = run_suite(suite, sys.argv[1], workers=int(sys.argv[2]), progress=False)
        except KeyboardInterrupt:
            print("interrupted", flush=True)
            sys.exit(130)
        print(json.dumps({"computed": report.computed, "skipped": report.skipped,
                          "failed": report.failed, "dask": "dask" in sys.modules,
                          "distributed": "distributed" in sys.modules}), flush=True)
""")
SERIAL_TOTAL = 3 * 3 + 1


@pytest.mark.parametrize("workers", [1, pytest.param(2, marks=pytest.mark.slow)])
def test_rows_are_written_as_episodes_finish_ctrl_c_stops_the_run_and_it_resumes(
        tmp_path, workers: int) -> None:
    script = tmp_path / "serial.py"
    script.write_text(SERIAL_SCRIPT)
    out = tmp_path / "run"
    csv_path = out / "episodes.csv"
    seen: list[int] = []

    def rows_now() -> int:
        n = len(read_episodes(csv_path))
        if not seen or seen[-1] != n:
            seen.append(n)
        return n

    argv = [sys.executable, str(script), str(out), str(workers)]
    with Process(argv, tmp_path / "first.log") as proc:
        # A row is in the CSV while later episodes are still to run (--workers 1 used to run
        # everything inside submit and write every row at the end).
        wait_for(lambda: rows_now() >= 1 or not proc.alive(), 120.0, "the first CSV row")
        assert proc.alive(), proc.output()
        assert 1 <= seen[-1] <= SERIAL_TOTAL - 3, seen
        tic = time.monotonic()
        rc = proc.interrupt(timeout=15.0)
        stopped_in = time.monotonic() - tic
        # The pool's workers are in the driver's process group: none outlives it.
        wait_for(lambda: not _group_alive(proc.popen.pid), 15.0, "the pool workers to exit")
    text = (tmp_path / "first.log").read_text()
    assert rc == 130, text
    assert "interrupted" in text and "Traceback" not in text
    # Ctrl-C ends the run, not just the current episode: no episode is added after it.
    written = read_episodes(csv_path)
    assert len(written) < SERIAL_TOTAL, (len(written), stopped_in)
    before = csv_path.read_bytes()
    runs = [json.loads(ln) for ln in (out / "runs.jsonl").read_text().splitlines()]
    assert runs[-1]["interrupted"] is True and runs[-1]["computed"] == len(written)

    with Process(argv, tmp_path / "second.log") as proc:
        wait_for(lambda: not proc.alive(), 180.0, "the resumed run to finish")
    text = (tmp_path / "second.log").read_text()
    assert proc.popen.returncode == 0, text
    result = json.loads(text.strip().splitlines()[-1])
    assert result == {"computed": SERIAL_TOTAL - len(written), "skipped": len(written),
                      "failed": 0, "dask": False, "distributed": False}
    rows = read_episodes(csv_path)
    assert len({episode_key(r) for r in rows}) == len(rows) == SERIAL_TOTAL
    assert csv_path.read_bytes().startswith(before)  # resumed after, nothing rewritten
    runs = [json.loads(ln) for ln in (out / "runs.jsonl").read_text().splitlines()]
    assert runs[-1]["interrupted"] is False


def _group_alive(pgid: int) -> bool:
    try:
        os.killpg(pgid, 0)
    except ProcessLookupError:
        return False
    return True


def _lake_suite() -> Suite:
    cfg = PlannerConfig(t_max=20.0, grid_nx=4, grid_ny=4, grid_nt=4, max_iterations=4,
                        coverage_observations=5, coverage_path_length=300.0)
    sc = Scenario("lake", cfg, "circle", (Setting(30.0, 20.0),), "map units", "time units")
    return Suite("lake", (sc,), planners=("IIG",), episodes=1, fit_iterations=2,
                 fit_dense_points=10)


def test_a_failed_task_is_reported_with_its_error_and_retried_once(tmp_path, caplog) -> None:
    with caplog.at_level(logging.WARNING, logger="stipp_planner.experiments.runner"):
        report = run_suite(_lake_suite(), tmp_path, workers=1, progress=False)
    # The fit and the episode fail twice each; the coverage run waits for the episode.
    assert (report.computed, report.fits, report.retried, report.failed, report.missing) == (
        0, 0, 2, 2, 1)
    log = (tmp_path / "errors.log").read_text()
    for label in ("episode lake/ls30-lt20/IIG/0", "fit lake"):
        for attempt in (1, 2):
            assert (f"--- {label}: attempt {attempt} of 2: ConfigError: unknown scenario "
                    "'lake'") in log
    assert log.count("Traceback (most recent call last)") == 4
    messages = [r.getMessage() for r in caplog.records]
    assert "episode lake/ls30-lt20/IIG/0 failed (ConfigError: unknown scenario 'lake'; " \
        "expected one of ['advection_diffusion', 'ocean', 'netcdf'] (or an alias: " \
        "['advection'])); retrying it once" in messages
    assert any(m.startswith("fit lake failed again (ConfigError") for m in messages)
    runs = json.loads((tmp_path / "runs.jsonl").read_text())
    assert (runs["retried"], runs["failed"], runs["interrupted"]) == (2, 2, False)


def test_engine_options_are_checked(tmp_path, capsys) -> None:
    with pytest.raises(ConfigError, match="unknown engine 'spark'"):
        make_engine("spark")
    with pytest.raises(ConfigError, match="engine 'dask' needs the scheduler's address"):
        make_engine("dask")
    with pytest.raises(ConfigError, match="workers is for the process engine"):
        make_engine("dask", workers=2, address="tcp://127.0.0.1:1")
    with pytest.raises(ConfigError, match="address 'tcp://127.0.0.1:1' is for engine 'dask'"):
        make_engine("process", address="tcp://127.0.0.1:1")
    with pytest.raises(ConfigError, match="workers must be a positive integer, got -1"):
        make_engine("process", workers=-1)
    assert main(["run", "quick", "--engine", "dask", "--out", str(tmp_path / "q")]) == 2
    assert "engine 'dask' needs the scheduler's address" in capsys.readouterr().err
    assert not (tmp_path / "q").exists()


def test_an_unreachable_scheduler_is_a_clear_error() -> None:
    from stipp_planner.experiments.dask_engine import DaskEngine

    # Port 1 on loopback: nothing listens there, the connection is refused at once.
    with pytest.raises(ConfigError, match=r"could not connect to the Dask scheduler at "
                       r"'tcp://127.0.0.1:1' within 2 s .*start one with `dask scheduler`"):
        DaskEngine("tcp://127.0.0.1:1", timeout=2.0)
