"""The defaults a user gets are what the README ("Defaults") says: the FMUs `ked export` builds
and `ked` itself run the default mesh (12 elements on every link) at level stiffened, whose
peak rocker stress at 600 rpm lies within 1 % of the mesh-converged one (325.4 MPa; 32
elements per link as the fine reference here), and the seed's 18-dof model, one parameter set
away (mesh.elements_per_link = 1, model.level = 0), reproduces the paper's 206.455 MPa."""
import os
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description

from conftest import FMU_PATH, OMEGA, REPO, SEED, steady_start_run

TORQUE_FMU = Path(os.environ.get("KED_FMU_TORQUE", REPO / "out" / "FourBarKED_Torque.fmu"))
DEFAULT_ELEMENTS = 12
DEFAULT_LEVEL = 1  # stiffened
FINE = {"elements_per_link": 32, "level": "stiffened"}


@pytest.fixture(scope="module")
def fine(engine):
    """`ked steady` of the benchmark at 32 elements per link, level stiffened."""
    return engine.steady(seed=False, **FINE)


@pytest.mark.parametrize("path", [FMU_PATH, TORQUE_FMU], ids=["angle", "torque"])
def test_both_fmus_declare_the_default_mesh_and_level(path):
    by_name = {v.name: v for v in read_model_description(str(path)).modelVariables}
    assert int(by_name["mesh.elements_per_link"].start) == DEFAULT_ELEMENTS
    assert int(by_name["model.level"].start) == DEFAULT_LEVEL


def test_the_default_fmu_gives_the_converged_rocker_stress(unzipdir, md, fine):
    """Nothing set but the periodic start at 600 rpm: the peak rocker-midspan stress over
    the first revolution within 1 % of the 32-element one (the defaults' rule), measured
    0.2 %: held to 0.5 %, so that a regression of the default mesh's accuracy shows."""
    _, values = steady_start_run(unzipdir, md, outputs=["rocker.midspan.stress"], seed=False)
    peak = np.max(np.abs(values[:, 0]))
    assert peak == pytest.approx(fine.peak(), rel=0.005)
    assert 3.2e8 < peak < 3.3e8


def test_the_command_line_defaults_are_the_default_mesh_at_level_stiffened(engine, fine):
    """`ked steady` without flags equals `--elements-per-link 12 --level stiffened`, and its
    peak rocker stress is within 1 % of the 32-element one (measured 0.2 %, held to 0.5 %)."""
    default = engine.steady(seed=False)
    explicit = engine.steady(seed=False, elements_per_link=DEFAULT_ELEMENTS, level="stiffened")
    assert np.array_equal(default.table, explicit.table)
    assert default.peak() == pytest.approx(fine.peak(), rel=0.005)


def test_the_seed_set_keeps_its_peak_stress(engine, unzipdir, md):
    """`ked steady --elements-per-link 1 --level linear`: 206.455 MPa (1080 steps per
    revolution; a regression value of the paper's 18-dof model, whose paper prints no
    number); the FMU with mesh.elements_per_link = 1, model.level = 0 gives it within 0.1 %
    (its own 1000 steps per revolution at solver.max_step = 1e-4 s)."""
    seed = engine.steady(elements_per_link=1, level="linear")
    assert seed.peak() == pytest.approx(206.455e6, abs=0.005e6)
    _, values = steady_start_run(unzipdir, md, SEED, omega=OMEGA,
                                 outputs=["rocker.midspan.stress"])
    assert np.max(np.abs(values[:, 0])) == pytest.approx(206.455e6, rel=1e-3)
