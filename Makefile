# The two commands: `make demo` (main job, on the simulation) and `make test` (whole suite).
SHELL := /bin/bash
ENV := source env/activate.sh

.PHONY: setup demo test test-fast lint bench bench-check clean
setup:
	@bash env/setup.sh

demo: setup
	@$(ENV) && ros2 run trident_bringup demo $(ARGS)

# One pytest-xdist worker per core, at most four; a free worker takes the next test (worksteal),
# so one slow test does not leave a core idle behind it. The tests that assert on timing on
# purpose (@pytest.mark.timing) run after them in one process, with no other worker beside them.
PARALLEL := -n auto --maxprocesses 4 --dist worksteal --durations 10
# The firmware core for the board's Cortex-M4F (size report) and its unit tests on QEMU.
FIRMWARE_ARM := $(MAKE) -s -C firmware/trident_teensy BUILD=build/cross
test: setup
	@$(FIRMWARE_ARM) cross qemu-test qemu-bench
	@$(ENV) && ruff check . && python -m pytest $(PARALLEL) -m 'not timing' $(ARGS) && \
	  python -m pytest -n 0 -m timing $(ARGS)

# The edit-test loop: pure-core tests only (no DDS, no pty, no processes), under 30 s.
test-fast: setup
	@$(ENV) && python -m pytest --fast -q $(ARGS)

lint: setup
	@$(ENV) && ruff check .

bench: setup
	@$(ENV) && for b in bench/bench_*.py; do echo "== $$b"; python $$b || exit 1; done

# Every bench/bench_*.py (new ones too) in its --quick mode, each checking its oracle
# (bench/benchcheck.py); all run, then one summary line; fails if any failed or hung.
# SIGINT at the timeout lets a benchmark stop the nodes it started.
BENCH_TIMEOUT ?= 240
BENCHES ?= $(sort $(wildcard bench/bench_*.py))
bench-check: setup
	@$(ENV) && start=$$(date +%s) && n=0 && failed=() && \
	for b in $(BENCHES); do \
	  n=$$((n + 1)); echo "== $$b --quick"; t0=$$(date +%s); \
	  timeout -s INT -k 20 $(BENCH_TIMEOUT) python "$$b" --quick; rc=$$?; \
	  echo "== $$b: exit $$rc, $$(( $$(date +%s) - t0 )) s wall"; \
	  if [ $$rc -ne 0 ]; then failed+=("$$(basename "$$b" .py) (exit $$rc)"); fi; \
	done; \
	summary="$${#failed[@]} failed"; \
	if [ $${#failed[@]} -gt 0 ]; then summary+=": $$(IFS=,; echo "$${failed[*]}" | sed 's/,/, /g')"; fi; \
	echo "bench-check: $$n benchmarks, $$summary; wall $$(( $$(date +%s) - start )) s"; \
	[ $${#failed[@]} -eq 0 ]

clean:
	rm -rf build install log .venv
