"""Build analysis/verification.ipynb and analysis/speed_vs_error.ipynb (stored without outputs), and, with
--figures, run the same cells here to write docs/figures/*.png and print the verification table.

    python analysis/build_verification_notebooks.py             # write the two notebooks
    python analysis/build_verification_notebooks.py --figures   # also run them: PNGs + markdown tables
    python analysis/build_verification_notebooks.py --collect-speed results/speed_vs_error-full \
        results/speed_vs_error-mpm128                            # write results/reference/full/speed_vs_error.csv

Executed on their own, the notebooks save their figures into docs/figures/ only with MPM_EXPORT_FIGURES=1.

Both notebooks read the committed summaries in results/reference/full/ (written by `sweep run ... --profile
full`, copied there), so they run without re-simulating anything.
"""

from __future__ import annotations

import sys
from pathlib import Path

import nbformat
from nbformat.v4 import new_code_cell, new_markdown_cell, new_notebook

ROOT = Path(__file__).resolve().parents[1]

SETUP = '''\
import os
from pathlib import Path
import numpy as np
import pandas as pd
import matplotlib
import matplotlib.pyplot as plt
from experiments.metrics.verification import observed_order

ROOT = next(p for p in [Path.cwd(), *Path.cwd().parents] if (p / "configs" / "verification").is_dir())
REF = ROOT / "results" / "reference" / "full"
FIG = ROOT / "docs" / "figures"
EXPORT = bool(os.environ.get("MPM_EXPORT_FIGURES"))  # save the figures into docs/figures/ (for the README)'''

# ---------------------------------------------------------------------- verification notebook
VERIFY_TABLE = '''\
# case: (csv, headline error column, rows used (query), reference answer)
CASES = {
    "free fall, fixed dt (discrete exact)": ("free_fall", "ff.discrete", "fixed_dt == fixed_dt",
                                             "y0 + v0 t + 1/2 g t (t + dt)"),
    "free fall, adaptive dt (continuous)": ("free_fall", "ff.continuous", "fixed_dt != fixed_dt",
                                            "y0 + v0 t + 1/2 g t^2"),
    "fixed-end bar: period, 4 ppc": ("fixed_end_bar", "bar.period_error", "ppc == 4",
                                     "4 L / c, c = sqrt(E / rho), nu = 0"),
    "fixed-end bar: period, 9 ppc": ("fixed_end_bar", "bar.period_error", "ppc == 9",
                                     "4 L / c, c = sqrt(E / rho), nu = 0"),
    "fixed-end bar: v_com, 4 ppc": ("fixed_end_bar", "bar.vcom_error", "ppc == 4", "triangle wave, period 4 L / c"),
    "fixed-end bar: v_com, 9 ppc": ("fixed_end_bar", "bar.vcom_error", "ppc == 9", "triangle wave, period 4 L / c"),
    "sine bar: period, ppc 4-36, image wall": ("sine_bar", "sine.period_error", "n_grid > 0",
                                               "4 L / c, first mode (Steffen et al. 2008)"),
    "sine bar: displacement, ppc 4-36, image wall": ("sine_bar", "sine.displacement_error", "n_grid > 0",
                                                     "u = (v0 / w) sin(pi X / 2L) sin(w t)"),
    "P-wave front speed": ("wave_front", "wave.speed_error", "n_grid > 0", "c_p = sqrt((lambda + 2 mu) / rho)"),
    "P-wave speed from momentum": ("wave_front", "wave.momentum_speed_error", "n_grid > 0",
                                   "p = m v0 (1 - c_p t / L)"),
    "elastic column: settlement, 4 ppc (lattice, image walls)": ("elastic_column", "col.settlement_error", "ppc == 4",
                                          "rho g H^2 / (2 M), M = lambda + 2 mu"),
    "elastic column: settlement, 9 ppc (lattice, image walls)": ("elastic_column", "col.settlement_error", "ppc == 9",
                                          "rho g H^2 / (2 M), M = lambda + 2 mu"),
    "elastic column: stress profile, 9 ppc (lattice, image walls)": ("elastic_column", "col.stress_error", "ppc == 9",
                                              "sigma_yy = -rho g (H - y)"),
    "spinning disk, APIC: L drift": ("spinning_disk", "spin.angular", "transfer == 'apic'", "L conserved"),
    "spinning disk, PIC (control): L drift": ("spinning_disk", "spin.angular", "transfer == 'pic'", "L conserved"),
    "dam break: front RMS (Z), 4 ppc": ("dam_break", "dam.rms", "ppc == 4", "Martin & Moyce 1952 (a = 2.25 in)"),
    "sand collapse: runout vs Lube": ("sand_collapse", "sand.error_lube", "n_grid > 0",
                                      "(L - L0) / L0 = 1.2 a (Lube 2005)"),
    "pool at rest: max speed / sqrt(g H) (image walls, lattice, hydrostatic)": (
        "pool_at_rest", "rest.max_speed", "boundary == 'image' and sampling == 'lattice' and hydrostatic",
        "at rest: below 1e-3"),
}


def verification_table():
    rows = []
    for label, (case, col, query, ref) in CASES.items():
        df = pd.read_csv(REF / f"verification_{case}.csv").query(query)
        df = df[df["status"] == "ok"].sort_values("n_grid")
        order, pairs = observed_order(1.0 / df["n_grid"], df[col])
        rows.append({"case": label, "n_grid": " / ".join(str(n) for n in df["n_grid"]),
                     "error": " / ".join(f"{e:.3g}" for e in df[col]), "observed order": order,
                     "pairwise orders": " / ".join(f"{p:.2f}" for p in pairs), "reference": ref})
    return pd.DataFrame(rows)


table = verification_table()
table'''

VERIFY_PPC = '''\
# particles per cell: the same sweeps at 9 ppc (where swept)
rows = []
for case, col in [("fixed_end_bar", "bar.vcom_error"), ("elastic_column", "col.settlement_error"),
                  ("dam_break", "dam.rms")]:
    df = pd.read_csv(REF / f"verification_{case}.csv")
    rows.append(df.pivot_table(index="n_grid", columns="ppc", values=col).add_prefix(f"{case} ppc="))
pd.concat(rows, axis=1)'''

VERIFY_FIG = '''\
fig, ax = plt.subplots(figsize=(10, 5))
ax.set_prop_cycle(color=plt.cm.tab20.colors)
for label, (case, col, query, ref) in CASES.items():
    df = pd.read_csv(REF / f"verification_{case}.csv").query(query)
    df = df[(df["status"] == "ok") & (df[col] > 0)].sort_values("n_grid")
    if "PIC" in label or "discrete" in label or "APIC" in label or "fixed-end bar: v_com, 4" in label or \
            "fixed-end bar: period, 4" in label or "column: settlement, 4" in label or "pool" in label:
        continue  # a failing control, a round-off floor, the 4 ppc duplicates, a speed at rest: no convergence to show
    size0 = 0.25 if case == "elastic_column" else 1.0  # domain width (m): dx = size0 / n_grid
    ax.loglog(size0 / df["n_grid"], df[col], "o-", label=label)
h = np.array([1 / 16, 1 / 256])
ax.loglog(h, 0.02 * (h / h[0]), "k--", lw=0.8, label="order 1")
ax.loglog(h, 0.002 * (h / h[0]) ** 2, "k:", lw=0.8, label="order 2")
ax.set_xlabel("dx (m)")
ax.set_ylabel("relative error")
ax.set_title("Verification cases: error against resolution")
ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
if EXPORT:
    fig.savefig(FIG / "verification_convergence.png", dpi=120, bbox_inches="tight")'''

# ---------------------------------------------------------------------- speed against error notebook
SPEED_LOAD = '''\
df = pd.read_csv(REF / "speed_vs_error.csv")
df = df[df["status"] == "ok"].copy()
df["setting"] = (df["kernel"] + "/" + df["transfer"] + " n" + df["n_grid"].astype(str) + " cfl"
                 + df["cfl"].astype(str))
df.loc[df["profile"] == "mpm128", "setting"] = "mpm128 (n128, dt 1e-4, quadratic/apic)"
# cost: step_time, the seconds spent stepping (no start-up, compilation or output), and particle-substeps
df["particle_substeps"] = df["particles"] * df["substeps"]
df[["case", "profile", "setting", "step_time", "particle_substeps", "wall_time", "error"]].sort_values(
    ["case", "step_time"])'''

SPEED_PARETO = '''\
def pareto(d, cost="step_time"):
    """Points no other point beats in both cost (step_time or particle_substeps) and error."""
    d = d.sort_values([cost, "error"])
    best, keep = np.inf, []
    for i, r in d.iterrows():
        if r["error"] < best:
            keep.append(i)
            best = r["error"]
    return d.loc[keep]


TARGETS = {"fixed_end_bar": [0.15, 0.1, 0.06, 0.05, 0.045, 0.04], "dam_break": [1.0, 0.6, 0.53, 0.51, 0.5, 0.45]}


def cheapest(d, target):
    ok = d[d["error"] <= target]
    return ok.loc[ok["step_time"].idxmin()] if len(ok) else None


rows = []
for case, d in df.groupby("case"):  # the sweep and the mpm128 reference row
    for t in TARGETS[case]:
        r = cheapest(d, t)
        rows.append({"case": case, "error target": t, "cheapest setting": None if r is None else r["setting"],
                     "step time (s)": np.nan if r is None else r["step_time"],
                     "particle-substeps": np.nan if r is None else r["particle_substeps"],
                     "error": np.nan if r is None else r["error"]})
cheap = pd.DataFrame(rows)
cheap'''

SPEED_FIG = '''\
ERROR_LABEL = {"fixed_end_bar": "RMS (v_com - exact) / v0", "dam_break": "RMS |Z - Z_exp| (Martin & Moyce)"}
COST_LABEL = {"step_time": "step_time per run (s; 1 thread, shared 2-core CPU)",
              "particle_substeps": "particle-substeps per run"}
fig, axes = plt.subplots(2, 2, figsize=(14, 10.5), gridspec_kw={"wspace": 0.25, "hspace": 0.3})
markers = {("quadratic", "apic"): "o", ("cubic", "apic"): "s", ("quadratic", "pic"): "^", ("cubic", "pic"): "D"}
for row, cost in zip(axes, ("step_time", "particle_substeps"), strict=True):
    for ax, (case, d) in zip(row, df.groupby("case"), strict=True):
        sweep_pts = d[d["profile"] != "mpm128"]
        for (k, tr), g in sweep_pts.groupby(["kernel", "transfer"]):
            sc = ax.scatter(g[cost], g["error"], marker=markers[(k, tr)], c=np.log2(g["n_grid"]), cmap="viridis",
                            vmin=5, vmax=7, s=30 + 40 * (g["cfl"] > 0.45), edgecolor="k", lw=0.4, label=f"{k} / {tr}")
        front = pareto(d, cost)
        ax.plot(front[cost], front["error"], "r-", lw=1.2, label="Pareto front")
        ref = d[d["profile"] == "mpm128"]
        ax.scatter(ref[cost], ref["error"], marker="*", s=220, c="orange", edgecolor="k", zorder=5,
                   label="mpm128 setting (n128, dt 1e-4)")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel(COST_LABEL[cost])
        ax.set_ylabel(ERROR_LABEL[case])
        ax.set_title({"fixed_end_bar": "fixed-end bar", "dam_break": "dam break"}[case])
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7, loc="upper right", framealpha=0.6)
cb = fig.colorbar(sc, ax=axes, shrink=0.6, ticks=[5, 6, 7])
cb.ax.set_yticklabels(["32", "64", "128"])
cb.set_label("n_grid (large markers: cfl 0.6, small: 0.3)")
fig.suptitle("Speed against error (configs/speed_vs_error.yaml): cost as stepping time (top) and "
             "particle-substeps (bottom)")
if EXPORT:
    fig.savefig(FIG / "speed_vs_error.png", dpi=110, bbox_inches="tight")'''

SPEED_FRONT = '''\
pd.concat([pareto(d) for _, d in df.groupby("case")])[
    ["case", "setting", "step_time", "particle_substeps", "error"]]'''


def markdown(df, fmt: str = ".3g") -> str:
    """A pandas DataFrame as a GitHub markdown table (no tabulate needed)."""
    def cell(v):
        return format(v, fmt) if isinstance(v, float) else str(v)
    lines = ["| " + " | ".join(map(str, df.columns)) + " |", "|" + "---|" * len(df.columns)]
    lines += ["| " + " | ".join(cell(v) for v in row) + " |" for row in df.itertuples(index=False)]
    return "\n".join(lines)


def verification_nb():
    return new_notebook(cells=[
        new_markdown_cell("# Verification suite\n\nErrors of each verification case (configs/verification/) "
                          "against its known answer, over resolution, with the observed order of convergence "
                          "(least-squares slope of log error on log dx). Data: results/reference/full/."),
        new_code_cell(SETUP), new_code_cell(VERIFY_TABLE), new_code_cell(VERIFY_PPC), new_code_cell(VERIFY_FIG)])


def speed_nb():
    return new_notebook(cells=[
        new_markdown_cell("# Speed against error\n\nconfigs/speed_vs_error.yaml: the fixed-end bar and the dam "
                          "break over n_grid x kernel x transfer x CFL; the orange star is Taichi's mpm128 "
                          "setting (profile `mpm128`). Cost is `step_time`, the seconds a run spends stepping "
                          "(start-up, kernel compilation and output excluded), and particle-substeps. Pareto "
                          "front of error against stepping seconds (log-log) and the cheapest setting for each "
                          "error target."),
        new_code_cell(SETUP), new_code_cell(SPEED_LOAD), new_code_cell(SPEED_PARETO), new_code_cell(SPEED_FRONT),
        new_code_cell(SPEED_FIG)])


SPEED_DROP = ("gravity", "walls", "time", "objects")  # zipped alias columns (JSON) of speed_vs_error.yaml


def collect_speed(full_dir: str, mpm128_dir: str) -> Path:
    """results/reference/full/speed_vs_error.csv from the full and mpm128 sweeps, with a `profile` column
    and each point's particle count (from its run.nc) for the particle-substeps."""
    import h5netcdf
    import pandas as pd

    from experiments.summary import table

    parts = []
    for profile, d in (("full", full_dir), ("mpm128", mpm128_dir)):
        t = table(d).drop(columns=list(SPEED_DROP))
        t.insert(0, "profile", profile)
        counts = []
        for key in t["point"]:
            run = Path(d) / "points" / key / "run.nc"
            with h5netcdf.File(run, "r") as f:
                counts.append(int(f.dimensions["particle"].size))
        t.insert(t.columns.get_loc("substeps") + 1, "particles", counts)
        parts.append(t)
    out = ROOT / "results" / "reference" / "full" / "speed_vs_error.csv"
    pd.concat(parts).to_csv(out, index=False)
    return out


def main(argv: list[str]) -> int:
    if argv[:1] == ["--collect-speed"]:
        print(collect_speed(argv[1], argv[2]))
        return 0
    for name, nb in (("verification.ipynb", verification_nb()), ("speed_vs_error.ipynb", speed_nb())):
        nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3", "language": "python"}
        nbformat.write(nb, ROOT / "analysis" / name)
    if "--figures" in argv:
        import os

        import matplotlib

        os.environ["MPM_EXPORT_FIGURES"] = "1"
        matplotlib.use("Agg")
        import pandas as pd

        pd.set_option("display.width", 250)
        pd.set_option("display.max_columns", 20)
        pd.set_option("display.max_colwidth", 60)
        ns: dict = {}
        for code in (SETUP, VERIFY_TABLE, VERIFY_FIG):
            exec(code, ns)  # noqa: S102 - our own notebook cells
        print(markdown(ns["table"], ".2f"))
        exec(VERIFY_PPC, ns)  # noqa: S102
        if (ns["REF"] / "speed_vs_error.csv").is_file():
            for code in (SPEED_LOAD, SPEED_PARETO, SPEED_FIG):
                exec(code, ns)  # noqa: S102
            print(markdown(ns["cheap"]))
            exec(SPEED_FRONT, ns)  # noqa: S102
            front = pd.concat([ns["pareto"](d) for _, d in ns["df"].groupby("case")])
            print(markdown(front[["case", "setting", "step_time", "particle_substeps", "error"]]))
            ref = ns["df"][ns["df"]["profile"] == "mpm128"]
            print(markdown(ref[["case", "setting", "step_time", "particle_substeps", "substeps", "error"]]))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
