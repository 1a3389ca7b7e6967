# Set-up and checks. `make install` creates .venv in the repo root (CPU torch by default).
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
# CPU build of torch by default; a CUDA user runs `make install TORCH_SPEC="torch --index-url https://download.pytorch.org/whl/cu124"`
TORCH_SPEC ?= torch==2.13.0

.PHONY: install test test-speed lint bench render train clean

install:
	$(PY) -m venv $(VENV)
	$(BIN)/pip install --upgrade pip
	$(BIN)/pip install $(TORCH_SPEC)
	$(BIN)/pip install -e ".[dev,sweep,pettingzoo]"

PYTEST := WANDB_MODE=disabled MPLBACKEND=Agg $(BIN)/python -m pytest tests -n auto --maxprocesses 4 --dist worksteal

# the correctness suite; the speed machinery's own tests (fast paths against their references) run apart
test:
	$(PYTEST) -m "not speed"

test-speed:
	$(PYTEST) -m speed

lint:
	$(BIN)/ruff check smaddpg_trl tests

bench:
	$(BIN)/python -m smaddpg_trl.bench env
	$(BIN)/python -m smaddpg_trl.bench train
	$(BIN)/python -m smaddpg_trl.bench checkpoint --scales 6

render:
	MPLBACKEND=Agg $(BIN)/python -m smaddpg_trl.render scenario=deception out=docs/img

# the main job on its defaults (deception, SMADDPG vs a DDPG adversary, N = 6); prints where the curves are
train:
	MPLBACKEND=Agg $(BIN)/python -m smaddpg_trl.train scenario=deception algo=smaddpg

clean:
	rm -rf $(VENV) *.egg-info .pytest_cache .ruff_cache
