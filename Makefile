# stipp: one entry point for setup, the survey demo, tests and benchmarks.
# Every target runs through tools/stipp_env.sh (venv, workspace overlay, DDS on loopback).
SHELL := /bin/bash
RUN := tools/run.sh
# Options of the survey demo, e.g. make survey SURVEY_ARGS="--robots 2" (tools/survey_demo.py --help).
SURVEY_ARGS ?=

.PHONY: setup survey test test-fast test-fuzz-long lint bench lock clean

setup:  ## venv + pinned deps + colcon build (idempotent)
	@tools/setup.sh

survey: setup  ## the main job: a full simulated survey through the ROS 2 node graph, recorded and evaluated
	@$(RUN) python tools/survey_demo.py $(SURVEY_ARGS)

test: setup  ## every test (lint, core, ROS graph); fails on "no tests collected"
	@$(RUN) tools/pytest_strict.sh tests -m "not fuzz_long"

test-fast: setup  ## the core tests only (no ROS processes)
	@$(RUN) tools/pytest_strict.sh tests -m "not ros and not slow and not fuzz_long"

test-fuzz-long: setup  ## the long property-based fuzzing runs (>= 60 s live, issue 16)
	@$(RUN) tools/pytest_strict.sh tests/reliability/test_fuzz.py -m fuzz_long -s

lint: setup
	@$(RUN) ruff check src tests tools benchmarks

bench: setup  ## all benchmarks (minutes; medians and ratios)
	@$(RUN) python benchmarks/bench_information_gain.py
	@$(RUN) python benchmarks/bench_advection_diffusion.py
	@$(RUN) python benchmarks/bench_planner.py
	@$(RUN) python benchmarks/bench_bounded_gp.py
	@$(RUN) python benchmarks/bench_mapper_load.py --duration 60

lock:  ## regenerate requirements.lock from requirements.in in a scratch venv
	rm -rf /tmp/stipp-lock-venv && python3.11 -m venv /tmp/stipp-lock-venv
	/tmp/stipp-lock-venv/bin/pip install -r requirements.in
	/tmp/stipp-lock-venv/bin/python tools/make_lock.py > requirements.lock

clean:
	rm -rf build install log
