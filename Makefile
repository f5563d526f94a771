# The two commands: `make demo` (main job, on the simulation) and `make test` (whole suite).
SHELL := /bin/bash
ENV := source env/activate.sh

.PHONY: setup demo test test-fast lint bench clean
setup:
	@bash env/setup.sh

demo: setup
	@$(ENV) && ros2 run trident_bringup demo $(ARGS)

# The firmware core for the board's Cortex-M4F (size report) and its unit tests on QEMU.
FIRMWARE_ARM := $(MAKE) -s -C firmware/trident_teensy BUILD=build/cross
test: setup
	@$(FIRMWARE_ARM) cross qemu-test qemu-bench
	@$(ENV) && ruff check . && python -m pytest $(ARGS)

# The edit-test loop: pure-core tests only (no DDS, no pty, no processes), under 30 s.
test-fast: setup
	@$(ENV) && python -m pytest --fast -q $(ARGS)

lint: setup
	@$(ENV) && ruff check .

bench: setup
	@$(ENV) && for b in bench/bench_*.py; do echo "== $$b"; python $$b || exit 1; done

clean:
	rm -rf build install log .venv
