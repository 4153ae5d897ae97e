"""The SMART model, one module per component; ``build(cfg) -> (model, criterion, postprocess)``."""
