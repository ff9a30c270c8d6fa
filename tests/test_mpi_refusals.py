"""Refusals that arise on some ranks only are raised on every rank: no run hangs.

Each scenario of tests/refusal_script.py runs on 2 ranks; the failing condition is seen by the
rank(s) that hold a corner cell, or by rank 0 alone (its output), or by the last rank (a NaN).
Every rank must exit non-zero with the same message within 60 s.
"""

import pathlib
import subprocess
import sys

import pytest

SCRIPT = pathlib.Path(__file__).parent / "refusal_script.py"
MPIEXEC = pathlib.Path(sys.executable).parent / "mpiexec"


@pytest.mark.mpi
@pytest.mark.parametrize(("scenario", "message"), [
    ("crossed_twice", r"crosses the cell at \(.*\) twice"),
    ("crossing_cracks", r"crossed by cracks 'a' and 'b'"),
    ("zones_overlap", r"enriched zones of cracks 'a' and 'b' overlap"),
    ("output_on_rank_0", r"Not a directory|File exists|not a directory"),
    ("nan_on_one_rank", r"step not converged"),
])
def test_every_rank_refuses_with_the_same_message(tmp_path, scenario, message):
    import re

    blocker = tmp_path / "a_file"
    blocker.write_text("not a folder")
    result = subprocess.run([str(MPIEXEC), "-n", "2", sys.executable, str(SCRIPT), scenario,
                             str(blocker)], capture_output=True, text=True, timeout=60)
    lines = [line for line in result.stdout.splitlines() if line.startswith("rank ")]
    print(f"\n{scenario}: exit {result.returncode}; " + " | ".join(lines))
    assert result.returncode != 0, result.stdout + result.stderr[-2000:]
    refused = {line.split()[1]: line.split("refused: ", 1)[1] for line in lines
               if " refused: " in line}
    assert set(refused) == {"0", "1"}, result.stdout + result.stderr[-2000:]
    assert len(set(refused.values())) == 1  # the same message on both ranks
    assert re.search(message, refused["0"])
