"""The house rules that keep the code legible: imports run one way (smartmodel → smartdata, never back), no import
cycle anywhere, and the evaluator and the SD baseline run without torch."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

from tests.conftest import ROOT

SRC = ROOT / "src"


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(SRC).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def _imports(path: Path) -> set[str]:
    """Absolute names of the project modules ``path`` imports (relative imports resolved; function-level imports
    count too: a late import is still a dependency)."""
    me = _module_name(path)
    package = me if path.name == "__init__.py" else me.rpartition(".")[0]
    out = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[: len(base) - node.level + 1]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            out.add(mod)
            out.update(f"{mod}.{a.name}" for a in node.names)  # `from pkg import module`
    return {m for m in out if m.split(".")[0] in ("smartdata", "smartmodel")}


def _graph() -> dict[str, set[str]]:
    files = {_module_name(p): p for p in SRC.rglob("*.py")}
    graph = {}
    for name, path in files.items():
        deps = set()
        for m in _imports(path):
            while m and m not in files:
                m = m.rpartition(".")[0]
            if m and m != name:
                deps.add(m)
        graph[name] = deps
    return graph


def test_smartdata_never_imports_smartmodel():
    offenders = {
        m: sorted(d for d in deps if d.startswith("smartmodel"))
        for m, deps in _graph().items()
        if m.startswith("smartdata")
    }
    assert not {m: d for m, d in offenders.items() if d}


def test_smartmodel_root_holds_only_its_entry_points():
    """Every module of smartmodel lives in a group (data/, train/, inference/, model/, evaluation/, demo/, cli/);
    the package root keeps only what every group shares."""
    root = SRC / "smartmodel"
    assert sorted(p.name for p in root.glob("*.py")) == ["__init__.py", "config.py", "errors.py"]
    groups = sorted(p.name for p in root.iterdir() if p.is_dir() and p.name != "__pycache__")
    assert groups == ["cli", "data", "demo", "evaluation", "inference", "model", "train"]
    assert all((root / g / "__init__.py").is_file() for g in groups)


def test_no_import_cycles():
    graph = _graph()
    # a package's __init__ importing its own submodules is how packages re-export; only module ↔ module counts
    edges = {
        m: {
            d
            for d in deps
            if not (m.startswith(d + ".") and SRC.joinpath(*d.split("."), "__init__.py").is_file())
            and not (d.startswith(m + ".") and SRC.joinpath(*m.split("."), "__init__.py").is_file())
        }
        for m, deps in graph.items()
    }
    state: dict[str, int] = {}
    cycles = []

    def visit(m: str, stack: list[str]) -> None:
        state[m] = 1
        for d in sorted(edges.get(m, ())):
            if state.get(d) == 1:
                cycles.append(stack[stack.index(d) :] + [d] if d in stack else [m, d])
            elif d not in state:
                visit(d, stack + [d])
        state[m] = 2

    for m in sorted(edges):
        if m not in state:
            visit(m, [m])
    assert not cycles, cycles


@pytest.mark.parametrize(
    "args",
    [
        ["eval", "--gt", "{tmp}/gt.json", "--pred", "{tmp}/pred.json", "--json"],
        ["baseline", "sd", "{ds}", "--out", "{tmp}/sd.json"],
    ],
)
def test_eval_and_sd_baseline_never_import_torch(args, tmp_path):
    import json

    from tests.conftest import CASES

    case = json.loads((CASES / "v001_tiny_recall_topo.json").read_text())
    for kind in ("gt", "pred"):
        (tmp_path / f"{kind}.json").write_text(json.dumps({"/".join(f["token"]): f[kind] for f in case["frames"]}))
    ds = tmp_path / "ds"
    if "baseline" in args:
        from tests.conftest import copy_scenarios, smart, write_pipeline

        root = copy_scenarios(tmp_path / "in", which=[0])
        r = smart(
            "dataset",
            "build",
            write_pipeline(tmp_path / "p.toml", [root], tmp_path / "cache"),
            "--out",
            ds,
            "--workers",
            "1",
            "--no-preview",
        )
        assert r.returncode == 0, r.stderr
    argv = [a.format(cases=CASES, ds=ds, tmp=tmp_path) for a in args]
    r = subprocess.run(
        [sys.executable, "-X", "importtime", "-m", "smartmodel.cli", *argv], capture_output=True, text=True
    )
    assert r.returncode == 0, r.stderr[-2000:]
    imported = {line.split("|")[-1].strip() for line in r.stderr.splitlines() if line.startswith("import time:")}
    assert "smartmodel.cli.app" in imported and "torch" not in imported
