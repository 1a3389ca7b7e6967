# Set-up and checks. `make install` creates .venv in the repo root (CPU torch by default).
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
# CPU build of torch by default; a CUDA user runs `make install TORCH_SPEC="torch --index-url https://download.pytorch.org/whl/cu124"`
TORCH_SPEC ?= torch==2.13.0

.PHONY: install test lint bench render train clean

install:
	$(PY) -m venv $(VENV)
	$(BIN)/pip install --upgrade pip
	$(BIN)/pip install $(TORCH_SPEC)
	$(BIN)/pip install -e ".[dev]"

test:
	WANDB_MODE=disabled MPLBACKEND=Agg $(BIN)/python -m pytest tests

lint:
	$(BIN)/ruff check smaddpg_trl tests

bench:
	$(BIN)/python -m smaddpg_trl.bench env

render:
	MPLBACKEND=Agg $(BIN)/python -m smaddpg_trl.render scenario=deception out=docs/img

train:
	@echo "The training stack (issue 3) is not built yet; see README." && exit 2

clean:
	rm -rf $(VENV) *.egg-info .pytest_cache .ruff_cache
