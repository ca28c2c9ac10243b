# furuta_ws: the README's two commands are `make demo` (main job, simulated plant) and `make test`.
# Both run `make setup` first, which is idempotent and installs what is missing.
SHELL := /bin/bash
.DEFAULT_GOAL := help
PYTEST_ARGS ?=

.PHONY: help setup test demo clean

help:
	@echo "make setup   create .venv, build the workspace into install/, write env.sh"
	@echo "make test    setup, then the whole test suite (lint included)"
	@echo "make demo    setup, then the main job on the simulated plant"
	@echo "make clean   remove build/, install/, log/ (keeps .venv)"

setup:
	@bash tools/setup.sh

test: setup
	@. ./env.sh && bash tools/run_tests.sh $(PYTEST_ARGS)

demo: setup
	@. ./env.sh && bash tools/demo.sh

clean:
	rm -rf build install log env.sh
