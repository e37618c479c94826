"""Design studies (scripts/sweep.py, python/ked_sweep) on Dask against single-process runs.

A 12-case study (4 crank speeds x 3 crank lengths, one length too long for the crank to turn
a whole revolution: 4 cases fail in the FMU's fmi2ExitInitializationMode) runs once through
the command line on a 2-worker LocalCluster. Its table must equal, to round-off, the same
cases run one by one in this process, and one case must equal an independent run of the
project's own steady-start helper (a fresh instance, `conftest.steady_start_run`) reduced with
numpy. The failing cases carry the FMU's error message and the others complete. Resume: a
second run skips every case; rows deleted from the CSV (or the parquet file removed) are run
again and the table comes back equal. An existing cluster (`--scheduler`) extracts the FMU
once per worker and creates one instance per worker, reused through fmi2Reset.
"""
import math
import os
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest

from conftest import LOG, REPO, steady_start_run

sys.path.insert(0, str(REPO / "python"))

from ked_sweep import worker  # noqa: E402


class _SessionLog:
    """conftest's process-wide log collector for the cases run in this process (fmpy's
    logger proxy serves one Python logger per process: a second one would take the other
    tests' messages)."""

    callbacks = LOG.callbacks

    @staticmethod
    def take(name):
        messages = LOG.messages(name)
        LOG.clear(name)
        return [(status, text) for status, _, text in messages]


worker.set_log(_SessionLog())
from ked_sweep.study import (case_id, limited, load_study, make_cases,  # noqa: E402
                             model_variables, parse_study, read_csv, read_results, run_study)

SPEEDS_RPM = [450.0, 600.0, 750.0, 900.0]
CRANK_LENGTHS = [0.3, 0.3048, 1.5]  # 1.5 m: the linkage locks (cannot be assembled around)
OUTPUTS = {
    "rocker.midspan.stress": ["peak", "max", "min", "rms", "mean", "peak_angle"],
    "crank.torque": ["peak", "rms"],
}
REDUCTIONS = [f"{o}.{r}" for o, rs in OUTPUTS.items() for r in rs]


def study_toml(fmu_path) -> str:
    outputs = "\n".join(f'"{o}" = {rs!r}'.replace("'", '"') for o, rs in OUTPUTS.items())
    return f"""
[study]
name = "small"
fmu = "{fmu_path}"

[fixed]
"mesh.elements_per_link" = 1
"model.level" = 0

[parameters."crank.speed"]
values = {SPEEDS_RPM!r}
unit = "rpm"

[parameters."crank.length"]
values = {CRANK_LENGTHS!r}

[outputs]
{outputs}
"""


@pytest.fixture(scope="module")
def study_file(fmu_path, tmp_path_factory):
    path = tmp_path_factory.mktemp("study") / "small.toml"
    path.write_text(study_toml(fmu_path))
    return path


@pytest.fixture(scope="module")
def dask_run(study_file, tmp_path_factory):
    """The study through the command line on a 2-worker LocalCluster."""
    out = tmp_path_factory.mktemp("dask")
    env = dict(os.environ)
    proc = subprocess.run([sys.executable, str(REPO / "scripts" / "sweep.py"), str(study_file),
                           "--workers", "2", "--output", str(out), "--no-progress"],
                          capture_output=True, text=True, timeout=300, env=env)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return out, proc.stdout


@pytest.fixture(scope="module")
def serial(study_file, fmu_path):
    """The same cases, one after the other in this process (no Dask)."""
    study = load_study(study_file)
    cases = make_cases(study, model_variables(fmu_path))
    data = fmu_path.read_bytes()
    digest = worker.fmu_digest(data)
    return cases, [worker.run_case(c, data, digest, study.outputs) for c in cases]


def test_the_study_has_its_cases(study_file, fmu_path):
    cases = make_cases(load_study(study_file), model_variables(fmu_path))
    assert len(cases) == 12
    speeds = sorted({c["crank.speed"] for c in cases})
    assert np.allclose(speeds, np.array(SPEEDS_RPM) * math.pi / 30, rtol=1e-15)
    assert len({case_id(c) for c in cases}) == 12


def test_dask_equals_single_process_runs(dask_run, serial):
    out, stdout = dask_run
    df = read_results(out)
    cases, results = serial
    assert len(df) == 12
    assert "12 run (8 ok, 4 failed, 0 with FMU warnings) on 2 worker(s)" in stdout
    by_id = df.set_index("case_id")
    workers = set()
    for case, result in zip(cases, results):
        row = by_id.loc[case_id(case)]
        for name, value in case.items():
            assert row[name] == value, name
        assert row["status"] == result["status"], case
        for col in REDUCTIONS:
            if result["status"] == "ok":
                assert row[col] == pytest.approx(result[col], rel=1e-12, abs=0), (case, col)
            else:
                assert math.isnan(row[col]) and math.isnan(result[col])
        workers.add(row["worker"])
    assert len(workers) == 2  # both worker processes ran cases


def test_a_failing_case_is_recorded_and_the_others_complete(dask_run):
    df = read_results(dask_run[0])
    failed = df[df["status"] == "error"]
    assert sorted(failed["crank.length"].unique()) == [1.5]
    assert len(failed) == 4
    for message in failed["error"]:
        assert "the linkage locks" in message, message
    done = df[df["status"] == "ok"]
    assert len(done) == 8 and (done["error"] == "").all()
    assert np.all(np.isfinite(done[REDUCTIONS].to_numpy(dtype=float)))


def test_a_case_equals_an_independent_steady_start_run(dask_run, unzipdir, md):
    """The 600 rpm benchmark case against conftest's steady-start run (a fresh instance)
    reduced with numpy: peak, extremes, RMS and mean over the 360 samples of the revolution,
    the angle of the peak."""
    df = read_results(dask_run[0])
    row = df[(df["crank.length"] == 0.3048) & np.isclose(df["crank.speed"], 20 * math.pi)].iloc[0]
    _, values = steady_start_run(unzipdir, md, {"crank.length": 0.3048}, omega=20 * math.pi,
                                 outputs=["rocker.midspan.stress", "crank.torque"])
    s, q = values[:360, 0], values[:360, 1]
    assert row["rocker.midspan.stress.peak"] == pytest.approx(np.abs(s).max(), rel=1e-12)
    assert row["rocker.midspan.stress.max"] == pytest.approx(s.max(), rel=1e-12)
    assert row["rocker.midspan.stress.min"] == pytest.approx(s.min(), rel=1e-12)
    assert row["rocker.midspan.stress.rms"] == pytest.approx(np.sqrt(np.mean(s**2)), rel=1e-12)
    assert row["rocker.midspan.stress.mean"] == pytest.approx(np.mean(s), rel=1e-9,
                                                              abs=1e-12 * np.abs(s).max())
    assert row["rocker.midspan.stress.peak_angle"] == float(np.argmax(np.abs(s)))
    assert row["crank.torque.rms"] == pytest.approx(np.sqrt(np.mean(q**2)), rel=1e-12)
    # The benchmark's peak (README: about 206 MPa at 600 rpm).
    assert 1.5e8 < row["rocker.midspan.stress.peak"] < 2.5e8


def test_the_tables_carry_units_and_agree(dask_run):
    out = dask_run[0]
    header = (out / "results.csv").read_text().splitlines()[0].split(",")
    assert "rocker.midspan.stress.max [Pa]" in header
    assert "rocker.midspan.stress.peak_angle [deg]" in header
    assert "crank.speed [rad/s]" in header and "crank.torque.rms [N.m]" in header
    assert "status" in header and "error" in header
    csv = read_csv(out / "results.csv")
    pq = pd.read_parquet(out / "results.parquet")
    assert list(csv.columns) == list(pq.columns)
    assert read_results(out).attrs["units"]["rocker.midspan.stress.max"] == "Pa"
    num = ["crank.speed", "crank.length", *REDUCTIONS]
    assert np.array_equal(csv[num].to_numpy(dtype=float), pq[num].to_numpy(dtype=float),
                          equal_nan=True)
    assert (out / "maps.png").is_file()


def test_resume_skips_done_cases_and_completes_deleted_ones(dask_run, study_file, tmp_path):
    import shutil

    out = tmp_path / "resume"
    shutil.copytree(dask_run[0], out)
    before = read_results(out)
    study = load_study(study_file)
    lines = []
    _, summary = run_study(study, out, workers=0, progress=False, plots=False, log=lines.append)
    assert (summary.skipped, summary.ran) == (12, 0), lines
    # Delete 5 rows (cases 2 and 5 failed) from the CSV only: they are run again.
    csv = (out / "results.csv").read_text().splitlines()
    kept = [csv[0]] + [line for i, line in enumerate(csv[1:]) if i not in (0, 1, 2, 5, 7)]
    (out / "results.csv").write_text("\n".join(kept) + "\n")
    _, summary = run_study(study, out, workers=0, progress=False, plots=False, log=lines.append)
    assert (summary.skipped, summary.ran, summary.failed) == (7, 5, 2), lines
    after = read_results(out)
    assert list(after["case_id"]) == list(before["case_id"])
    assert np.allclose(after[REDUCTIONS].to_numpy(dtype=float),
                       before[REDUCTIONS].to_numpy(dtype=float), rtol=1e-12, atol=0,
                       equal_nan=True)
    # Without the parquet file and with only 3 rows left in the CSV.
    (out / "results.parquet").unlink()
    csv = (out / "results.csv").read_text().splitlines()
    (out / "results.csv").write_text("\n".join(csv[:4]) + "\n")
    _, summary = run_study(study, out, workers=0, progress=False, plots=False, log=lines.append)
    assert (summary.skipped, summary.ran) == (3, 9), lines
    assert len(read_results(out)) == 12


def test_an_existing_cluster_reuses_one_extraction_and_instance_per_worker(study_file,
                                                                          tmp_path):
    from dask.distributed import Client, LocalCluster

    study = load_study(study_file)
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                      dashboard_address=None) as cluster, Client(cluster) as client:
        df, summary = run_study(study, tmp_path, scheduler=cluster.scheduler_address,
                                limit=6, progress=False, plots=False, log=lambda s: None)
        assert (summary.ran, summary.workers) == (6, 2)
        caches = client.run(lambda: __import__("ked_sweep.worker").worker.cache_info())
    ran = df["worker"].value_counts()
    for info in caches.values():
        # at most one FMU per worker, one instance each (reset after failures too)
        assert len(info) <= 1
        for created, idle in info.values():
            assert (created, idle) == (1, 1)
    assert sum(len(i) for i in caches.values()) == len(ran)


def test_the_example_studies_parse(fmu_path):
    variables = model_variables(fmu_path)
    speed = make_cases(load_study(REPO / "examples/studies/speed_sweep.toml"), variables)
    rpm = np.array([c["crank.speed"] for c in speed]) * 30 / math.pi
    assert len(speed) == 29 and rpm[0] == pytest.approx(100) and rpm[-1] == pytest.approx(1500)
    assert np.any(np.abs(rpm - 600) < 1e-9)
    tolerance = load_study(REPO / "examples/studies/tolerance.toml")
    cases = make_cases(tolerance, variables)
    assert len(cases) == 200 and cases == make_cases(tolerance, variables)  # seeded
    lengths = np.array([c["crank.length"] for c in cases])
    assert np.all(np.abs(lengths - 0.3048) <= 1e-4) and lengths.std() > 2e-5
    e = np.array([c["material.E"] for c in cases])
    assert abs(e.mean() / 70.3e9 - 1) < 0.003 and 0.008 < e.std() / 70.3e9 < 0.012
    damping = make_cases(load_study(REPO / "examples/studies/damping_speed.toml"), variables)
    assert len(damping) == 8 * 13
    spread = [case_id(speed[i]) for i in (0, 7, 14, 21, 28)]
    assert [case_id(c) for c in limited(speed, 5)] == spread


def test_a_bad_description_names_the_entry():
    from ked_sweep.study import StudyError

    with pytest.raises(StudyError, match="parameters.crank.speed.step"):
        parse_study({"parameters": {"crank.speed": {"start": 1, "stop": 2, "step": 0}},
                     "outputs": {"crank.torque": ["peak"]}})
    with pytest.raises(StudyError, match="unknown reduction 'median'"):
        parse_study({"outputs": {"crank.torque": ["median"]}})


def test_the_sensitivity_ranking_recovers_a_known_linear_model():
    """y = 3 x1 - 1 x2 + 0 x3 (+ 1 % noise) with x ~ uniform: the standardized regression
    coefficients are b_j std(x_j) / std(y), ranked by magnitude, and R^2 is about 1."""
    from ked_sweep.plots import sensitivity

    study = parse_study({
        "parameters": {n: {"distribution": "uniform", "low": 0.0, "high": 1.0}
                       for n in ("a", "b", "c")},
        "monte_carlo": {"samples": 400, "seed": 3}, "outputs": {"y": ["peak"]}})
    rng = np.random.default_rng(5)
    x = rng.uniform(0.0, 1.0, (400, 3))
    y = 3 * x[:, 0] - x[:, 1] + 0.01 * rng.standard_normal(400)
    ok = pd.DataFrame({"a": x[:, 0], "b": x[:, 1], "c": x[:, 2], "y.peak": y})
    table = sensitivity(study, ok).set_index("parameter")
    expected = np.array([3.0, -1.0, 0.0]) * x.std(axis=0) / y.std()
    assert np.allclose(table.loc[["a", "b", "c"], "src"], expected, atol=5e-3)
    assert list(table.sort_values("rank").index) == ["a", "b", "c"]
    assert table["r2"].iloc[0] > 0.999
    assert table.loc["a", "spearman"] > 0.9 and table.loc["b", "spearman"] < -0.2


def test_a_second_sweep_on_the_same_folder_is_refused(study_file, tmp_path):
    import fcntl

    from ked_sweep.study import StudyError

    with open(tmp_path / ".sweep.lock", "w") as held:
        fcntl.flock(held, fcntl.LOCK_EX | fcntl.LOCK_NB)
        with pytest.raises(StudyError, match="another sweep is writing to this folder"):
            run_study(load_study(study_file), tmp_path, workers=0, progress=False)


def test_in_process_cases_keep_the_sessions_fmu_log(serial, unzipdir, md):
    """The cases run in this process report the FMU's messages through the session's log
    collector, which still serves the other tests' instances afterwards."""
    from conftest import FMICallException, Slave

    cases, results = serial
    failed = [r for c, r in zip(cases, results) if c["crank.length"] == 1.5]
    assert failed and all("the linkage locks" in r["error"] for r in failed)
    with Slave(unzipdir, md) as s:
        with pytest.raises(FMICallException):
            s.fmu.getReal([0])  # no fmi2Get* before fmi2EnterInitializationMode
        assert s.error_messages() == ["fmi2GetReal: Illegal call sequence."]


def _campbell_study(campbell, fixed=None):
    text = {"parameters": {"crank.speed": {"values": [300.0, 600.0], "unit": "rpm"}},
            "outputs": {"rocker.midspan.stress": ["peak"]}, "campbell": campbell}
    if fixed:
        text["fixed"] = fixed
    return parse_study(text)


def test_the_campbell_diagrams_model_is_the_studys():
    """`[campbell] level` and `elements_per_link`, else the cases' fixed model.level and
    mesh.elements_per_link, else the FMU's defaults; `geometric_stiffening` as before (true:
    stiffened, false: linear); a level that does not exist is refused with the entry named."""
    from ked_sweep.plots import campbell_model
    from ked_sweep.study import StudyError

    assert campbell_model(_campbell_study({})) == ("stiffened", 12)
    fixed = {"model.level": 2, "mesh.elements_per_link": 4}
    assert campbell_model(_campbell_study({}, fixed)) == ("exact", 4)
    assert campbell_model(_campbell_study({"level": "linear", "elements_per_link": 2},
                                          fixed)) == ("linear", 2)
    assert campbell_model(_campbell_study({"geometric_stiffening": False})) == ("linear", 12)
    assert campbell_model(_campbell_study({"geometric_stiffening": True},
                                          {"model.level": 0})) == ("stiffened", 12)
    with pytest.raises(StudyError, match="campbell.level = 'rigid'"):
        _campbell_study({"level": "rigid"})
    with pytest.raises(StudyError, match="campbell.elements_per_link = 0"):
        _campbell_study({"elements_per_link": 0})
    with pytest.raises(StudyError, match="campbell.elements_per_link = True"):
        _campbell_study({"elements_per_link": True})
    with pytest.raises(StudyError, match="give `level` or `geometric_stiffening`, not both"):
        _campbell_study({"level": "exact", "geometric_stiffening": True})
    swept = {"parameters": {"crank.speed": {"values": [300.0, 600.0], "unit": "rpm"},
                            "model.level": {"values": [1, 2]}},
             "outputs": {"rocker.midspan.stress": ["peak"]}, "campbell": {}}
    with pytest.raises(StudyError, match="model.level varies over the cases"):
        parse_study(swept)
    swept["campbell"] = {"level": "exact"}
    assert campbell_model(parse_study(swept)) == ("exact", 12)


def test_the_campbell_defaults_are_the_fmus(fmu_path, tmp_path):
    """Without the FMU at hand the diagram takes the exported FMUs' defaults (checked here
    against the FMU's start values); with it, the FMU's own start values and mechanism: an FMU
    of the six-bar exported at 3 elements per link gives `ked modes` of the six-bar at 3."""
    from ked_sweep.plots import (DEFAULT_ELEMENTS_PER_LINK, DEFAULT_LEVEL, campbell,
                                 campbell_model)
    from ked_sweep.study import ked_bin

    variables = model_variables(fmu_path)
    assert int(variables["model.level"].start) == DEFAULT_LEVEL
    assert int(variables["mesh.elements_per_link"].start) == DEFAULT_ELEMENTS_PER_LINK
    six_bar = tmp_path / "six_bar.fmu"
    subprocess.run([str(ked_bin()), "export", "--mechanism", str(REPO / "examples/six_bar.json"),
                    "--elements-per-link", "3", "-o", str(six_bar)], check=True,
                   capture_output=True)
    study = _campbell_study({"modes": 1, "crank_angle_step_deg": 180})
    assert campbell_model(study, six_bar) == ("stiffened", 3)
    table, _ = campbell(study, [300.0, 600.0], six_bar)
    out = subprocess.run([str(ked_bin()), "modes", "--mechanism", str(REPO / "examples/six_bar.json"),
                          "--level", "stiffened", "--elements-per-link", "3", "--speed-rpm",
                          "600.0", "--crank-angles", "0,180", "--count", "1"],
                         check=True, capture_output=True, text=True).stdout
    f = [float(line.split(",")[1]) for line in out.strip().splitlines()[1:]]
    row = table.set_index("speed_rpm").loc[600.0]
    assert (row["f_min_Hz"], row["f_max_Hz"]) == (min(f), max(f))


def test_the_campbell_table_is_ked_modes_at_each_speed():
    """The band over the crank angle of every mode is `ked modes` of the study's level and
    mesh at that speed (run here on its own); at the exact level the speed raises the
    frequencies more than at the stiffened one (the tangent about the deflection has terms
    of the first order in it beyond K_G: README, Results), and more at 600 than at 300 rpm."""
    from ked_sweep.plots import campbell
    from ked_sweep.study import ked_bin

    cfg = {"modes": 2, "crank_angle_step_deg": 120, "elements_per_link": 2}
    tables = {}
    for level in ("stiffened", "exact"):
        table, _ = campbell(_campbell_study({**cfg, "level": level}), [300.0, 600.0])
        tables[level] = table.set_index(["speed_rpm", "mode"])
    for rpm in (300.0, 600.0):
        out = subprocess.run([str(ked_bin()), "modes", "--level", "exact", "--elements-per-link",
                              "2", "--speed-rpm", repr(rpm), "--crank-angles", "0,120,240",
                              "--count", "2"], check=True, capture_output=True, text=True).stdout
        f = np.array([[float(v) for v in line.split(",")[1:]]
                      for line in out.strip().splitlines()[1:]])
        for mode in (1, 2):
            row = tables["exact"].loc[(rpm, mode)]
            column = f[:, mode - 1]
            assert (row["f_min_Hz"], row["f_mean_Hz"], row["f_max_Hz"]) == (
                column.min(), column.mean(), column.max())
    rest = campbell(_campbell_study({**cfg, "level": "linear"}), [300.0])[0]
    rest = rest.set_index("mode")["f_mean_Hz"]
    for mode in (1, 2):
        shift = {(level, rpm): tables[level].loc[(rpm, mode), "f_mean_Hz"] - rest[mode]
                 for level in tables for rpm in (300.0, 600.0)}
        assert shift[("exact", 600.0)] > shift[("exact", 300.0)] > 0, shift
        assert shift[("exact", 600.0)] > shift[("stiffened", 600.0)], shift


def test_the_crossings_are_those_of_the_harmonics_with_the_mean_frequencies(monkeypatch):
    """With frequencies linear in the speed, f(n) = 20 + 0.05 n Hz for mode 1 (a band of +-1 Hz
    over the crank angle) and 90 Hz for mode 2, the crossings of k n / 60 are exactly
    n = 20 / (k / 60 - 0.05) and n = 5400 / k inside the grid, and none outside it."""
    from ked_sweep import plots

    def modes_at(speed_rpm, count, angles_deg, *args, **kwargs):
        f1 = 20.0 + 0.05 * speed_rpm + np.array([-1.0, 0.0, 1.0])
        return np.column_stack([f1, np.full(3, 90.0)])

    monkeypatch.setattr(plots, "modes_at", modes_at)
    study = _campbell_study({"modes": 2, "harmonics": 6, "crank_angle_step_deg": 120})
    speeds = np.arange(100.0, 1501.0, 100.0)
    table, cross = plots.campbell(study, speeds)
    first = table[table["mode"] == 1].set_index("speed_rpm")
    assert np.allclose(first["f_mean_Hz"], 20.0 + 0.05 * speeds)
    assert np.allclose(first["f_max_Hz"] - first["f_min_Hz"], 2.0)
    expected = {(1, k): 20.0 / (k / 60.0 - 0.05) for k in range(4, 7)}
    expected.update({(2, k): 5400.0 / k for k in range(4, 7)})
    expected = {key: n for key, n in expected.items() if speeds[0] <= n <= speeds[-1]}
    got = {(int(r["mode"]), int(r["harmonic"])): r["speed_rpm"] for _, r in cross.iterrows()}
    assert got.keys() == expected.keys()
    for key, n in expected.items():
        assert got[key] == pytest.approx(n, rel=1e-12), key
        assert cross.set_index(["mode", "harmonic"]).loc[key, "frequency_Hz"] == pytest.approx(
            key[1] * n / 60.0, rel=1e-12)
