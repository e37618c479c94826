"""The README's table of the model levels' peak stresses (section "Model levels") and the
claims drawn from it, recomputed: every cell is `ked steady` of its mechanism, mesh, speed
and level (1080 steps per revolution, the descriptions' damping), equal to the printed figure
to its last printed digit; and the stiffened level's gaps to the exact one are the ones the
README states."""
from __future__ import annotations

import functools
import re

import numpy as np
import pytest

from conftest import REPO, readme_table, run_ked

HEADER = "| mechanism, elements per link | probe | linear | stiffened | exact |"
LEVELS = ["linear", "stiffened", "exact"]


def table_rows():
    """(mechanism, rpm, elements, probes, {level: [printed values as strings]}) per row."""
    rows = []
    for cells in readme_table(HEADER):
        where, probes = cells[0], cells[1]
        match = re.fullmatch(r"`?([\w-]+)`?, ([\d.]+) rpm, (\d+)", where)
        assert match, where
        name, rpm, elements = match.group(1), float(match.group(2)), int(match.group(3))
        values = {level: [v.strip() for v in cell.split("/")]
                  for level, cell in zip(LEVELS, cells[2:5])}
        rows.append((name, rpm, elements, [p.strip() for p in probes.split("/")], values))
    return rows


ROWS = table_rows()


@functools.lru_cache(maxsize=None)
def steady(name: str, rpm: float, elements: int, level: str, workdir: str):
    args = ["steady", "--elements-per-link", elements, "--level", level, "--speed-rpm", rpm]
    if name != "four-bar":
        args += ["--mechanism", REPO / "examples" / f"{name}.json"]
    path = f"{workdir}/{name}-{rpm}-{elements}-{level}.csv"
    run_ked(*args, "-o", path)
    return np.genfromtxt(path, delimiter=",", names=True)


@pytest.fixture(scope="module")
def workdir(tmp_path_factory):
    return str(tmp_path_factory.mktemp("levels"))


def computed(table, probe: str) -> float:
    """A probe's peak |midspan stress| [MPa] or the torque swing [N m]."""
    if probe == "torque swing":
        return float(np.ptp(table["crank_torque_Nm"]))
    return float(np.max(np.abs(table[f"{probe}_midspan_stress_Pa"]))) / 1e6


def tolerance(printed: str) -> float:
    """Half a unit of the printed figure's last digit (a figure ending in 0 without a decimal
    point is rounded to tens)."""
    if "." in printed:
        return 0.5 * 10.0 ** -len(printed.split(".")[1]) + 1e-9
    return 5.0 if printed.endswith("0") else 0.5


def test_the_table_has_every_example_and_both_meshes():
    names = {row[0] for row in ROWS}
    assert {"four-bar", "four_bar_loaded", "slider_crank", "six_bar", "six_bar_ternary"} <= names
    assert len(ROWS) >= 9


@pytest.mark.parametrize("row", ROWS, ids=[f"{r[0]}-{r[2]}-{r[3][0]}" for r in ROWS])
def test_every_cell_is_ked_steady_to_its_last_digit(row, workdir):
    name, rpm, elements, probes, values = row
    for level in LEVELS:
        table = steady(name, rpm, elements, level, workdir)
        for probe, printed in zip(probes, values[level], strict=True):
            value = computed(table, probe)
            assert abs(value - float(printed)) <= tolerance(printed), (
                f"{name}, {elements} el., {level}, {probe}: computed {value:.4f}, "
                f"printed {printed}")


def test_the_stiffened_levels_gaps_to_the_exact_one_are_as_stated(workdir):
    """"within 1.01 % of the exact one in peak stress on the four-bars and the slider-crank,
    within 1.92 % below it on the ternary six-bar, and 2.4 to 6.5 % above it on the six-bar"
    (measured: -1.004 % to +0.78 %, -1.91 % to -1.02 %, +2.42 % to +6.47 %)."""
    text = " ".join((REPO / "README.md").read_text().split())
    assert ("The stiffened level is within 1.01 % of the exact one in peak stress on the "
            "four-bars and the slider-crank") in text
    assert "within 1.92 % below it on the ternary six-bar, and 2.4 to 6.5 % above it" in text
    bounds = {"four-bar": (-0.0101, 0.0101), "four_bar_loaded": (-0.0101, 0.0101),
              "slider_crank": (-0.0101, 0.0101), "six_bar_ternary": (-0.0192, 0.0),
              "six_bar": (0.024, 0.065)}
    for name, rpm, elements, probes, _ in ROWS:
        stiffened = steady(name, rpm, elements, "stiffened", workdir)
        exact = steady(name, rpm, elements, "exact", workdir)
        for probe in probes:
            if probe == "torque swing":
                continue
            gap = computed(stiffened, probe) / computed(exact, probe) - 1
            low, high = bounds[name]
            assert low <= gap <= high, (name, elements, probe, gap)


def test_the_torque_figures_after_the_table_are_ked_steadys(workdir):
    """"Its torque swing at 8 elements per link is ... 2189.7 on the loaded four-bar (exact
    2342.7), 906.1 on the ternary six-bar (exact 923.5); the four-bar's torque RMS gap to the
    exact level is 89.5 N m, its mean torque 12.67 N m (exact 11.24)"."""
    text = " ".join((REPO / "README.md").read_text().split())
    assert ("2189.7 on the loaded four-bar (exact 2342.7), 906.1 on the ternary six-bar (exact "
            "923.5); the four-bar's torque RMS gap to the exact level is 89.5 N m, its mean "
            "torque 12.67 N m (exact 11.24)") in text

    def torque(name, rpm, level):
        return steady(name, rpm, 8, level, workdir)["crank_torque_Nm"]

    for name, rpm, stiffened, exact in [("four_bar_loaded", 600.0, 2189.7, 2342.7),
                                        ("six_bar_ternary", 300.0, 906.1, 923.5)]:
        assert abs(np.ptp(torque(name, rpm, "stiffened")) - stiffened) <= 0.05, name
        assert abs(np.ptp(torque(name, rpm, "exact")) - exact) <= 0.05, name
    s, e = torque("four-bar", 600.0, "stiffened"), torque("four-bar", 600.0, "exact")
    assert abs(np.sqrt(np.mean((s - e) ** 2)) - 89.5) <= 0.05
    assert abs(np.mean(s) - 12.67) <= 0.005
    assert abs(np.mean(e) - 11.24) <= 0.005


SPEED_HEADER = "| six-bar speed [rpm] | rocker | output | coupler | connector |"


def speed_rows():
    """(rpm, {probe: (printed linear, stiffened, exact, gap [%])}) per row of the six-bar's
    table by speed."""
    header = SPEED_HEADER.strip("|").split("|")
    probes = [p.strip() for p in header[1:]]
    rows = []
    for cells in readme_table(SPEED_HEADER):
        values = {}
        for probe, cell in zip(probes, cells[1:], strict=True):
            match = re.fullmatch(r"([\d.]+) / ([\d.]+) / ([\d.]+) \(([+-][\d.]+) %\)", cell)
            assert match, cell
            values[probe] = match.groups()
        rows.append((float(cells[0]), values))
    return rows


SPEED_ROWS = speed_rows()


@pytest.mark.parametrize("row", SPEED_ROWS, ids=[f"{r[0]:g}rpm" for r in SPEED_ROWS])
def test_the_six_bars_gap_by_speed_is_ked_steadys(row, workdir):
    """Every cell of the six-bar's table by speed (8 elements per link): the three levels'
    peaks and the stiffened level's gap to the exact one, to their last printed digit."""
    rpm, values = row
    tables = {level: steady("six_bar", rpm, 8, level, workdir) for level in LEVELS}
    for probe, printed in values.items():
        peaks = [computed(tables[level], probe) for level in LEVELS]
        for level, value, figure in zip(LEVELS, peaks, printed[:3], strict=True):
            assert abs(value - float(figure)) <= tolerance(figure), (rpm, probe, level, value)
        gap = 100.0 * (peaks[1] / peaks[2] - 1.0)
        assert abs(gap - float(printed[3])) <= tolerance(printed[3]), (rpm, probe, gap)


def test_the_six_bars_gap_stays_small_up_to_200_rpm_only():
    """"Up to 200 rpm the stiffened level is within 1.5 % of the exact one on every link; at
    250 rpm and above it is not (the connector ... first)", from the table's printed gaps."""
    text = " ".join((REPO / "README.md").read_text().split())
    assert ("Up to 200 rpm the stiffened level is within 1.5 % of the exact one on every link; "
            "at 250 rpm and above it is not") in text
    speeds = [rpm for rpm, _ in SPEED_ROWS]
    assert {150.0, 200.0, 250.0, 300.0, 350.0} <= set(speeds)
    for rpm, values in SPEED_ROWS:
        gaps = {probe: abs(float(v[3])) for probe, v in values.items()}
        if rpm <= 200.0:
            assert max(gaps.values()) <= 1.5, (rpm, gaps)
        else:
            assert max(gaps.values()) > 1.5, (rpm, gaps)
            assert max(gaps, key=gaps.get) == "connector", (rpm, gaps)
