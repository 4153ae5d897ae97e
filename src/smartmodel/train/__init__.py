"""Training: the run (``run``), the engine (one optimiser step, evaluation), the learning-rate schedule, checkpoints,
distributed set-up, devices and precision, the ``[train]`` config, the run lock, TensorBoard."""
