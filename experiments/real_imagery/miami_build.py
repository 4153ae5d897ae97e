"""Experiment 1 of issue 35, the datasets: the real sample's Miami scenario bc231742 with real imagery (tiles 31 +
33 of the research-only LaneExtraction folder) and with the project's rendered imagery.

Makes ``out/real_imagery/miami_tiles/`` (symlinks to the two images, their world files and .prj: a folder mosaic,
nothing copied) and builds, skipping what exists (``--overwrite`` rebuilds):

    out/real_imagery/miami_real              experiments/real_imagery/miami_real.toml
    out/real_imagery/miami_real_registered   experiments/real_imagery/miami_real_registered.toml (offsets_m)
    out/real_imagery/miami_rendered          experiments/real_imagery/miami_rendered.toml (simulated imagery)

    .venv/bin/python experiments/real_imagery/miami_build.py [--overwrite]
"""

from __future__ import annotations

import argparse
import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
HERE = Path(__file__).resolve().parent
LANEX = ROOT.parent / "shared/data/imagery/research_only/laneextraction"
TILES = (31, 33)


def link_tiles(folder: Path) -> None:
    folder.mkdir(parents=True, exist_ok=True)
    for t in TILES:
        for ext in ("jpg", "jgw", "prj"):
            link, target = folder / f"sat_{t}.{ext}", LANEX / f"sat_{t}.{ext}"
            if not target.is_file():
                raise SystemExit(f"{target} is missing")
            if link.is_symlink() or link.exists():
                link.unlink()
            link.symlink_to(target)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--overwrite", action="store_true")
    args = ap.parse_args()
    link_tiles(ROOT / "out/real_imagery/miami_tiles")
    for name in ("miami_real", "miami_real_registered", "miami_rendered"):
        out = ROOT / "out/real_imagery" / name
        if (out / "manifest.json").exists() and not args.overwrite:
            print(f"{out}: exists, skipped")
            continue
        cmd = ["nice", "-n", "10", str(ROOT / ".venv/bin/smart"), "dataset", "build", str(HERE / f"{name}.toml")]
        cmd += ["--out", str(out), "--workers", "1"] + (["--overwrite"] if args.overwrite else [])
        subprocess.run(cmd, cwd=ROOT, check=True)


if __name__ == "__main__":
    main()
