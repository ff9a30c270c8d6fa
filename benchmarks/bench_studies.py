"""Sweeps of bead studies: wall time, cases per hour, parallel efficiency and peak memory.

Runs sweep files (default: the paper's studies, ``studies/paper/*.toml``) into a fresh folder
with ``dolfinx-xfem sweep`` and reports, from each case's ``case.json``:

* the sweep's wall time and the sum of its cases' own wall times (the baseline: the cases run
  one after another), their ratio over the workers (the parallel efficiency), cases per hour;
* each case's wall time, outcome, time reached and peak memory.

``--surface-size`` replaces the mesh size at the surface of the base study (with l_a kept at
0.03 mm, the value of the paper's mesh) for a quicker run on a coarser mesh.

Run: ``python benchmarks/bench_studies.py [SWEEP ...] [--workers 2] [--surface-size 0.02]
[--directory DIR]``.
"""

from __future__ import annotations

import argparse
import json
import pathlib
import statistics
import subprocess
import sys
import tempfile
import time
import tomllib

ROOT = pathlib.Path(__file__).resolve().parent.parent


def _rewrite(sweep: pathlib.Path, base: pathlib.Path, directory: pathlib.Path) -> str:
    """The sweep file with its base and directory replaced."""
    from dolfinx_xfem.parameters import toml_value

    table = tomllib.loads(sweep.read_text(encoding="utf-8"))
    table["sweep"].update(base=str(base), directory=str(directory))
    lines = ["[sweep]"] + [f"{k} = {toml_value(v)}" for k, v in table["sweep"].items()]
    if "grid" in table:
        lines += ["[grid]"] + [f'"{k}" = {toml_value(v)}' for k, v in table["grid"].items()]
    for case in table.get("cases", []):
        lines += ["[[cases]]"] + [f'"{k}" = {toml_value(v)}' for k, v in case.items()]
    return "\n".join(lines) + "\n"


def _base(sweeps: list[pathlib.Path], folder: pathlib.Path, surface_size: float | None
          ) -> dict[pathlib.Path, pathlib.Path]:
    """Each sweep's base study, copied (with the surface size replaced) into ``folder``."""
    bases = {}
    for sweep in sweeps:
        original = (sweep.parent / tomllib.loads(sweep.read_text())["sweep"]["base"]).resolve()
        copy = folder / f"base_{original.stem}.toml"
        if not copy.exists():
            text = original.read_text(encoding="utf-8")
            if surface_size is not None:
                lines = []
                for line in text.splitlines():
                    if line.startswith("surface_size ="):
                        line = f"surface_size = {surface_size!r}"
                    elif line.startswith("averaging_length ="):
                        line = "averaging_length = 0.03"
                    lines.append(line)
                text = "\n".join(lines) + "\n"
            copy.write_text(text, encoding="utf-8")
        bases[sweep] = copy
    return bases


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("sweeps", nargs="*", type=pathlib.Path,
                        default=sorted((ROOT / "studies" / "paper").glob("*.toml")))
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--surface-size", type=float, default=None)
    parser.add_argument("--directory", type=pathlib.Path, default=None,
                        help="where the results go (default: a new temporary folder)")
    args = parser.parse_args()
    folder = args.directory or pathlib.Path(tempfile.mkdtemp(prefix="bench_studies_"))
    folder.mkdir(parents=True, exist_ok=True)
    bases = _base(args.sweeps, folder, args.surface_size)
    files = []
    for sweep in args.sweeps:
        directory = folder / tomllib.loads(sweep.read_text())["sweep"]["directory"]
        path = folder / sweep.name
        path.write_text(_rewrite(sweep, bases[sweep], directory), encoding="utf-8")
        files.append(path)
    start = time.perf_counter()
    result = subprocess.run([sys.executable, "-m", "dolfinx_xfem", "sweep", *map(str, files),
                             "--workers", str(args.workers), "--no-progress"], cwd=folder)
    wall = time.perf_counter() - start
    records = {}
    for path in folder.rglob("case.json"):
        records[path.parent.relative_to(folder)] = json.loads(path.read_text())
    if not records:
        sys.exit(f"no case ran (exit code {result.returncode})")
    serial = sum(r["seconds"] for r in records.values())
    memory = [r["peak_memory"] for r in records.values()]
    print(f"\n{len(records)} cases in {folder}, {args.workers} workers, surface size "
          f"{args.surface_size or 'of the studies'} (exit code {result.returncode})")
    print(f"{'case':60s} {'outcome':>10s} {'t [s]':>7s} {'wall [s]':>9s} {'memory [MB]':>12s}")
    for name, r in sorted(records.items()):
        history = folder / name / "history.csv"
        reached = float(history.read_text().strip().splitlines()[-1].split(",")[0]) if (
            history.exists()) else float("nan")
        print(f"{str(name):60s} {r['status']:>10s} {reached:7.3g} {r['seconds']:9.1f} "
              f"{r['peak_memory']:12.0f}")
    print(f"\nwall time of the sweep: {wall:.0f} s ({wall / 60:.1f} min); the cases one after "
          f"another: {serial:.0f} s; parallel efficiency {serial / (args.workers * wall):.2f}")
    print(f"cases per hour: {3600 * len(records) / wall:.1f}; peak memory per case: median "
          f"{statistics.median(memory):.0f} MB, largest {max(memory):.0f} MB")


if __name__ == "__main__":
    main()
