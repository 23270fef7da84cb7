#!/bin/bash
#SBATCH --job-name=ac20
#SBATCH --nodes=2
#SBATCH --ntasks=8
#SBATCH --time=1-02:00:00
#SBATCH --partition=cpu,long
#SBATCH --account=proj-1.a
#SBATCH --output=/scratch/job.out
# a requeued task writes after its first run's lines instead of over them
#SBATCH --open-mode=append
#SBATCH --array=0-1
# lmpdem 0.1.0 batch job: 2 run folder(s); written by `lmpdem submit`
set -euo pipefail
module load gcc/12
module load openmpi/4.1
export OMP_NUM_THREADS=1
RUNS=( '/scratch/r 1' /scratch/r2 )
RUN_DIR="${RUNS[${SLURM_ARRAY_TASK_ID:-0}]}"
# --resume: a requeued task carries on from the run's last restart
/opt/venv/bin/lmpdem execute "$RUN_DIR" --np 8 --launcher srun --resume
