"""Argoverse 2 readers (pyarrow + json, no ``av2`` dependency), frame sampling and ground-truth lane graphs."""
