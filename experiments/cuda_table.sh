#!/usr/bin/env bash
# Issue 12's timing table on a GPU in one prepared command (at most 10 min, each part time-boxed; not yet run on a
# GPU: none has been lent to this project; its CPU dry run below passes):
#   here:  bash experiments/cuda_wheels.sh                          # once: .whl/ (TorchRL, tensordict, VMAS, ...)
#   there: bash experiments/cuda_table.sh [OUTDIR]                  # the device tool: carry [".whl"], timeout 600
# On any CUDA host with this package installed it runs as is (no .whl/: nothing is installed). Each part is
# time-boxed and writes its own log into OUTDIR ($OUT on a lent machine, else outputs/cuda_table), so a part
# that runs over still leaves the others' tables. DEVICE=cpu runs the same parts on the CPU (a dry run of the
# installation here: `bash experiments/cuda_wheels.sh 3.11 && DEVICE=cpu bash experiments/cuda_table.sh`):
#   env      the versions and the GPU
#   tests    tests/envs/test_cuda.py (every scenario's specs and a rollout on CUDA)
#   vmas     deception N = 6, B = 1024 eager and compiled against VMAS simple_adversary, all on the GPU,
#            alternated (`bench env --device cuda --parts vmas`)
#   ratio    N = 48 and 256 against N = 6 at B = 1024, eager, paired blocks in one process (`--parts ratio`)
#   scaling  the step against N to 256 at B = 64 and 1024, reset and clustered layouts, eager, each configuration
#            in its own process with its peak GPU memory (`--parts scaling`)
set -u
out=${1:-${OUT:-outputs/cuda_table}}
cd "$(dirname "$0")/.."
mkdir -p "$out"
py=${PYTHON:-python3}
dev=${DEVICE:-cuda}
if compgen -G ".whl/*.whl" > /dev/null; then
  "$py" -m pip install -q --no-index --no-deps --no-compile --no-cache-dir --upgrade --target /tmp/site .whl/*.whl \
    || exit 1
  export PYTHONPATH="/tmp/site:$PWD"
else
  export PYTHONPATH="$PWD${PYTHONPATH:+:$PYTHONPATH}"
fi
export PYTHONUNBUFFERED=1 WANDB_MODE=disabled

part() {  # part NAME SECONDS COMMAND...: run it under a time limit, its output to the screen and to OUTDIR/NAME.log
  local name=$1 limit=$2
  shift 2
  echo "## $name ($(date -u +%H:%M:%S), limit ${limit} s)"
  timeout "$limit" "$@" > >(tee "$out/$name.log") 2>&1
  echo "## $name rc=$?"
}

part env 60 "$py" -c "import torch, torchrl, tensordict; print('torch', torch.__version__, 'CUDA', torch.version.cuda, \
torch.cuda.get_device_name() if torch.cuda.is_available() else 'no GPU', '| torchrl', torchrl.__version__, '| tensordict', tensordict.__version__)"
part tests 90 "$py" -m pytest -q -p no:cacheprovider tests/envs/test_cuda.py
part vmas 180 "$py" -m smaddpg_trl.bench env --device "$dev" --compile both --parts vmas --rounds 3 --vmas-python "$py"
part ratio 90 "$py" -m smaddpg_trl.bench env --device "$dev" --compile off --parts ratio
part scaling 170 "$py" -m smaddpg_trl.bench env --device "$dev" --compile off --parts scaling
