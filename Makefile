# The README's two commands: `make demo` and `make test`. Each creates .venv from
# scratch if it is missing and installs the package with its pinned requirements.
SHELL := /bin/bash
PYTHON ?= python3
VENV ?= .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed
# Install the package itself (its kernel cache refreshes itself: physics/kernel_cache.py).
INSTALL = $(PY) -m pip install --quiet --no-deps --force-reinstall .
OUT ?= demo_out

# DDS stays on this machine: every process that may start rclpy inherits these.
export ROS_AUTOMATIC_DISCOVERY_RANGE := LOCALHOST
export ROS_DOMAIN_ID ?= 42
export MPLBACKEND := Agg

.PHONY: venv test demo bench bench-mc bench-live bench-pairs lint clean

venv: $(STAMP)

$(STAMP): requirements.txt setup.py setup.cfg package.xml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet -r requirements.txt
	$(INSTALL)
	touch $(STAMP)

test: $(STAMP)
	$(INSTALL)
	$(PY) -m pytest -q test

demo: $(STAMP)
	$(INSTALL)
	$(VENV)/bin/para-sim live --config config/two_queue_stick.yaml --out $(OUT)
	$(VENV)/bin/para-sim analyze $(OUT)/two_queue_stick --out $(OUT)/analysis

bench: $(STAMP)
	$(INSTALL)
	$(PY) bench/bench_engine.py
	$(PY) bench/bench_pairs.py
	$(PY) bench/bench_montecarlo.py
	$(PY) bench/bench_live.py

bench-live: $(STAMP)
	$(INSTALL)
	$(PY) bench/bench_live.py

bench-pairs: $(STAMP)
	$(INSTALL)
	$(PY) bench/bench_pairs.py

bench-mc: $(STAMP)
	$(INSTALL)
	$(PY) bench/bench_montecarlo.py

lint: $(STAMP)
	$(PY) -m ruff check para_sim_ros test bench

clean:
	rm -rf $(VENV) build install log $(OUT)
