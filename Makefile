# Setup and the two everyday commands: `make run` (the dashboard on the simulated robot) and
# `make test`. Every target installs what it needs into .venv first.
VENV ?= .venv
PY := $(VENV)/bin/python
PIP := $(VENV)/bin/pip
# torch first, its CPU-only build: on Linux the default index's torch, pinned or not, depends on the
# CUDA libraries (several GB). PyTorch's CPU index has the CPU build; where that index does not
# answer within 5 s, the default index (or a local wheel folder) is used instead (README).
TORCH := torch==2.13.0
TORCH_CPU_INDEX := https://download.pytorch.org/whl/cpu

.PHONY: setup run test test-slow lint bench

setup: $(VENV)/.installed

$(VENV)/.installed: pyproject.toml
	python3 -m venv $(VENV)
	$(PIP) install --quiet --upgrade pip
	$(PY) -c "import urllib.request as u; u.urlopen('$(TORCH_CPU_INDEX)/torch/', timeout=5)" 2>/dev/null \
	  && $(PIP) install --quiet --index-url $(TORCH_CPU_INDEX) $(TORCH) \
	  || $(PIP) install --quiet $(TORCH)
	$(PIP) install --quiet --no-deps mediapipe==1.2.3 rapidocr-onnxruntime==1.4.4
	$(PIP) install --quiet -e '.[all,dev]'
	touch $@

run: setup
	$(VENV)/bin/legs serve

test: setup
	$(PY) -m pytest

test-slow: setup
	$(PY) -m pytest -m slow

# the same checks as .pre-commit-config.yaml, over all three packages and the tests
lint: setup
	$(VENV)/bin/ruff check legs_core server robot_bridge tests
	$(VENV)/bin/ruff format --check legs_core server robot_bridge tests
	$(VENV)/bin/codespell legs_core server robot_bridge tests frontend docs README.md
	$(VENV)/bin/mypy legs_core server robot_bridge

bench: setup
	$(VENV)/bin/legs bench speed
