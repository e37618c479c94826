"""The README's accuracy of the default mesh (section "Defaults"), recomputed: every cell of
its table of deviations from the mesh-converged peaks (`ked steady` at 1, 8, 10, 12 and 16
elements per link against the Richardson extrapolation of 16 and 32, as
`scripts/mesh_convergence.py` computes them) to its last printed digit, and the statement that
12 elements keep every probe of every shipped example, levels linear and stiffened, within
0.63 % of its converged peak."""
from __future__ import annotations

import functools
import re

import numpy as np
import pytest

from conftest import REPO, readme_table, run_ked

HEADER = ("| example (rpm), probe | level | 1 el. | 8 el. | 10 el. | **12 el.** | 16 el. | "
          "converged [MPa] |")
COUNTS = [1, 8, 10, 12, 16]
FINE = (16, 32)
# The examples as scripts/mesh_convergence.py runs them: description, design speed [rpm].
EXAMPLES = {
    "four-bar": (None, 600.0),
    "four_bar_loaded": ("four_bar_loaded.json", 600.0),
    "slider_crank": ("slider_crank.json", 1432.394488),
    "slider_crank_gas": ("slider_crank_gas.json", 1432.394488),
    "six_bar": ("six_bar.json", 300.0),
    "six_bar_ternary": ("six_bar_ternary.json", 300.0),
}
# The table's probe labels: the ternary six-bar's rocker is the plate's beam D-C.
PROBES = {"plate D-C": "rocker"}


@functools.lru_cache(maxsize=None)
def peaks(example: str, elements: int, level: str, workdir: str) -> dict:
    """Peak |stress| [Pa] of every probe of `ked steady` (1080 steps per revolution)."""
    description, rpm = EXAMPLES[example]
    args = ["steady", "--speed-rpm", repr(rpm), "--elements-per-link", elements,
            "--level", level]
    if description:
        args += ["--mechanism", REPO / "examples" / description]
    path = f"{workdir}/{example}-{elements}-{level}.csv"
    run_ked(*args, "-o", path)
    table = np.genfromtxt(path, delimiter=",", names=True)
    return {name[: -len("_midspan_stress_Pa")]: float(np.max(np.abs(table[name])))
            for name in table.dtype.names if name.endswith("_midspan_stress_Pa")}


def converged(example, level, workdir) -> dict:
    (n1, n2) = FINE
    p1, p2 = peaks(example, n1, level, workdir), peaks(example, n2, level, workdir)
    return {probe: p2[probe] + (p2[probe] - p1[probe]) / ((n2 / n1) ** 2 - 1.0) for probe in p2}


@pytest.fixture(scope="module")
def workdir(tmp_path_factory):
    return str(tmp_path_factory.mktemp("defaults"))


ROWS = readme_table(HEADER)


def percent(cell: str) -> tuple[float, str]:
    """The deviation [%] a cell prints (bold or not, with or without the MPa in brackets) and
    its printed digits."""
    match = re.search(r"([+-]\d+\.\d+) %", cell)
    assert match, cell
    return float(match.group(1)), match.group(1)


def half_unit(printed: str) -> float:
    return 0.5 * 10.0 ** -len(printed.split(".")[1]) + 1e-9


@pytest.mark.parametrize("row", ROWS[:-1], ids=[r[0] + " " + r[1] for r in ROWS[:-1]])
def test_every_cell_of_the_defaults_table_is_ked_steady(row, workdir):
    label, level = row[0], row[1]
    match = re.fullmatch(r"`?([\w-]+)`? \(([\d.]+)\), (.+)", label)
    assert match, label
    example, probe = match.group(1), match.group(3)
    probe = PROBES.get(probe, probe)
    reference = converged(example, level, workdir)[probe]
    for n, cell in zip(COUNTS, row[2:7], strict=True):
        value = peaks(example, n, level, workdir)[probe]
        deviation, printed = percent(cell)
        assert abs(100 * (value / reference - 1) - deviation) <= half_unit(printed), (
            label, level, n, 100 * (value / reference - 1), cell)
        mpa = re.search(r"\((\d+\.\d+) MPa\)", cell)
        if mpa:
            assert abs(value / 1e6 - float(mpa.group(1))) <= half_unit(mpa.group(1)), cell
    assert abs(reference / 1e6 - float(row[7])) <= half_unit(row[7]), (label, reference)


def test_twelve_elements_keep_every_probe_within_the_stated_bound(workdir):
    """"with 12 elements per link the peak |stress| of every probe of every shipped example
    (...) lies within 0.63 % of its mesh-converged value", and the table's last row: the
    largest deviation over all probes and both levels at each element count."""
    text = " ".join((REPO / "README.md").read_text().split())
    assert ("lies within 0.63 % of its mesh-converged value") in text
    largest = {n: 0.0 for n in COUNTS}
    for example in EXAMPLES:
        for level in ("linear", "stiffened"):
            reference = converged(example, level, workdir)
            for n in COUNTS:
                for probe, value in peaks(example, n, level, workdir).items():
                    deviation = 100 * (value / reference[probe] - 1)
                    if abs(deviation) > abs(largest[n]):
                        largest[n] = deviation
    assert abs(largest[12]) <= 0.63 + 0.005, largest
    last = ROWS[-1]
    assert last[0].startswith("largest over all probes and levels"), last
    for n, cell in zip(COUNTS, last[2:7], strict=True):
        deviation, printed = percent(cell)
        assert abs(largest[n] - deviation) <= half_unit(printed), (n, largest[n], cell)
