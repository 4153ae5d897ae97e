"""Analysis scripts behind the figures of docs/experiments.md: each runs as ``python -m experiments.diagnostics.NAME``
and says in its docstring what it measures and on which files."""
