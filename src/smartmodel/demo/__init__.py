"""`make demo`: train on a small simulated world, evaluate, draw pictures (python -m smartmodel.demo)."""
