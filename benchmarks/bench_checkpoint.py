"""Benchmark of checkpointing: its share of a bead run's wall time, and the size of the output.

For the demo studies (``demos/bead.toml``, ``demos/cracked_bead.toml``) shortened to
``--end-time`` and run at the paper's mesh unless ``--size`` says otherwise, it runs each study
twice in this process's MPI job, with ``checkpoint_every`` = 20 (the default) and = 1 (a
checkpoint after every step), pictures off, and prints per run: the wall time of the run, the
time spent writing checkpoints (the ``~Bead: checkpoint`` timer), their share of the run, the
checkpoint file's size and the whole results folder's size (VTX every ``vtx_every`` steps).

Run it (from the checkout, with the project's venv)::

    .venv/bin/python benchmarks/bench_checkpoint.py                  # 0.01 mm, 3 s
    .venv/bin/mpiexec -n 2 .venv/bin/python benchmarks/bench_checkpoint.py --size 0.02
"""

from __future__ import annotations

import argparse
import dataclasses
import pathlib
import tempfile
import time

ROOT = pathlib.Path(__file__).parent.parent


def folder_size(path: pathlib.Path) -> int:
    """Bytes of all files below ``path``."""
    return sum(f.stat().st_size for f in path.rglob("*") if f.is_file())


def run(study_file: str, size: float, end_time: float, every: int, comm) -> dict:
    """One run; its figures."""
    import dolfinx_xfem  # noqa: F401  (loads the wheel's MPI first)
    from dolfinx_xfem.bead import load_bead_study, run_bead_study, shortened_study

    import dolfinx

    study = load_bead_study(ROOT / "demos" / study_file)
    out = pathlib.Path(comm.bcast(tempfile.mkdtemp(prefix="bench_checkpoint_")
                                  if comm.rank == 0 else None, root=0))
    study = shortened_study(study, end_time, str(out / "run"))
    study = dataclasses.replace(
        study, geometry=dataclasses.replace(study.geometry, surface_size=size),
        output=dataclasses.replace(study.output, pictures=False, checkpoint_every=every))
    before = _timer(dolfinx, "~Bead: checkpoint")
    start = time.perf_counter()
    result = run_bead_study(study, comm, progress=False)
    wall = time.perf_counter() - start
    spent = _timer(dolfinx, "~Bead: checkpoint") - before
    return {"study": study_file, "every": every, "steps": len(result.history) - 1,
            "wall": wall, "checkpoint": spent, "share": spent / wall,
            "checkpoint_MB": (out / "run" / "checkpoint.h5").stat().st_size / 1e6,
            "folder_MB": folder_size(out / "run") / 1e6}


def _timer(dolfinx, name: str) -> float:
    try:
        spent = dolfinx.common.timing(name)[1]
    except RuntimeError:  # not timed yet
        return 0.0
    return getattr(spent, "total_seconds", lambda s=spent: s)()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--size", type=float, default=0.01, help="surface element size [mm]")
    parser.add_argument("--end-time", type=float, default=3.0, help="simulated time [s]")
    args = parser.parse_args()
    from mpi4py import MPI

    comm = MPI.COMM_WORLD
    rows = [run(study, args.size, args.end_time, every, comm)
            for study in ("bead.toml", "cracked_bead.toml") for every in (20, 1)]
    if comm.rank == 0:
        print(f"\ncheckpoints, surface size {args.size} mm, {args.end_time} s, {comm.size} "
              "rank(s)")
        print(f"{'study':18s} {'every':>5s} {'steps':>5s} {'wall [s]':>9s} {'ckpt [s]':>9s} "
              f"{'share':>7s} {'ckpt MB':>8s} {'folder MB':>9s}")
        for r in rows:
            print(f"{r['study']:18s} {r['every']:5d} {r['steps']:5d} {r['wall']:9.2f} "
                  f"{r['checkpoint']:9.3f} {100 * r['share']:6.2f}% {r['checkpoint_MB']:8.2f} "
                  f"{r['folder_MB']:9.1f}")


if __name__ == "__main__":
    main()
