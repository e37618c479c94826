"""Figures and derived tables of a study's results.

* One grid parameter: every reduction against it (``reductions.png``).
* Two grid parameters: a heat map of every reduction over the two (``maps.png``).
* Distributions (Monte Carlo): the histogram of every reduction (``distribution.png``) and
  the sensitivity ranking (``sensitivity.png``, ``sensitivity.csv``): for each reduction y
  and drawn parameter x_j, the standardized regression coefficient SRC_j of the linear least
  squares fit  (y - mean y)/std y = sum_j SRC_j (x_j - mean x_j)/std x_j  (with its R^2:
  when R^2 is near 1, SRC_j^2 is the share of the variance of y due to x_j) and Spearman's
  rank correlation (robust to monotonic non-linearity).
* ``[campbell]`` in the study (a speed grid): the natural frequencies of ``ked modes`` at
  frozen crank angles (band over the crank angle, per speed: at level stiffened with the
  kineto-static axial forces in the geometric stiffness, at level exact about the exact
  deflection under the kineto-static loads) against the crank harmonics k n / 60, beside the
  first reduction against speed with the crossings n = 60 f_i(n) / k of the mean frequencies
  marked (``campbell.png``, ``campbell.csv``, ``crossings.csv``). The modes are those of the
  study's model level and mesh (``campbell_model``); other parameters of the cases do not
  enter them.
"""
from __future__ import annotations

import math
import subprocess
import tempfile
from pathlib import Path

import numpy as np
import pandas as pd

MAX_PANELS = 12

# `ked modes --level` of the FMU parameter model.level's values 0, 1, 2.
LEVELS = ("linear", "stiffened", "exact")
# The defaults of an exported FMU's model.level and mesh.elements_per_link (and of `ked
# modes`), for a study without its FMU at hand (tests/python/test_sweep.py checks them
# against the FMU's start values).
DEFAULT_LEVEL = 1
DEFAULT_ELEMENTS_PER_LINK = 12


def campbell_model(study, fmu=None):
    """The model level and elements per link of the Campbell diagram's ``ked modes``: the
    ``[campbell]`` table's ``level`` (``geometric_stiffening = true`` / ``false``: stiffened /
    linear) and ``elements_per_link``, else the cases' own (the study's fixed ``model.level``
    and ``mesh.elements_per_link``, else the start values of the study's FMU ``fmu``), else
    the FMUs' defaults (stiffened, 12)."""
    cfg = study.campbell or {}
    level = cfg.get("level")
    if level is None and "geometric_stiffening" in cfg:
        level = "stiffened" if cfg["geometric_stiffening"] else "linear"
    starts = {"model.level": DEFAULT_LEVEL, "mesh.elements_per_link": DEFAULT_ELEMENTS_PER_LINK}
    if fmu is not None:
        from .study import model_variables

        variables = model_variables(fmu)
        starts = {name: int(variables[name].start) for name in starts}
    starts.update({name: study.fixed[name] for name in starts if name in study.fixed})
    level = level or LEVELS[int(starts["model.level"])]
    return level, int(cfg.get("elements_per_link", starts["mesh.elements_per_link"]))


def campbell_mechanism(study, fmu, folder):
    """The description ``ked modes`` takes: the one packed in the study's FMU ``fmu``
    (``resources/mechanism.json``, written into ``folder``), else the study's ``mechanism``
    (``None``: the built-in benchmark)."""
    if fmu is None:
        return study.mechanism
    import zipfile

    path = Path(folder) / "campbell_mechanism.json"
    with zipfile.ZipFile(fmu) as archive:
        path.write_bytes(archive.read("resources/mechanism.json"))
    return path


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _label(name, units, display=None):
    unit = display or units.get(name, "")
    return f"{name} [{unit}]" if unit else name


def _reductions(study):
    return [f"{o}.{r}" for o, rs in study.outputs.items() for r in rs]


def _grid(panels):
    n = len(panels)
    cols = min(3, n)
    rows = math.ceil(n / cols)
    return rows, cols


def make_plots(study, df: pd.DataFrame, units: dict, folder: Path, fmu=None) -> list[Path]:
    """The figures of the results ``df`` into ``folder`` (``fmu``: the study's FMU, whose
    mechanism and defaults the Campbell diagram takes)."""
    ok = df[df["status"] == "ok"]
    written = []
    if not len(ok):
        return written
    grid, random = study.grid, study.random
    if random:
        written += distribution_plots(study, ok, units, folder)
    elif len(grid) == 1:
        written.append(line_plot(study, ok, units, folder))
    elif len(grid) == 2:
        written.append(heat_maps(study, ok, units, folder))
    if study.campbell is not None and any(p.name == "crank.speed" for p in grid):
        written += campbell_plot(study, ok, units, folder, fmu)
    return written


def _display(p, values):
    return np.asarray(values, dtype=float) / p.display_scale


def line_plot(study, ok, units, folder):
    plt = _plt()
    p = study.grid[0]
    cols = _reductions(study)[:MAX_PANELS]
    rows, ncol = _grid(cols)
    fig, axes = plt.subplots(rows, ncol, figsize=(4.5 * ncol, 3.2 * rows), squeeze=False)
    x = _display(p, ok[p.name])
    order = np.argsort(x)
    warned = (ok["warnings"].astype(str) != "").to_numpy()
    for ax, col in zip(axes.flat, cols):
        y = ok[col].to_numpy()
        ax.plot(x[order], y[order], ".-")
        if warned.any():
            ax.plot(x[warned], y[warned], "o", mfc="none", color="r", ms=6,
                    label="FMU warning")
            ax.legend(fontsize=7)
        ax.set_xlabel(_label(p.name, units, p.display_unit))
        ax.set_ylabel(_label(col, units))
        ax.grid(alpha=0.3)
    for ax in list(axes.flat)[len(cols):]:
        ax.set_visible(False)
    fig.suptitle(study.name)
    fig.tight_layout()
    path = folder / "reductions.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def heat_maps(study, ok, units, folder):
    plt = _plt()
    px, py = study.grid[1], study.grid[0]  # the first grid parameter on the vertical axis
    cols = _reductions(study)[:MAX_PANELS]
    rows, ncol = _grid(cols)
    fig, axes = plt.subplots(rows, ncol, figsize=(5.0 * ncol, 3.8 * rows), squeeze=False)
    from matplotlib.colors import LogNorm

    xs, ys = _display(px, px.values), _display(py, py.values)
    contours = (study.text.get("plots", {}) or {}).get("contours", {})
    warned = ok[ok["warnings"].astype(str) != ""]
    for ax, col in zip(axes.flat, cols):
        table = ok.pivot_table(index=py.name, columns=px.name, values=col, aggfunc="mean")
        table = table.reindex(index=py.values, columns=px.values)
        z = table.to_numpy(dtype=float)
        finite = z[np.isfinite(z)]
        norm = None
        if finite.size and finite.min() > 0 and finite.max() / finite.min() > 10:
            norm = LogNorm(finite.min(), finite.max())
        mesh = ax.pcolormesh(xs, ys, z, shading="nearest", norm=norm)
        fig.colorbar(mesh, ax=ax, label=_label(col, units))
        levels = contours.get(col)
        if levels and finite.size and len(xs) > 1 and len(ys) > 1:
            cs = ax.contour(xs, ys, z, levels=sorted(float(v) for v in np.atleast_1d(levels)),
                            colors="w", linewidths=1.5)
            ax.clabel(cs, fmt="%.3g", fontsize=7)
        if len(warned):
            ax.plot(_display(px, warned[px.name]), _display(py, warned[py.name]), "x",
                    color="r", ms=4, label="FMU warning (linear model exceeded)")
            ax.legend(fontsize=6, loc="lower left")
        ax.set_xlabel(_label(px.name, units, px.display_unit))
        ax.set_ylabel(_label(py.name, units, py.display_unit))
        if len(ys) > 1 and np.all(ys > 0) and ys.max() / ys.min() > 20:
            ax.set_yscale("log")
    for ax in list(axes.flat)[len(cols):]:
        ax.set_visible(False)
    fig.suptitle(f"{study.name} (blank: failed or missing cases; x: the FMU warned)")
    fig.tight_layout()
    path = folder / "maps.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def sensitivity(study, ok) -> pd.DataFrame:
    names = [p.name for p in study.random]
    X = ok[names].to_numpy(dtype=float)
    sx = X.std(axis=0)
    keep = sx > 0
    Z = (X[:, keep] - X[:, keep].mean(axis=0)) / sx[keep]
    rows = []
    for col in _reductions(study):
        y = ok[col].to_numpy(dtype=float)
        sy = y.std()
        src = np.full(len(names), np.nan)
        r2 = np.nan
        if sy > 0 and len(y) > Z.shape[1] + 1:
            zy = (y - y.mean()) / sy
            coef, *_ = np.linalg.lstsq(Z, zy, rcond=None)
            src[keep] = coef
            r2 = 1.0 - float(np.sum((zy - Z @ coef) ** 2) / np.sum(zy**2))
        ranks = ok[names + [col]].rank()
        rho = ranks.corr()[col]
        for j, name in enumerate(names):
            rows.append({"output": col, "parameter": name, "src": src[j],
                         "spearman": float(rho[name]), "r2": r2})
    table = pd.DataFrame(rows)
    table["rank"] = (table.assign(a=table["src"].abs())
                     .groupby("output")["a"].rank(ascending=False, method="first"))
    return table.sort_values(["output", "rank"]).reset_index(drop=True)


def distribution_plots(study, ok, units, folder):
    plt = _plt()
    cols = _reductions(study)[:MAX_PANELS]
    rows, ncol = _grid(cols)
    fig, axes = plt.subplots(rows, ncol, figsize=(4.5 * ncol, 3.2 * rows), squeeze=False)
    for ax, col in zip(axes.flat, cols):
        y = ok[col].to_numpy(dtype=float)
        ax.hist(y, bins=max(10, int(math.sqrt(len(y)))), color="tab:blue", alpha=0.8)
        ax.axvline(np.mean(y), color="k", lw=1)
        m, sd = np.mean(y), np.std(y, ddof=1) if len(y) > 1 else 0.0
        ax.set_title(f"mean {m:.4g}, std {sd:.3g} ({sd / abs(m) * 100:.2f} %)" if m else "",
                     fontsize=8)
        ax.set_xlabel(_label(col, units))
        ax.set_ylabel("cases")
    for ax in list(axes.flat)[len(cols):]:
        ax.set_visible(False)
    fig.suptitle(f"{study.name}: {len(ok)} samples")
    fig.tight_layout()
    paths = [folder / "distribution.png"]
    fig.savefig(paths[0], dpi=110)
    plt.close(fig)
    table = sensitivity(study, ok)
    table.to_csv(folder / "sensitivity.csv", index=False)
    paths.append(folder / "sensitivity.csv")
    fig, axes = plt.subplots(rows, ncol, figsize=(4.5 * ncol, 3.2 * rows), squeeze=False)
    for ax, col in zip(axes.flat, cols):
        t = table[table["output"] == col].sort_values("rank", ascending=False)
        pos = np.arange(len(t))
        ax.barh(pos + 0.2, t["src"], height=0.4, label="SRC")
        ax.barh(pos - 0.2, t["spearman"], height=0.4, label="Spearman")
        ax.set_yticks(pos, t["parameter"], fontsize=8)
        ax.axvline(0, color="k", lw=0.5)
        r2 = t["r2"].iloc[0] if len(t) else np.nan
        ax.set_title(f"{col} (linear R² = {r2:.3f})", fontsize=9)
    axes.flat[0].legend(fontsize=8)
    for ax in list(axes.flat)[len(cols):]:
        ax.set_visible(False)
    fig.tight_layout()
    paths.append(folder / "sensitivity.png")
    fig.savefig(paths[-1], dpi=110)
    plt.close(fig)
    return paths


def modes_at(speed_rpm, count, angles_deg, mechanism=None, level="stiffened",
             elements_per_link=DEFAULT_ELEMENTS_PER_LINK, ked=None):
    """`ked modes` at one crank speed [rpm] and model level (the speed's kineto-static loads
    enter at the levels stiffened and exact): array (len(angles), count) of frequencies [Hz]."""
    from .study import ked_bin

    args = [str(ked or ked_bin()), "modes", "--count", str(count),
            "--crank-angles", ",".join(str(a) for a in angles_deg),
            "--level", level, "--elements-per-link", str(int(elements_per_link))]
    if mechanism is not None:
        args += ["--mechanism", str(mechanism)]
    if level != "linear":
        args += ["--speed-rpm", repr(float(speed_rpm))]
    out = subprocess.run(args, check=True, capture_output=True, text=True).stdout
    lines = [line.split(",") for line in out.strip().splitlines()[1:]]
    return np.array([[float(v) for v in line[1:]] for line in lines])


def campbell(study, speeds_rpm, fmu=None):
    """Frequencies (band over the crank angle) per speed and the harmonic crossings, of the
    study's FMU ``fmu`` if given (its mechanism extracted to a temporary file)."""
    cfg = study.campbell
    count = int(cfg.get("modes", 2))
    harmonics = int(cfg.get("harmonics", 6))
    step = float(cfg.get("crank_angle_step_deg", 10))
    angles = np.arange(0.0, 360.0, step)
    level, elements = campbell_model(study, fmu)
    rows = []
    with tempfile.TemporaryDirectory() as scratch:
        mechanism = campbell_mechanism(study, fmu, scratch)
        for n in speeds_rpm:
            f = modes_at(n, count, angles, mechanism, level, elements)
            for i in range(count):
                rows.append({"speed_rpm": n, "mode": i + 1, "f_min_Hz": f[:, i].min(),
                             "f_mean_Hz": f[:, i].mean(), "f_max_Hz": f[:, i].max()})
    table = pd.DataFrame(rows)
    crossings = []
    for i in range(1, count + 1):
        t = table[table["mode"] == i].sort_values("speed_rpm")
        n, fm = t["speed_rpm"].to_numpy(), t["f_mean_Hz"].to_numpy()
        for k in range(1, harmonics + 1):
            g = k * n / 60.0 - fm
            for j in np.nonzero(np.sign(g[:-1]) * np.sign(g[1:]) <= 0)[0]:
                if g[j] == g[j + 1]:
                    continue
                nc = n[j] - g[j] * (n[j + 1] - n[j]) / (g[j + 1] - g[j])
                crossings.append({"mode": i, "harmonic": k, "speed_rpm": nc,
                                  "frequency_Hz": k * nc / 60.0})
    cross = pd.DataFrame(crossings, columns=["mode", "harmonic", "speed_rpm", "frequency_Hz"])
    return table, cross.drop_duplicates(["mode", "harmonic"]).sort_values("speed_rpm")


def campbell_plot(study, ok, units, folder, fmu=None):
    plt = _plt()
    speeds = np.unique(ok["crank.speed"].to_numpy(dtype=float)) * 30.0 / math.pi
    if len(speeds) < 2:
        return []
    table, cross = campbell(study, speeds, fmu)
    table.to_csv(folder / "campbell.csv", index=False)
    cross.to_csv(folder / "crossings.csv", index=False)
    col = study.campbell.get("output", _reductions(study)[0])
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(12, 4.5))
    order = np.argsort(ok["crank.speed"].to_numpy())
    x = ok["crank.speed"].to_numpy()[order] * 30.0 / math.pi
    a1.plot(x, ok[col].to_numpy()[order], ".-", color="k")
    warned = (ok["warnings"].astype(str) != "").to_numpy()
    if warned.any():
        a1.plot(ok["crank.speed"].to_numpy()[warned] * 30.0 / math.pi,
                ok[col].to_numpy()[warned], "o", mfc="none", color="r", ms=7,
                label="FMU warning: deflection beyond the linear model")
        a1.legend(fontsize=7, loc="lower right")
    a1.set_xlabel("crank speed [rpm]")
    a1.set_ylabel(_label(col, units))
    if study.campbell.get("log_y", True):
        a1.set_yscale("log")
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for _, c in cross.iterrows():
        color = colors[(int(c["mode"]) - 1) % len(colors)]
        a1.axvline(c["speed_rpm"], color=color, ls="--", lw=0.8)
        a1.annotate(f"{int(c['harmonic'])}x f{int(c['mode'])}", (c["speed_rpm"], 1.0),
                    xycoords=("data", "axes fraction"), rotation=90, va="top", ha="right",
                    fontsize=7, color=color)
    a1.set_title(f"{col} against speed; dashed: k x speed = f_i")
    a1.grid(alpha=0.3, which="both")
    n_max = speeds.max()
    for i, t in table.groupby("mode"):
        color = colors[(int(i) - 1) % len(colors)]
        a2.fill_between(t["speed_rpm"], t["f_min_Hz"], t["f_max_Hz"], color=color, alpha=0.3)
        a2.plot(t["speed_rpm"], t["f_mean_Hz"], color=color, label=f"f{i} (band over crank angle)")
    f_top = table["f_max_Hz"].max() * 1.15
    nn = np.array([0.0, n_max])
    for k in range(1, int(study.campbell.get("harmonics", 6)) + 1):
        a2.plot(nn, k * nn / 60.0, color="0.5", lw=0.7)
        n_label = min(n_max, 60.0 * f_top / k * 0.95)
        a2.annotate(f"{k}x", (n_label, k * n_label / 60.0), fontsize=7, color="0.3")
    a2.plot(cross["speed_rpm"], cross["frequency_Hz"], "o", color="k", ms=4, label="crossings")
    a2.set_xlim(0, n_max)
    a2.set_ylim(0, f_top)
    a2.set_xlabel("crank speed [rpm]")
    a2.set_ylabel("frequency [Hz]")
    level, elements = campbell_model(study, fmu)
    a2.set_title(f"Campbell diagram (ked modes, frozen crank angles; {level}, "
                 f"{elements} el./link)")
    a2.legend(fontsize=7, loc="upper left")
    fig.tight_layout()
    path = folder / "campbell.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return [path, folder / "campbell.csv", folder / "crossings.csv"]
