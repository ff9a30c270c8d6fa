"""Every Python block of the README runs as given, serially and on 2 MPI ranks.

Each block is written to a file and run in a fresh folder with the test's Python (as dolfinx
tests its demos); it must exit cleanly and leave the pictures it says it writes. A block that
stops working is a README that no longer tells the truth.
"""

import pathlib
import re
import subprocess
import sys

import pytest

README = pathlib.Path(__file__).parents[1] / "README.md"
MPIEXEC = pathlib.Path(sys.executable).parent / "mpiexec"
BLOCKS = re.findall(r"^```python\n(.*?)^```", README.read_text(), flags=re.S | re.M)


def test_the_readme_has_its_blocks():
    assert len(BLOCKS) >= 3


@pytest.mark.parametrize("ranks", [1, 2])
@pytest.mark.parametrize("index", range(len(BLOCKS)))
def test_readme_block_runs(index, ranks, tmp_path):
    block = BLOCKS[index]
    script = tmp_path / f"readme_block_{index}.py"
    script.write_text(block)
    command = [sys.executable, str(script)]
    if ranks > 1:
        command = [str(MPIEXEC), "-n", str(ranks), *command]
    result = subprocess.run(command, cwd=tmp_path, capture_output=True, text=True, timeout=600)
    assert result.returncode == 0, result.stderr[-4000:]
    for picture in re.findall(r'"([\w.]+\.png)"', block):
        assert (tmp_path / picture).stat().st_size > 10_000, picture
