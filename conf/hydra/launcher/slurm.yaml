# A Slurm cluster through hydra-submitit-launcher (pip install -e ".[sweep]"), one job array per sweep:
#   python -m smaddpg_trl.train -m hydra/launcher=slurm resume=auto seed=0,1,2,3,4 algo=smaddpg,maddpg,ddpg \
#       schedule=fixed,alternate_6_12 hydra.launcher.partition=<yours>
# A pre-empted or timed-out job is requeued (max_num_timeout) and, with resume=auto, continues from its
# checkpoints/last.pt in the same job directory.
defaults:
  - submitit_slurm

timeout_min: 120        # a 16000-episode run takes 11-24 min on 2 CPU cores (docs/benchmarks.md)
cpus_per_task: 2
gpus_per_node: null     # e.g. hydra.launcher.gpus_per_node=1 with device=cuda
mem_gb: 8
tasks_per_node: 1
nodes: 1
partition: ${oc.env:SLURM_PARTITION,null}
account: ${oc.env:SLURM_ACCOUNT,null}
max_num_timeout: 3      # requeues after pre-emption / timeout (each one resumes)
array_parallelism: 64
setup: null             # e.g. ["source .venv/bin/activate"]
