# Two entry points: `make demo` (set up, then run the pipeline on the bundled sample logs) and `make test`.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
OUT ?= out/demo

.PHONY: setup demo screenshot docs test test-narrow-simd test-fast lint bench recordings clean

setup: $(STAMP)

$(STAMP): pyproject.toml constraints.txt
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --disable-pip-version-check --no-compile -c constraints.txt -e '.[test,docs]'
	# Bytecode for the whole environment, on every core (pip's own pass runs on one): where PYTHONDONTWRITEBYTECODE
	# is set (as on CI's machines) no import writes any, and every command's interpreter compiled torch anew
	# (`import torch` 7.7 s against 3.6 s). A file for another Python (torch ships one for 3.12) fails to compile
	# and is never imported: compileall's status is not the setup's.
	$(BIN)/python -m compileall -qq -j 0 $(VENV)/lib > /dev/null || true
	touch $(STAMP)

demo: $(STAMP)
	bash scripts/demo.sh $(OUT)

# PNGs of a review as a person sees it in rerun's web viewer. Needs Debian's chromium (apt-get install chromium),
# which neither `setup` nor CI installs.
RRD ?= $(OUT)/review.rrd
SHOTS ?= $(OUT)/screenshots
screenshot: $(STAMP)
	$(BIN)/python scripts/screenshot.py $(RRD) --out $(SHOTS)

# The documentation site, offline, into site/ (open site/index.html): the generated reference pages first (the
# parser's options, the configuration dataclasses' settings), then mkdocs with --strict, so that a broken link, a
# page left out of the navigation or an API name that does not resolve fails the build. ~15 s.
docs: $(STAMP)
	$(BIN)/python scripts/gen_reference.py
	NO_MKDOCS_2_WARNING=1 $(BIN)/mkdocs build --strict --quiet

# CI's command: lint and types first (seconds), then the docs, then every test, then the determinism and
# regression pins again with SIMD narrowed.
test: lint docs
	$(BIN)/python -m pytest -q --durations=15 -n 2 --dist loadfile --no-loadscope-reorder
	$(MAKE) --no-print-directory test-narrow-simd

# The tests that pin what the simulator and ingest make (values, bytes) and that they make the same bytes twice,
# with numpy, OpenBLAS, OpenCV and torch held to AVX2 (x86-64) or NEON (aarch64) by scripts/narrow_simd.py: a pin
# that holds only on the CPU kind it was made on fails here before it lands (README, "Determinism"); and the smallest
# sample recording regenerated with OpenCV's SIMD off altogether, its camera frames within the pixel tolerance
# (as on aarch64, whose NEON kernels render otherwise). ~1 min.
NARROW_SIMD_TESTS := tests/test_recordings.py tests/ingest/test_sample_logs.py \
	tests/sim/test_simulate.py::test_same_seed_same_bytes \
	tests/ingest/test_pipeline.py::test_deterministic_and_parallel_shards_match \
	tests/test_narrow_simd.py::test_regenerating_with_opencv_simd_off_gives_the_same_messages
test-narrow-simd: $(STAMP)
	env $$($(BIN)/python scripts/narrow_simd.py) $(BIN)/python -m pytest -q -n 2 --dist loadfile $(NARROW_SIMD_TESTS)

# The edit loop: the tests that train or run closed-loop trials are left out.
test-fast: $(STAMP)
	$(BIN)/python -m pytest -q -m "not slow"

lint: $(STAMP)
	$(BIN)/ruff check workbench
	$(BIN)/mypy

bench: $(STAMP)
	$(BIN)/python bench/simulate.py
	$(BIN)/python bench/ingest.py
	$(BIN)/python bench/train.py
	$(BIN)/python bench/adapt.py
	$(BIN)/python bench/costmap.py
	$(BIN)/python bench/plan.py
	$(BIN)/python bench/review.py
	$(BIN)/python bench/contention.py
	$(BIN)/python bench/determinism.py

recordings: $(STAMP)
	$(BIN)/python recordings/regenerate.py

clean:
	rm -rf $(VENV) out site
