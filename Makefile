# The README's two commands: `make demo` and `make test`. Each creates .venv from
# scratch if it is missing and installs the package with its pinned requirements.
SHELL := /bin/bash
PYTHON ?= python3
VENV ?= .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed
# Install the package itself (its kernel cache refreshes itself: physics/kernel_cache.py).
# setuptools builds in build/lib and reuses it: a module moved or deleted would be installed again.
INSTALL = rm -rf build/lib && $(PY) -m pip install --quiet --no-deps --force-reinstall .
OUT ?= demo_out
# The suite's workers: most of a test's wall time is waiting (DDS discovery, nodes starting), so
# more workers than cores pays; each has its own DDS domain (test/conftest.py).
TEST_WORKERS ?= 4

# DDS stays on this machine: every process that may start rclpy inherits these.
export ROS_AUTOMATIC_DISCOVERY_RANGE := LOCALHOST
export ROS_DOMAIN_ID ?= 42
export MPLBACKEND := Agg

.PHONY: venv test check demo bench bench-cold bench-mc bench-live bench-pairs bench-formation lint clean

venv: $(STAMP)

$(STAMP): requirements.txt setup.py setup.cfg package.xml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet -r requirements.txt
	touch $(STAMP)

# The package is reinstalled only when its files changed; after a reinstall every kernel is
# compiled (or loaded) once, in one process, before the parallel suite: a changed kernel source
# empties numba's cache (physics/kernel_cache.py), and four workers compiling the same kernels
# at once would each pay for it and overwrite each other's cache index.
PKG_FILES := $(shell find para_sim_ros config resource -type f -not -path '*/__pycache__/*') setup.py setup.cfg \
	package.xml
PKG_STAMP := $(VENV)/.package
WARM_STAMP := $(VENV)/.kernels
TF_STAMP := $(VENV)/.tf2_msgs

$(PKG_STAMP): $(STAMP) $(TF_STAMP) $(PKG_FILES)
	$(INSTALL)
	touch $(PKG_STAMP)

# The vendored tf2_msgs (TFMessage for /tf and /tf_static) built into the venv from the ROS
# wheels, once (~15 s): the wheels' CMake exports pointed at this venv's headers, then a plain
# CMake + Ninja build installed into the venv, where rclpy finds it with no environment.
TF_BUILD := build/tf2_msgs
$(TF_STAMP): $(STAMP) $(wildcard interfaces/tf2_msgs/* interfaces/tf2_msgs/msg/*) interfaces/fix_cmake_paths.py
	$(PY) interfaces/fix_cmake_paths.py
	rm -rf $(TF_BUILD)
	$(VENV)/bin/cmake -G Ninja -S interfaces/tf2_msgs -B $(TF_BUILD) -DCMAKE_MAKE_PROGRAM=$(abspath $(VENV))/bin/ninja \
		-DCMAKE_INSTALL_PREFIX=$(abspath $(VENV)) -DCMAKE_PREFIX_PATH=$(abspath $(VENV)) \
		-DPython3_EXECUTABLE=$(abspath $(PY)) -DBUILD_TESTING=OFF > $(VENV)/tf2_msgs-build.log 2>&1 \
		|| { tail -30 $(VENV)/tf2_msgs-build.log; exit 1; }
	$(VENV)/bin/cmake --build $(TF_BUILD) --target install >> $(VENV)/tf2_msgs-build.log 2>&1 \
		|| { tail -30 $(VENV)/tf2_msgs-build.log; exit 1; }
	touch $(TF_STAMP)

$(WARM_STAMP): $(PKG_STAMP) test/warm_kernels.py
	$(PY) test/warm_kernels.py
	touch $(WARM_STAMP)

# PYTHONSAFEPATH: the suite imports the installed package (one kernel cache, warmed above), not
# the work tree beside it, in its own process and in every `python -m para_sim_ros` it starts.
test: $(WARM_STAMP)
	PYTHONSAFEPATH=1 $(PY) -m pytest -q -n $(TEST_WORKERS) --dist loadfile --durations=15 test

# The inner loop: the tests that start no subprocess and no DDS (marked by test/conftest.py).
check: $(WARM_STAMP)
	PYTHONSAFEPATH=1 $(PY) -m pytest -q -n 2 --dist loadfile -m "not process" --durations=5 test

# The live demo flies on kernels compiled beforehand: compiled inside the nodes during the drop,
# they put the simulator 20 s behind and the monitor 800 ticks short (seen on a cold cache).
demo: $(WARM_STAMP)
	$(VENV)/bin/para-sim live --config config/two_queue_stick.yaml --out $(OUT)
	$(VENV)/bin/para-sim analyze $(OUT)/two_queue_stick --out $(OUT)/analysis

bench: $(PKG_STAMP)
	$(PY) bench/bench_cold.py
	$(PY) bench/bench_engine.py
	$(PY) bench/bench_pairs.py
	$(PY) bench/bench_montecarlo.py
	$(PY) bench/bench_live.py
	$(PY) bench/bench_formation.py

bench-cold: $(PKG_STAMP)
	$(PY) bench/bench_cold.py

bench-formation: $(PKG_STAMP)
	$(PY) bench/bench_formation.py

bench-live: $(PKG_STAMP)
	$(PY) bench/bench_live.py

bench-pairs: $(PKG_STAMP)
	$(PY) bench/bench_pairs.py

bench-mc: $(PKG_STAMP)
	$(PY) bench/bench_montecarlo.py

# ruff and the type gate (mypy.ini: strict over physics, cluster, recording; the rest in default mode).
lint: $(PKG_STAMP)
	PYTHONSAFEPATH=1 $(PY) -m pytest -q test/test_lint.py

clean:
	rm -rf $(VENV) build install log $(OUT)
