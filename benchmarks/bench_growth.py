"""The growing bead (the paper's baseline with growth and nucleation): where the time goes.

For each surface element size (default 0.02 and 0.01 mm), in its own process: the baseline of
``demos/growing_bead.toml`` (at 0.02 mm with l_a = 0.03 mm, the value of the 0.01 mm mesh) run
to ``--end-time`` without pictures or VTX. Reports the wall time, accepted and rejected steps,
growth events (propagate / nucleate / arrest), re-solves after a change of the cracks, and the
time spent checking growth (``~Gel: growth check``) and updating the cracks (``~Gel: update
cracks``) as shares of the run. A run that stops early (a step below ``min_step``) is reported
with the time it reached.

Run: ``python benchmarks/bench_growth.py [--sizes 0.02 0.01] [--end-time 6]`` (add
``--ranks 2`` to run each size under ``mpiexec -n 2``).
"""

from __future__ import annotations

import argparse
import json
import pathlib
import subprocess
import sys
import tempfile
import time

TAG = "BENCH_GROWTH "


def single(size: float, end_time: float) -> dict:
    """One run; the row of figures."""
    import dolfinx_xfem  # noqa: F401  (loads the wheel's MPI first)
    from dolfinx_xfem.bead import load_bead_study, run_bead_study
    from dolfinx_xfem.output import read_csv

    import dataclasses

    import dolfinx
    from mpi4py import MPI

    root = pathlib.Path(__file__).parent.parent
    study = load_bead_study(root / "demos" / "growing_bead.toml")
    growth = study.growth
    if size != study.geometry.surface_size:
        growth = dataclasses.replace(growth, averaging_length=growth.averaging_length
                                     or 3 * study.geometry.surface_size)
    out = tempfile.mkdtemp(prefix="bench_growth_")
    study = dataclasses.replace(
        study, geometry=dataclasses.replace(study.geometry, surface_size=size), growth=growth,
        time=dataclasses.replace(study.time, end_time=end_time),
        output=dataclasses.replace(study.output, directory=out, vtx=False, pictures=False,
                                   picture_times=[]))
    start = time.perf_counter()
    error, result = "", None
    try:
        result = run_bead_study(study, MPI.COMM_WORLD, progress=False)
    except RuntimeError as exc:
        error = str(exc)
    wall = time.perf_counter() - start
    timings = {}
    for name in ("~Gel: growth check", "~Gel: update cracks"):
        try:
            spent = dolfinx.common.timing(name)[1]
        except RuntimeError:  # never timed: no check or no change of the cracks
            spent = 0.0
        timings[name] = getattr(spent, "total_seconds", lambda s=spent: s)()
    rows = read_csv(pathlib.Path(out) / "history.csv")
    reached = float(rows[-1]["time"])
    attempts = sum(int(r["attempts"]) for r in rows[1:])
    events = read_csv(pathlib.Path(out) / "events.csv")
    kinds = {k: sum(e["kind"] == k for e in events) for k in ("propagate", "nucleate", "arrest")}
    resolves = len({(e["time"]) for e in events if e["kind"] != "arrest"})
    return {"size": size, "wall": wall, "reached": reached, "steps": len(rows) - 1,
            "rejected": attempts - (len(rows) - 1), "events": kinds, "event_steps": resolves,
            "check": timings["~Gel: growth check"], "update": timings["~Gel: update cracks"],
            "error": error, "ok": result is not None}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--sizes", type=float, nargs="+", default=[0.02, 0.01])
    parser.add_argument("--end-time", type=float, default=6.0)
    parser.add_argument("--ranks", type=int, default=1)
    parser.add_argument("--single", type=float, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.single is not None:
        row = single(args.single, args.end_time)
        from mpi4py import MPI

        if MPI.COMM_WORLD.rank == 0:
            print(TAG + json.dumps(row), flush=True)
        return 0
    print(f"{'size':>6} {'reached':>8} {'wall':>8} {'steps':>6} {'rej':>5} {'prop':>5} "
          f"{'nucl':>5} {'arr':>4} {'check %':>8} {'update %':>9}  note")
    for size in args.sizes:
        command = [sys.executable, __file__, "--single", str(size), "--end-time",
                   str(args.end_time)]
        if args.ranks > 1:
            command = ["mpiexec", "-n", str(args.ranks), *command]
        output = subprocess.run(command, capture_output=True, text=True).stdout
        line = next((x for x in output.splitlines() if x.startswith(TAG)), None)
        if line is None:
            print(f"{size:6.3f} failed:\n{output[-2000:]}")
            continue
        r = json.loads(line[len(TAG):])
        e = r["events"]
        print(f"{size:6.3f} {r['reached']:8.3f} {r['wall']:8.1f} {r['steps']:6d} "
              f"{r['rejected']:5d} {e['propagate']:5d} {e['nucleate']:5d} {e['arrest']:4d} "
              f"{100 * r['check'] / r['wall']:8.1f} {100 * r['update'] / r['wall']:9.1f}  "
              f"{r['error'][:80]}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
