# HNE Lab. `make up` runs the system on its embedded defaults; `make test` runs the whole suite.
# Both create .venv and install the project first when needed.

PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed-stamp
# Pinned exactly: a CPU build of this release lies on the development machines' disk; a range
# pulls a multi-GB CUDA build. Installed first so that nothing else can choose another torch.
TORCH  := torch==2.13.0
PORT   ?= 8000

.PHONY: venv up test test-fast lint bench study clean

venv: $(STAMP)

$(STAMP): pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --disable-pip-version-check "$(TORCH)"
	$(PY) -m pip install --quiet --disable-pip-version-check -e ".[dev]"
	touch $(STAMP)

up: venv
	$(VENV)/bin/hne up --port $(PORT)

# Two pytest-xdist processes, one a core: the tests that wait on processes of the system
# overlap the ones that compute. Three were slower (1,245 s against 947 to 1,068 s for two,
# the CPU 99% busy): the suite is bound by the CPU, mostly Python processes starting. `loadgroup` keeps the browser tests in one process, where
# they share one `hne up` and one Chromium (tests/frontend/conftest.py). The slowest 25 and
# the total are printed on every run, so a drift shows.
XDIST  := -n 2 --dist loadgroup

test: venv
	$(VENV)/bin/ruff check .
	$(PY) -m pytest $(XDIST) --durations=25

# The developer's quick answer (about 4.5 minutes on 2 cores; the aim is 2): everything but the
# browser, the system's processes, Atari and the learning tests (tests/conftest.py). CI runs
# `make test`, all of it.
test-fast: venv
	$(VENV)/bin/ruff check .
	$(PY) -m pytest $(XDIST) -m "not browser and not processes and not atari and not slow" \
		--durations=10

lint: venv
	$(VENV)/bin/ruff check .

bench: venv
	$(PY) -m pip install --quiet --disable-pip-version-check -e ".[dev,bench]"
	PYTHONPATH=.:bench $(PY) bench/bench_decode.py
	PYTHONPATH=.:bench $(PY) bench/bench_cartpole_eval.py
	PYTHONPATH=.:bench $(PY) bench/bench_atari_eval.py
	PYTHONPATH=.:bench $(PY) bench/bench_lunarlander.py
	PYTHONPATH=.:bench $(PY) bench/bench_api.py
	PYTHONPATH=.:bench $(PY) bench/bench_queue.py
	PYTHONPATH=.:bench $(PY) bench/bench_dashboard.py
	PYTHONPATH=.:bench $(PY) bench/bench_evotorch.py
	PYTHONPATH=.:bench $(PY) bench/bench_summary.py

# The DNE / HNE / RS study through the real system (docs/RESULTS.md): hours on 2 cores (the
# Frostbite 2M part alone ~5 h; `bench/study.py PART --state F` runs one part, resumably).
study: venv
	PYTHONPATH=.:bench $(PY) bench/study.py all
	PYTHONPATH=.:bench $(PY) bench/hne_initial_policies.py
	PYTHONPATH=.:bench $(PY) bench/interval_coverage.py

clean:
	rm -rf $(VENV) .pytest_cache .ruff_cache
