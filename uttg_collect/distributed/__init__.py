"""Running per-episode work as datatrove tasks: the executors (local processes, SLURM) and a progress bar."""
