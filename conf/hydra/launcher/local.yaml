# Parallel jobs on this machine through hydra-joblib-launcher (pip install -e ".[sweep]"):
#   python -m smaddpg_trl.train -m hydra/launcher=local seed=0,1,2 algo=smaddpg,ddpg
# joblib's loky workers limit each job's BLAS/OpenMP threads to cores / n_jobs, so jobs do not oversubscribe.
defaults:
  - joblib

n_jobs: 2          # jobs at a time; hydra.launcher.n_jobs=-1 uses every core
prefer: processes
verbose: 1
