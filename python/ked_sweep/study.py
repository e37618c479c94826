"""A design study: its description (TOML), its cases, their execution on Dask, the tables.

Description (all sections but ``[outputs]`` optional)::

    [study]
    name = "speed_sweep"
    fmu = "path/to/Model.fmu"        # or: mechanism = "examples/x.json"; neither: the benchmark
    drive = "angle"                  # with `mechanism`/the benchmark: `ked export --drive`

    [fixed]                          # values set on every case (FMU variable = value, SI)
    "damping.beta" = 1.4e-4

    [parameters."crank.speed"]       # a grid: values = [...] or start/stop with step or num
    start = 100
    stop = 1500
    step = 50
    unit = "rpm"                     # the numbers' unit (converted to the FMU's SI unit)

    [parameters."material.E"]        # a distribution (Monte Carlo)
    distribution = "normal"          # normal: mean, std | relative_std; uniform: low, high |
    relative_std = 0.01              #   half_width | relative_half_width (mean/centre: the
                                     #   FMU's start value unless given)
    [monte_carlo]
    samples = 200
    seed = 1

    [outputs]
    "rocker.midspan.stress" = ["peak", "max", "min", "rms", "mean", "peak_angle"]

    [campbell]                       # with a crank.speed grid: campbell.png (plots.py)
    output = "rocker.midspan.stress.peak"
    modes = 3                        # natural frequencies per crank angle (`ked modes --count`)
    harmonics = 8                    # crank harmonics k = 1..8
    crank_angle_step_deg = 10
    level = "exact"                  # `ked modes --level exact --speed-rpm n` (default: the
                                     #   cases' model.level, else stiffened; linear: at rest)
    elements_per_link = 8            # default: the cases' mesh.elements_per_link, else 12

    [plots]
    contours."rocker.midspan.stress.peak" = [1.0e8]   # lines on the heat maps

Cases: the Cartesian product of the grids (in the order given, the last fastest) times the
Monte Carlo samples (sample i draws every distribution from ``numpy.random.default_rng(seed)``,
one vector of ``samples`` draws per distribution in the order given). Every case sets the
fixed values, its grid values and its draws; ``crank.speed`` (rad/s) defaults to the
benchmark's 600 rpm. A case's id is the SHA-1 of its variable values (names and the exact
binary floats), so resuming finds a case again whatever its position in the list.

Tables: ``results.parquet`` (column names ``<variable>`` and ``<output>.<reduction>``, the
unit in each Arrow field's metadata ``unit``) and ``results.csv`` (the same columns, each
header ``name [unit]`` when it has a unit); ``read_results`` reads either back with the plain
names and the units in ``DataFrame.attrs["units"]``. Resume: a case is done when its id is in
every results file of the folder (so deleting rows from either runs them again); the tables
are rewritten every ``FLUSH_SECONDS`` and when a run is interrupted.

Execution: in this process (``workers=0``), on a LocalCluster of one-threaded worker
processes, or on an existing cluster (``scheduler``); the workers get this package through
an ``UploadFile`` plugin and the FMU's bytes through one broadcast ``scatter``, and run
``worker.run_case`` per case.
"""
from __future__ import annotations

import hashlib
import itertools
import json
import math
import os
import re
import subprocess
import sys
import tempfile
import time
import tomllib
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from . import worker

REPO = Path(__file__).resolve().parents[2]
DEFAULT_SPEED = 600.0 * math.pi / 30.0  # rad/s, the benchmark's 600 rpm
# Units the description may use for its numbers: factor to SI and the SI unit.
UNITS = {
    "rpm": (math.pi / 30.0, "rad/s"),
    "mm": (1e-3, "m"),
    "deg": (math.pi / 180.0, "rad"),
    "GPa": (1e9, "Pa"),
    "MPa": (1e6, "Pa"),
}
STATUS_COLUMNS = ["status", "error", "warnings", "seconds", "cpu_seconds", "worker"]
FLUSH_SECONDS = 20.0


class StudyError(ValueError):
    """A study description that cannot be run (the message names the entry and the value)."""


@dataclass
class Parameter:
    name: str
    kind: str  # "grid" or "random"
    values: np.ndarray | None = None  # grid values [SI]
    spec: dict = field(default_factory=dict)  # the distribution's entries
    display_unit: str | None = None  # the unit the description used (plots use it)
    display_scale: float = 1.0  # SI value / display_scale = the number in display_unit


@dataclass
class Study:
    name: str
    path: Path | None
    fmu: Path | None
    mechanism: Path | None
    drive: str
    fixed: dict
    parameters: list[Parameter]
    samples: int
    seed: int
    outputs: dict[str, list[str]]
    campbell: dict | None
    text: dict

    @property
    def grid(self):
        return [p for p in self.parameters if p.kind == "grid"]

    @property
    def random(self):
        return [p for p in self.parameters if p.kind == "random"]


def _path(value, base: Path) -> Path:
    p = Path(value)
    if p.is_absolute():
        return p
    for root in (base, REPO):
        if (root / p).exists():
            return root / p
    return REPO / p


def load_study(path: str | Path) -> Study:
    path = Path(path)
    try:
        text = tomllib.loads(path.read_text())
    except FileNotFoundError:
        raise StudyError(f"{path}: no such study file") from None
    except tomllib.TOMLDecodeError as exc:
        raise StudyError(f"{path}: not valid TOML ({exc})") from None
    return parse_study(text, path)


def parse_study(text: dict, path: Path | None = None) -> Study:
    base = path.parent if path else Path.cwd()
    meta = text.get("study", {})
    fmu = _path(meta["fmu"], base) if "fmu" in meta else None
    mechanism = _path(meta["mechanism"], base) if "mechanism" in meta else None
    if fmu and mechanism:
        raise StudyError("study: give `fmu` or `mechanism`, not both")
    drive = meta.get("drive", "angle")
    if drive != "angle":
        raise StudyError(f"study.drive = {drive!r}: the steady-revolution cases need the "
                         "angle drive")
    params = []
    for name, spec in text.get("parameters", {}).items():
        unit = spec.get("unit")
        if unit is not None and unit not in UNITS:
            raise StudyError(f"parameters.{name}.unit = {unit!r} (known: {', '.join(UNITS)})")
        scale = UNITS[unit][0] if unit else 1.0
        if "distribution" in spec:
            dist = spec["distribution"]
            if dist not in ("normal", "uniform"):
                raise StudyError(f"parameters.{name}.distribution = {dist!r} (normal or uniform)")
            params.append(Parameter(name, "random", spec=dict(spec), display_unit=unit,
                                    display_scale=scale))
            continue
        if "values" in spec:
            values = np.array(spec["values"], dtype=float)
        elif "start" in spec and "stop" in spec:
            start, stop = float(spec["start"]), float(spec["stop"])
            if "num" in spec:
                values = np.linspace(start, stop, int(spec["num"]))
            elif "step" in spec:
                step = float(spec["step"])
                if not step > 0:
                    raise StudyError(f"parameters.{name}.step = {step}: must be positive")
                n = int(math.floor((stop - start) / step + 1e-9)) + 1
                values = start + step * np.arange(n)
            else:
                raise StudyError(f"parameters.{name}: a range needs `step` or `num`")
        else:
            raise StudyError(f"parameters.{name}: give `values`, `start`/`stop` or `distribution`")
        if values.size == 0:
            raise StudyError(f"parameters.{name}: no values")
        params.append(Parameter(name, "grid", values=values * scale, display_unit=unit,
                                display_scale=scale))
    mc = text.get("monte_carlo", {})
    samples = int(mc.get("samples", 0))
    if any(p.kind == "random" for p in params) and samples < 1:
        raise StudyError(f"monte_carlo.samples = {samples}: distributions need samples >= 1")
    outputs = {}
    for name, reductions in text.get("outputs", {}).items():
        reductions = [reductions] if isinstance(reductions, str) else list(reductions)
        for r in reductions:
            if r not in worker.REDUCTIONS:
                raise StudyError(f"outputs.{name}: unknown reduction {r!r} "
                                 f"(known: {', '.join(worker.REDUCTIONS)})")
        outputs[name] = reductions
    if not outputs:
        raise StudyError("outputs: no output to reduce")
    fixed = {k: v for k, v in text.get("fixed", {}).items()}
    campbell = text.get("campbell")
    if campbell is not None:
        level = campbell.get("level")
        if level is not None and level not in ("linear", "stiffened", "exact"):
            raise StudyError(f"campbell.level = {level!r} (linear, stiffened or exact)")
        if level is not None and "geometric_stiffening" in campbell:
            raise StudyError("campbell: give `level` or `geometric_stiffening`, not both")
        elements = campbell.get("elements_per_link")
        if elements is not None and not (type(elements) is int and elements >= 1):
            raise StudyError(f"campbell.elements_per_link = {elements!r}: a whole number >= 1")
        # The diagram has one model: a level or mesh that varies over the cases is named.
        for name, key in (("model.level", "level"), ("mesh.elements_per_link",
                                                      "elements_per_link")):
            given = campbell.get(key) is not None or (
                key == "level" and "geometric_stiffening" in campbell)
            if any(p.name == name for p in params) and not given:
                raise StudyError(f"campbell: {name} varies over the cases; give "
                                 f"campbell.{key} for the diagram")
    return Study(name=meta.get("name", path.stem if path else "study"), path=path, fmu=fmu,
                 mechanism=mechanism, drive=drive, fixed=fixed, parameters=params,
                 samples=samples, seed=int(mc.get("seed", 0)), outputs=outputs,
                 campbell=campbell, text=text)


def ked_bin() -> Path:
    return Path(os.environ.get("KED_BIN", REPO / "target" / "release" / "ked"))


def resolve_fmu(study: Study, workdir: Path) -> Path:
    """The study's FMU: its `fmu`, else `ked export` of its mechanism (or the benchmark)."""
    if study.fmu is not None:
        if not study.fmu.is_file():
            raise StudyError(f"study.fmu = {study.fmu}: no such file")
        return study.fmu
    workdir.mkdir(parents=True, exist_ok=True)
    out = workdir / "model.fmu"
    args = [str(ked_bin()), "export", "--drive", study.drive, "-o", str(out)]
    if study.mechanism is not None:
        args += ["--mechanism", str(study.mechanism)]
    subprocess.run(args, check=True, capture_output=True, text=True)
    return out


def model_variables(fmu: Path) -> dict:
    from fmpy.model_description import read_model_description

    return {v.name: v for v in read_model_description(str(fmu)).modelVariables}


def variable_unit(var) -> str:
    unit = getattr(var, "unit", None)
    if not unit and getattr(var, "declaredType", None) is not None:
        unit = getattr(var.declaredType, "unit", None)
    return unit or ""


def case_id(case: dict) -> str:
    items = sorted((k, float(v).hex()) for k, v in case.items())
    return hashlib.sha1(json.dumps(items).encode()).hexdigest()[:16]


def make_cases(study: Study, variables: dict) -> list[dict]:
    """Every case of the study (fixed values, grid point, Monte Carlo draw), SI values."""
    for name in list(study.fixed) + [p.name for p in study.parameters]:
        if name not in variables:
            raise StudyError(f"{name}: the FMU has no such variable")
    for name in study.outputs:
        if name not in variables:
            raise StudyError(f"outputs.{name}: the FMU has no such variable")
    draws = {}
    if study.random:
        rng = np.random.default_rng(study.seed)
        n = study.samples
        for p in study.random:
            s = p.spec
            nominal = float(variables[p.name].start) if variables[p.name].start is not None else 0.0
            if s["distribution"] == "normal":
                mean = float(s["mean"]) * p.display_scale if "mean" in s else nominal
                if "std" in s:
                    std = float(s["std"]) * p.display_scale
                elif "relative_std" in s:
                    std = abs(mean) * float(s["relative_std"])
                else:
                    raise StudyError(f"parameters.{p.name}: normal needs `std` or `relative_std`")
                draws[p.name] = rng.normal(mean, std, n)
            else:
                if "low" in s and "high" in s:
                    low, high = (float(s["low"]) * p.display_scale,
                                 float(s["high"]) * p.display_scale)
                else:
                    centre = float(s["centre"]) * p.display_scale if "centre" in s else nominal
                    if "half_width" in s:
                        half = float(s["half_width"]) * p.display_scale
                    elif "relative_half_width" in s:
                        half = abs(centre) * float(s["relative_half_width"])
                    else:
                        raise StudyError(f"parameters.{p.name}: uniform needs `low`/`high`, "
                                         "`half_width` or `relative_half_width`")
                    low, high = centre - half, centre + half
                draws[p.name] = rng.uniform(low, high, n)
    grid = [p for p in study.grid]
    points = list(itertools.product(*[p.values for p in grid])) if grid else [()]
    cases = []
    for point in points:
        for i in range(study.samples if study.random else 1):
            case = {k: float(v) for k, v in study.fixed.items()}
            case.update({p.name: float(v) for p, v in zip(grid, point)})
            case.update({name: float(v[i]) for name, v in draws.items()})
            case.setdefault("crank.speed", DEFAULT_SPEED)
            cases.append(case)
    return cases


def limited(cases: list, limit: int | None) -> list:
    """`limit` cases spread evenly over the list (the first and the last among them)."""
    if limit is None or limit >= len(cases):
        return cases
    if limit <= 0:
        return []
    idx = sorted(set(np.linspace(0, len(cases) - 1, limit).round().astype(int).tolist()))
    return [cases[i] for i in idx]


# ----------------------------------------------------------------------------------------
# Tables
# ----------------------------------------------------------------------------------------

_UNIT_HEADER = re.compile(r"^(.*) \[(.*)\]$")


def column_units(study: Study, variables: dict, names: list[str]) -> dict[str, str]:
    units = {"seconds": "s", "cpu_seconds": "s"}
    for name in names:
        if name in variables:
            units[name] = variable_unit(variables[name])
    for out, reductions in study.outputs.items():
        for r in reductions:
            units[f"{out}.{r}"] = "deg" if r == "peak_angle" else variable_unit(variables[out])
    return {k: v for k, v in units.items() if v}


def read_results(folder: str | Path) -> pd.DataFrame | None:
    """The results of a study folder with plain column names (parquet, else CSV), or None."""
    folder = Path(folder)
    pq, csv = folder / "results.parquet", folder / "results.csv"
    if pq.is_file():
        import pyarrow.parquet as papq

        table = papq.read_table(pq)
        df = table.to_pandas()
        df.attrs["units"] = {f.name: f.metadata[b"unit"].decode() for f in table.schema
                             if f.metadata and b"unit" in f.metadata}
        return df
    if csv.is_file():
        return read_csv(csv)
    return None


def read_csv(path: Path) -> pd.DataFrame:
    text = ("error", "warnings", "status", "worker", "case_id")
    df = pd.read_csv(path, keep_default_na=False, na_values=["", "nan", "NaN"],
                     dtype={c: str for c in text})
    names, units = [], {}
    for col in df.columns:
        m = _UNIT_HEADER.match(col)
        name = m.group(1) if m else col
        if m:
            units[name] = m.group(2)
        names.append(name)
    df.columns = names
    for col in text:
        if col in df:
            df[col] = df[col].fillna("")
    df.attrs["units"] = units
    return df


def done_ids(folder: Path, needed: list[str]) -> tuple[set[str], pd.DataFrame | None]:
    """Ids of the cases in every result file of the folder that has all needed columns, and
    those rows (from the parquet file when there is one)."""
    frames = []
    for name in ("results.parquet", "results.csv"):
        p = folder / name
        if p.is_file():
            df = read_results_file(p)
            if all(c in df.columns for c in needed):
                frames.append(df)
            else:
                return set(), None
    if not frames:
        return set(), None
    ids = set(frames[0]["case_id"])
    for df in frames[1:]:
        ids &= set(df["case_id"])
    rows = frames[0][frames[0]["case_id"].isin(ids)].drop_duplicates("case_id", keep="last")
    return ids, rows


def read_results_file(path: Path) -> pd.DataFrame:
    if path.suffix == ".parquet":
        import pyarrow.parquet as papq

        return papq.read_table(path).to_pandas()
    return read_csv(path)


def write_results(df: pd.DataFrame, units: dict, folder: Path) -> None:
    import pyarrow as pa
    import pyarrow.parquet as papq

    folder.mkdir(parents=True, exist_ok=True)
    table = pa.Table.from_pandas(df, preserve_index=False)
    fields = [f.with_metadata({"unit": units[f.name]}) if f.name in units else f
              for f in table.schema]
    schema = pa.schema(fields, metadata={"ked_sweep.units": json.dumps(units)})
    table = table.cast(schema)
    tmp = folder / "results.parquet.tmp"
    papq.write_table(table, tmp)
    tmp.replace(folder / "results.parquet")
    csv = df.rename(columns={c: f"{c} [{units[c]}]" for c in df.columns if c in units})
    tmp = folder / "results.csv.tmp"
    csv.to_csv(tmp, index=False)
    tmp.replace(folder / "results.csv")


# ----------------------------------------------------------------------------------------
# Execution
# ----------------------------------------------------------------------------------------


def _package_zip(folder: Path) -> Path:
    """This package as a zip for the workers of any cluster to import (UploadFile plugin)."""
    path = folder / "ked_sweep.zip"
    pkg = Path(__file__).resolve().parent
    with zipfile.ZipFile(path, "w") as z:
        for f in sorted(pkg.glob("*.py")):
            z.write(f, f"ked_sweep/{f.name}")
    return path


@dataclass
class Summary:
    total: int
    skipped: int
    ran: int
    ok: int
    failed: int
    warned: int  # completed cases whose FMU logged a warning
    setup: float  # starting/connecting the cluster, shipping the code and the FMU [s]
    wall: float  # from then to the last result [s]
    busy: float  # summed wall seconds of the cases run, on their workers
    cpu: float  # summed CPU seconds of the cases run
    workers: int

    def text(self) -> str:
        if not self.ran:
            return f"{self.total} cases: all {self.skipped} already done, nothing to run"
        rate = self.ran / self.wall if self.wall > 0 else float("nan")
        cost = self.busy / self.ran
        cpu = self.cpu / self.ran
        return (f"{self.total} cases: {self.skipped} already done, {self.ran} run "
                f"({self.ok} ok, {self.failed} failed, {self.warned} with FMU warnings) on "
                f"{self.workers} worker(s) in {self.wall:.1f} s (+{self.setup:.1f} s cluster "
                f"setup): {rate:.2f} cases/s, {cost * 1e3:.0f} ms wall, {cpu * 1e3:.0f} ms CPU "
                "per case on a worker")


def run_study(study: Study, output: str | Path, workers: int | None = None,
              scheduler: str | None = None, limit: int | None = None,
              retry_failed: bool = False, progress: bool = True, plots: bool = True,
              log=print) -> tuple[pd.DataFrame, Summary]:
    """Runs the study's cases not yet in `output`, writes the tables (and the plots).

    workers: LocalCluster worker processes (default: one per core); 0 runs the cases in this
    process without Dask. scheduler: the address of an existing Dask cluster instead."""
    output = Path(output)
    output.mkdir(parents=True, exist_ok=True)
    import fcntl

    lock = open(output / ".sweep.lock", "w")
    try:
        fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        lock.close()
        raise StudyError(f"{output}: another sweep is writing to this folder") from None
    try:
        return _run_study(study, output, workers, scheduler, limit, retry_failed, progress,
                          plots, log)
    finally:
        lock.close()


def _run_study(study, output, workers, scheduler, limit, retry_failed, progress, plots, log):
    fmu = resolve_fmu(study, output)
    variables = model_variables(fmu)
    data = fmu.read_bytes()
    digest = worker.fmu_digest(data)
    all_cases = make_cases(study, variables)
    cases = limited(all_cases, limit)
    param_names = list(dict.fromkeys(k for c in all_cases for k in c))
    reduction_names = [f"{o}.{r}" for o, rs in study.outputs.items() for r in rs]
    units = column_units(study, variables, param_names)
    ids = [case_id(c) for c in cases]
    index_of = {case_id(c): i for i, c in enumerate(all_cases)}
    done, old = done_ids(output, ["case_id", *reduction_names, "status"])
    if old is not None and retry_failed:
        old = old[old["status"] == "ok"]
        done = set(old["case_id"])
    todo = [(i, c) for i, c in zip(ids, cases) if i not in done]
    skipped = len(cases) - len(todo)
    columns = ["case", "case_id", *param_names, *reduction_names, *STATUS_COLUMNS]

    rows: list[dict] = []

    def row(cid, case, result):
        r = {"case": index_of[cid], "case_id": cid, **case}
        r.update(result)
        return r

    def frame():
        new = pd.DataFrame(rows, columns=columns) if rows else None
        parts = [p for p in (old, new) if p is not None and len(p)]
        if not parts:
            return pd.DataFrame(columns=columns)
        df = pd.concat(parts, ignore_index=True) if len(parts) > 1 else parts[0]
        extra = [c for c in df.columns if c not in columns]
        df = df.reindex(columns=columns + extra).drop_duplicates("case_id", keep="last")
        return df.sort_values("case", kind="stable").reset_index(drop=True)

    bar = None
    if progress and todo:
        from tqdm import tqdm

        bar = tqdm(total=len(todo), desc=study.name, unit="case", file=sys.stderr)
    start = time.perf_counter()
    last_flush = start
    n_workers = 1
    setup = 0.0
    try:
        if not todo:
            pass
        elif workers == 0 and scheduler is None:
            for cid, case in todo:
                rows.append(row(cid, case, worker.run_case(case, data, digest, study.outputs)))
                if bar:
                    bar.update()
                if time.perf_counter() - last_flush > FLUSH_SECONDS:
                    write_results(frame(), units, output)
                    last_flush = time.perf_counter()
        else:
            from dask.distributed import Client, LocalCluster, as_completed

            cluster = None
            if scheduler is None:
                n = workers or os.cpu_count() or 1
                cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                                       dashboard_address=None, silence_logs=40)
                client = Client(cluster)
            else:
                client = Client(scheduler)
            try:
                n_workers = len(client.scheduler_info(n_workers=-1)["workers"]) if scheduler else n
                # To the workers only (a LocalCluster's scheduler lives in this process).
                from distributed.diagnostics.plugin import UploadFile

                with tempfile.TemporaryDirectory() as tmp:
                    client.register_plugin(UploadFile(str(_package_zip(Path(tmp)))))
                fmu_future = client.scatter(data, broadcast=True, hash=False)
                setup = time.perf_counter() - start
                start = time.perf_counter()  # cases per second count from the cluster being up
                futures = client.map(worker.run_case, [c for _, c in todo], fmu_data=fmu_future,
                                     digest=digest, outputs=study.outputs,
                                     key=[f"ked-case-{cid}-{time.time_ns()}" for cid, _ in todo],
                                     pure=False)
                by_key = {f.key: (cid, case) for f, (cid, case) in zip(futures, todo)}
                for fut in as_completed(futures):
                    cid, case = by_key[fut.key]
                    try:
                        result = fut.result()
                    except Exception as exc:  # noqa: BLE001  (a lost worker: recorded)
                        result = {"status": "error", "error": f"{type(exc).__name__}: {exc}",
                                  "warnings": ""}
                    rows.append(row(cid, case, result))
                    if bar:
                        bar.update()
                    if time.perf_counter() - last_flush > FLUSH_SECONDS:
                        write_results(frame(), units, output)
                        last_flush = time.perf_counter()
            finally:
                client.close()
                if cluster is not None:
                    cluster.close()
    except KeyboardInterrupt:
        # What has completed is kept: the next run resumes from it.
        write_results(frame(), units, output)
        if bar:
            bar.close()
        log(f"interrupted: {len(rows)} new cases written to {output}")
        raise
    wall = time.perf_counter() - start
    if bar:
        bar.close()
    df = frame()
    write_results(df, units, output)
    new = pd.DataFrame(rows, columns=columns)
    ok = new["status"] == "ok"
    summary = Summary(total=len(cases), skipped=skipped, ran=len(rows), ok=int(ok.sum()),
                      failed=int((~ok).sum()), warned=int((ok & (new["warnings"] != "")).sum()),
                      setup=setup, wall=wall, busy=float(new["seconds"].sum()),
                      cpu=float(new["cpu_seconds"].sum()),
                      workers=n_workers if workers != 0 or scheduler else 0)
    log(summary.text())
    failed = new[new["status"] != "ok"] if len(new) else new
    for _, r in failed.head(5).iterrows():
        log(f"  failed case {r['case']} ({r['case_id']}): {r['error']}")
    if plots and len(df):
        from . import plots as plotting

        for p in plotting.make_plots(study, df, units, output, fmu):
            log(f"wrote {p}")
    log(f"wrote {output / 'results.csv'} and {output / 'results.parquet'} ({len(df)} rows)")
    return df, summary

