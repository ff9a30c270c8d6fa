"""Crack geometry does not depend on the partition: 1, 2 and 3 ranks (crack_geometry_script.py).

The plate's energy against the offset of its crack from an edge and the element edge that
holds the tip; the parts of a plate cut in different ways, with and without ghost cells; the
refusals (a crack outside, a part without support, a crack along the boundary), each raised
on every rank with the same message (the script checks that the ranks agree).
"""

import numpy as np
import pytest
from mpi_scripts import run_json


@pytest.mark.mpi
def test_crack_geometry_is_the_same_on_1_2_and_3_ranks():
    serial = run_json("crack_geometry_script.py", 1)
    for ranks in (2, 3):
        parallel = run_json("crack_geometry_script.py", ranks)
        print(f"\n{ranks} ranks: energies {parallel['energies']}")
        np.testing.assert_allclose(parallel["energies"], serial["energies"], rtol=1e-10)
        assert parallel["tip_edges"] == serial["tip_edges"]
        for key, value in serial.items():
            if key.startswith("parts"):
                for name, part in value.items():
                    np.testing.assert_allclose(parallel[key][name]["areas"], part["areas"],
                                               rtol=1e-10, err_msg=f"{key}: {name}")
                    assert parallel[key][name]["check"] == part["check"], (key, name)
            elif key.startswith(("outside", "rim")):
                assert parallel[key] == value, key
