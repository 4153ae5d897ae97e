"""Using a trained model: its outputs over batches (``model_outputs``), topology calibration, prior export, the
``[predict]`` settings, route-prior files and their lookups."""
