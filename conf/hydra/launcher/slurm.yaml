# Slurm through submitit (pip install -e ".[slurm]"): `hydra/launcher=slurm`, one array task
# per job. Adjust partition/account/time to your cluster, here or on the command line
# (hydra.launcher.partition=compute). The experiments folder must be on a shared file system.
defaults:
  - submitit_slurm

timeout_min: 60
cpus_per_task: 2
mem_gb: 8
nodes: 1
tasks_per_node: 1
array_parallelism: 64
partition: null
account: null
setup:  # BLAS threads per process come from WORKBENCH_BLAS_THREADS (1: docs/performance.md;
        # OMP_NUM_THREADS does not change them); the second CPU serves the W-DMD's thread
        # pool, which takes the cores Slurm allots (sched_getaffinity, at most four)
  - export WORKBENCH_BLAS_THREADS=1
submitit_folder: ${hydra.sweep.dir}/.submitit/%j
