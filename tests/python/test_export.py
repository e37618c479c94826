"""`ked export --model-identifier`: the renamed FMU loads under its new name (fmpy finds
binaries/linux64/<identifier>.so from the model description), validates clean and computes
what the default FMU computes, bit for bit, for both drives."""
import os
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu
from fmpy.validation import validate_fmu

from conftest import FMU_PATH, OMEGA, REPO, run_ked, seeded

TORQUE_FMU = Path(os.environ.get("KED_FMU_TORQUE", REPO / "out" / "FourBarKED_Torque.fmu"))


@pytest.mark.parametrize("drive, default, outputs", [
    ("angle", FMU_PATH, ["crank.torque", "rocker.midspan.stress"]),
    ("torque", TORQUE_FMU, ["crank.speed", "rocker.midspan.stress"]),
])
def test_renamed_fmu_loads_and_matches_the_default(tmp_path, drive, default, outputs):
    renamed = tmp_path / f"Renamed_{drive}.fmu"
    run_ked("export", "--drive", drive, "--model-identifier", f"Linkage_{drive}", "-o", renamed)
    md = read_model_description(str(renamed))
    assert md.coSimulation.modelIdentifier == f"Linkage_{drive}"
    assert validate_fmu(str(renamed)) == []
    if drive == "angle":
        t = np.array([0.0, 0.05])
        signals = np.array(list(zip(t, OMEGA * t, [OMEGA] * 2, [0.0] * 2)),
                           dtype=[("time", float), ("crank.angle", float),
                                  ("crank.speed", float), ("crank.acceleration", float)])
        start = {}
    else:
        signals = np.array([(0.0, 50.0), (0.05, 50.0)],
                           dtype=[("time", float), ("crank.torque", float)])
        start = {"drive.inertia": 0.025}
    results = [simulate_fmu(str(path), stop_time=0.05, output_interval=1e-3, input=signals,
                            output=outputs, start_values=seeded(start))
               for path in (renamed, default)]
    for name in outputs:
        assert np.array_equal(results[0][name], results[1][name]), name
    assert np.max(np.abs(results[0]["rocker.midspan.stress"])) > 1e6
