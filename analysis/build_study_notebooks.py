"""Write analysis/youngs_modulus.ipynb and analysis/particle_count.ipynb (without outputs).

    python analysis/build_study_notebooks.py

The notebooks read the directories `sweep run` writes by default (results/youngs_modulus, ...); set
MPM_YOUNGS_MODULUS_DIR, MPM_SNOW_DIR, MPM_PARTICLE_COUNT_DIR, MPM_REFINEMENT_DIR to read others (e.g. the
quick results), and MPM_EXPORT_FIGURES=1 to save the figures into docs/figures/.
"""

from __future__ import annotations

from pathlib import Path

import nbformat as nbf

HERE = Path(__file__).resolve().parent

SETUP = """\
import sys
from pathlib import Path
here = Path.cwd() if (Path.cwd() / "studyplots.py").exists() else Path.cwd() / "analysis"
sys.path.insert(0, str(here))
import numpy as np
import pandas as pd
import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt
from IPython.display import display
from experiments import open_run, open_sweep
from experiments.api import list_points
import studyplots as sp
"""


def md(text: str):
    return nbf.v4.new_markdown_cell(text)


def code(text: str, tags: list[str] | None = None):
    cell = nbf.v4.new_code_cell(text)
    if tags:
        cell.metadata["tags"] = tags
    return cell


def needs(flag: str, text: str, tags: list[str] | None = None):
    """A code cell that runs only when the sweep behind `flag` exists (sp.sweep_ready printed how to make it)."""
    body = "\n".join(("    " + line) if line.strip() else line for line in text.splitlines())
    return code(f"if {flag}:  # else: the command that makes the sweep is printed above\n{body}", tags)


def youngs_modulus() -> nbf.NotebookNode:
    cells = [
        md("""# Study 1: Young's modulus against bounce

The lab report dropped an elastic block on the floor for several Young's moduli E and saw that a soft
block is squashed flat and never recovers while a stiffer one deforms less and rebounds earlier; a snow
block never bounced, broke into pieces at larger E and *exploded* at still larger E.

Physics: a block of height L hit at speed v stays in contact for about the time a wave needs to cross it
twice, t_c ~ 2 L / c with c = sqrt(E' / rho) (E' = E / (1 - nu^2) in plane strain), so **t_c ~ E^-1/2**
once the block is stiff enough not to flatten (v / c and rho g L / E small). The snow explosion is a CFL
violation of a fixed time step: c grows with sqrt(E) and with the snow hardening h = exp(xi (1 - Jp)).

Data: `sweep run configs/youngs_modulus.yaml` and `sweep run configs/youngs_modulus_snow.yaml`."""),
        code(SETUP),
        code("""# Parameters (papermill style): where the stored sweeps are
RESULTS = sp.results_dir("MPM_YOUNGS_MODULUS_DIR", "results/youngs_modulus")
SNOW = sp.results_dir("MPM_SNOW_DIR", "results/youngs_modulus_snow")
print(RESULTS, SNOW)""", tags=["parameters"]),
        code("""HAVE_E = sp.sweep_ready(RESULTS, "configs/youngs_modulus.yaml")
HAVE_SNOW = sp.sweep_ready(SNOW, "configs/youngs_modulus_snow.yaml")"""),
        needs("HAVE_E", """ds = open_sweep(RESULTS)
table = list_points(RESULTS)
cols = ["E", "status", "wall_time", "substeps", "contact_start", "contact_duration", "bounce_height",
        "restitution", "max_compression", "recovered"]
display(table[[c for c in cols if c in table]].round(4))"""),
        md("## The report's snapshots: initial, moment of contact, after the rebound"),
        needs("HAVE_E", """ok = ds.status.values == "ok"
E_ok = ds.E.values[ok]
picks = [E_ok[0], E_ok[len(E_ok) // 2], E_ok[-1]]
fig, axes = sp.figure(len(picks), 3)
for row, E in enumerate(picks):
    run = open_run(RESULTS, E=float(E))
    m = ds.sel(E=E)
    t_contact = float(m.contact_start)
    t = run["time"].values
    y = run["com"].values[:, 0, 1]
    after = t > t_contact
    k_peak = int(np.argmax(np.where(after & (np.arange(len(t)) > np.argmin(np.where(after, y, np.inf))), y, -np.inf)))
    for col, (label, when) in enumerate([("initial", 0.0), ("contact", t_contact), ("after rebound", t[k_peak])]):
        sp.draw_particles(axes[row, col], run, sp.nearest_snapshot(run, when), f"E = {E:.3g} Pa, {label}")
sp.export(fig, "youngs_modulus_snapshots")"""),
        md("## Contact duration against E, with the fitted log-log slope beside the -1/2 law"),
        needs("HAVE_E", """rho, nu, L = 1000.0, 0.3, 0.2
E = ds.E.values
tc = ds.contact_duration.values
stiff = ok & (ds.max_compression.values > 0.9)   # not flattened: the regime where t_c ~ E^-1/2 applies
slope, icpt = sp.loglog_slope(E[stiff], tc[stiff])
theory = 2 * L / np.sqrt(E / (rho * (1 - nu**2)))
fig, axes = sp.figure(1, 2)
ax = axes[0, 0]
ax.loglog(E[ok], tc[ok], "o", label="simulated")
ax.loglog(E[stiff], 10**icpt * E[stiff]**slope, "-", label=f"fit, slope {slope:.2f}")
ax.loglog(E, theory, "--", color="gray", label="2 L / sqrt(E'/rho), slope -1/2")
for e in E[~ok]:
    ax.axvline(e, color="red", alpha=0.3)
ax.set_xlabel("E (Pa)"); ax.set_ylabel("contact duration (s)"); ax.legend(fontsize=8)
ax.set_title("red lines: block collapsed (J < 0.05)", fontsize=8)
ax = axes[0, 1]
ax.semilogx(E[ok], ds.bounce_height.values[ok], "o-", label="bounce height / drop height")
ax.semilogx(E[ok], ds.restitution.values[ok], "s-", label="restitution")
ax.semilogx(E[ok], ds.max_compression.values[ok], "^-", label="least height / rest height")
ax.set_xlabel("E (Pa)"); ax.legend(fontsize=8); ax.set_ylim(0, 1.1)
sp.export(fig, "youngs_modulus_contact")
print(f"fitted slope of contact duration against E (stiff points): {slope:.3f} (theory -0.5)")"""),
        md("""## Snow: the same drop

Each E runs twice: with the adaptive time step (`dt` = NaN in the table) and with the fixed 1e-4 s of
Taichi's examples. Fixed-step runs that break the CFL condition end as `diverged` with the failed check."""),
        needs("HAVE_SNOW", """snow = list_points(SNOW)
cols = ["E", "dt", "status", "diverged_check", "wall_time", "substeps", "max_speed", "bounced", "exploded",
        "fragments.count", "fragments.spread", "max_compression", "max_cfl"]
display(snow[[c for c in cols if c in snow]].round(4))"""),
        needs("HAVE_SNOW", """adaptive = snow[snow["dt"].isna()]
fixed = snow[snow["dt"].notna()]
fig, axes = sp.figure(1, 2)
ax = axes[0, 0]
ax.semilogx(adaptive["E"], adaptive["fragments.count"], "o-", label="adaptive dt: fragments")
bad = fixed["status"].str.startswith("diverged")
dt_fixed = float(fixed["dt"].iloc[0])
ax.semilogx(fixed["E"][~bad], fixed["fragments.count"][~bad], "s-", label=f"fixed dt {dt_fixed:.0e} s: fragments")
for e in fixed["E"][bad]:
    ax.axvline(e, color="red", alpha=0.4)
ax.set_xlabel("E (Pa)"); ax.set_ylabel("pieces at the end"); ax.legend(fontsize=8)
ax.set_title("red lines: fixed-dt run exploded (diverged)", fontsize=8)
ax = axes[0, 1]
ax.loglog(adaptive["E"], adaptive["max_cfl"], "o-", label="adaptive dt")
ax.loglog(fixed["E"], fixed["max_cfl"], "s-", label="fixed dt (up to divergence)")
ax.axhline(1.0, color="gray", ls="--")
ax.set_xlabel("E (Pa)"); ax.set_ylabel("max CFL number"); ax.legend(fontsize=8)
sp.export(fig, "snow_fragments")"""),
        needs("HAVE_SNOW", """Es = sorted(adaptive["E"][adaptive["status"] == "ok"])
picks = [Es[0], Es[len(Es) // 2], Es[-1]]
fig, axes = sp.figure(1, len(picks))
for i, E in enumerate(picks):
    run = open_run(SNOW, E=float(E), dt=None)
    sp.draw_particles(axes[0, i], run, -1, f"snow, E = {E:.3g} Pa, end")
sp.export(fig, "snow_snapshots")"""),
        md("## Conclusion"),
        code("""lines = []
if HAVE_E:
    lines.append(f"Contact duration against E (stiff, unflattened points): slope {slope:.2f}, law -0.50.")
    soft = ds.E.values[ok & (ds.max_compression.values < 0.5)]
    if (~ok).any():
        lines.append(f"E <= {ds.E.values[~ok].max():.3g} Pa: the block collapses on impact (J < 0.05): squashed flat.")
    if len(soft):
        lines.append(f"E = {soft.min():.3g}..{soft.max():.3g} Pa: squashed below half its height on impact.")
if HAVE_SNOW:
    div = fixed[bad]
    if len(div):
        lines.append(f"Snow with the fixed {dt_fixed:.0e} s step diverges at E >= {div['E'].min():.3g} Pa "
                     f"(check: {', '.join(sorted(set(div['diverged_check'].dropna())))}); "
                     f"with the adaptive step every snow run completes: "
                     f"{(adaptive['status'] == 'ok').all()}.")
    done = fixed[~bad]
    if len(done):
        top = done.sort_values("E").iloc[-1]
        same = adaptive[adaptive["E"] == top["E"]].iloc[0]
        lines.append(f"At E = {top['E']:.3g} Pa the fixed step (max CFL {top['max_cfl']:.2f}) leaves "
                     f"{top['fragments.count']:.0f} pieces, the adaptive step {same['fragments.count']:.0f}.")
    bnc = adaptive[adaptive["bounced"] == 1]["E"]
    lines.append("Snow never bounces in this range." if bnc.empty else
                 f"Snow bounces (elastically, before it yields) only from E = {bnc.min():.3g} Pa up.")
print("\\n".join(lines) or "No sweep to conclude from yet: run the commands printed above.")"""),
        md("""**Where the report holds.** Soft blocks are squashed: below about 8e3 Pa the impact is faster than
the block's own wave speed and the fixed-corotated block collapses (the engine stops it and names it);
stiffer blocks deform less and leave the floor sooner: the contact time falls with E close to the
E^-1/2 law and the rebound grows with E. Soft snow does not bounce: its plastic flow dissipates the
impact (the table says from which E stiff snow starts to rebound elastically before it yields).

**Where it was an artifact.** The snow *explosion* at large E is not physics: it appears only with the
fixed time step, once c dt / dx passes 1 (c grows with sqrt(E) and with hardening). With the time step
that follows the sound speed, the same E completes with bounded energy. The break-up into many pieces
before it tracks the same CFL number: with the fixed step the piece count climbs once the CFL number
passes about 1, while with the adaptive step the block stays in one or a few pieces. At the highest E the measured
contact time also flattens towards a floor of a few dx / v: the grid resolves the contact layer only to
about one cell, so the stiffest points need a finer grid to follow the law."""),
    ]
    return _notebook(cells)


def particle_count() -> nbf.NotebookNode:
    cells = [
        md("""# Study 2: particle count against penetration

The lab report shot an elastic ball into targets of the same volume made of 5e2 .. 5e5 particles and saw
shallower penetration with more particles (at 5e5 the elastic target acted almost rigid), with similar
trends for snow and fluid targets.

Physics: Taichi's examples tie the particle volume to the grid, p_vol = (dx/2)^d (`mass_model: legacy`),
so N particles in a target of volume V simulate a target denser *and* stiffer by k = N p_vol / V. The
trend is then an artifact: a target k times denser stops the ball roughly k times sooner (**1/k**). With
`mass_model: consistent` (p_vol = V / N) the answer should converge as N grows; far under one particle per
cell the target falls apart (numerical fracture).

Data: `sweep run configs/particle_count.yaml` and `sweep run configs/particle_count_refinement.yaml`."""),
        code(SETUP),
        code("""# Parameters (papermill style): where the stored sweeps are
RESULTS = sp.results_dir("MPM_PARTICLE_COUNT_DIR", "results/particle_count")
REFINE = sp.results_dir("MPM_REFINEMENT_DIR", "results/particle_count_refinement")
print(RESULTS, REFINE)""", tags=["parameters"]),
        code("""HAVE_N = sp.sweep_ready(RESULTS, "configs/particle_count.yaml")
HAVE_REFINE = sp.sweep_ready(REFINE, "configs/particle_count_refinement.yaml")"""),
        needs("HAVE_N", """table = list_points(RESULTS)
cols = ["N", "material", "mass_model", "status", "wall_time", "penetration_depth", "penetration_time",
        "ball_rebound_speed", "ball_energy_absorbed", "target_intact", "mass_factor"]
display(table[[c for c in cols if c in table]].round(4))"""),
        md("## The report's snapshots: penetration at its deepest and after the rebound (elastic target)"),
        needs("HAVE_N", """Ns = sorted(table["N"].unique())
fig, axes = sp.figure(2, len(Ns), figsize=(3.2 * len(Ns), 4.6))
for j, N in enumerate(Ns):
    for i, model in enumerate(["legacy", "consistent"]):
        run = open_run(RESULTS, N=N, material="elastic", mass_model=model)
        ball = list(run["object_name"].values).index("ball")
        t_deep = float(run["time"].values[np.nanargmax(-run["bbox_min"].values[:, ball, 1])])
        sp.draw_particles(axes[i, j], run, sp.nearest_snapshot(run, t_deep), f"{model}, N={N:.0e}", size=0.6)
sp.export(fig, "particle_count_snapshots")
fig, axes = sp.figure(1, len(Ns), figsize=(3.2 * len(Ns), 2.4))
for j, N in enumerate(Ns):
    run = open_run(RESULTS, N=N, material="elastic", mass_model="legacy")
    sp.draw_particles(axes[0, j], run, -1, f"legacy, N={N:.0e}, end", size=0.6)"""),
        md("## Penetration against N per material, both mass models, with the 1/k expectation for legacy mass"),
        needs("HAVE_N", """mats = list(dict.fromkeys(table["material"]))
fig, axes = sp.figure(1, len(mats))
for j, mat in enumerate(mats):
    ax = axes[0, j]
    for model, marker in [("consistent", "o-"), ("legacy", "s-")]:
        sub = table[(table.material == mat) & (table.mass_model == model)].sort_values("N")
        ax.loglog(sub.N, sub.penetration_depth.clip(lower=1e-4), marker, label=model)
    leg = table[(table.material == mat) & (table.mass_model == "legacy")].sort_values("N")
    con = table[(table.material == mat) & (table.mass_model == "consistent")].sort_values("N")
    ref = int(np.nanargmin(np.abs(np.log(leg.mass_factor.values))))  # the N where legacy mass is closest to true
    expect = con.penetration_depth.values[ref] * leg.mass_factor.values[ref] / leg.mass_factor.values
    ax.loglog(leg.N, expect, "--", color="gray", label="1/k from the k~1 point")
    ax.set_title(mat); ax.set_xlabel("target particles N"); ax.set_ylabel("max penetration (m)")
    ax.legend(fontsize=7)
sp.export(fig, "penetration_vs_N")"""),
        needs("HAVE_N", """fig, axes = sp.figure(1, 2)
for mat in mats:
    for model, ls in [("consistent", "-"), ("legacy", "--")]:
        sub = table[(table.material == mat) & (table.mass_model == model)].sort_values("N")
        axes[0, 0].semilogx(sub.N, sub.ball_energy_absorbed, ls, marker="o", label=f"{mat}, {model}")
        axes[0, 1].semilogx(sub.N, sub.ball_rebound_speed, ls, marker="o", label=f"{mat}, {model}")
axes[0, 0].set_ylabel("fraction of ball energy absorbed"); axes[0, 1].set_ylabel("ball rebound speed (m/s)")
for ax in axes[0]:
    ax.set_xlabel("target particles N")
axes[0, 1].legend(fontsize=6)"""),
        md("## Refinement series: grid and particle count refined together (4 particles per cell)"),
        needs("HAVE_REFINE", """ref = list_points(REFINE).sort_values("n_grid")
display(ref[["n_grid", "status", "wall_time", "penetration_depth", "ball_rebound_speed", "target_intact"]])
dx = 1.0 / ref.n_grid.values
d = ref.penetration_depth.values
fig, axes = sp.figure()
axes[0, 0].plot(dx, d, "o-")
axes[0, 0].set_xlabel("dx (m)"); axes[0, 0].set_ylabel("max penetration (m)"); axes[0, 0].set_xscale("log")
if len(d) >= 3:
    order = np.log(abs(d[0] - d[1]) / max(abs(d[1] - d[2]), 1e-12)) / np.log(dx[0] / dx[1])
    print(f"observed order of convergence of the penetration depth: {order:.2f}")
sp.export(fig, "penetration_refinement")"""),
        md("## Conclusion"),
        needs("HAVE_N", """lines = []
for mat in mats:
    leg = table[(table.material == mat) & (table.mass_model == "legacy")].sort_values("N")
    con = table[(table.material == mat) & (table.mass_model == "consistent")].sort_values("N")
    lines.append(f"{mat}: legacy depth {leg.penetration_depth.max():.3f} -> {leg.penetration_depth.min():.3f} m "
                 f"as k goes {leg.mass_factor.min():.2g} -> {leg.mass_factor.max():.2g}; "
                 f"consistent depth {con.penetration_depth.values[-2]:.3f} -> {con.penetration_depth.values[-1]:.3f} m "
                 f"over the last two N; intact at the lowest N: {bool(con.target_intact.values[0])}")
print("\\n".join(lines))"""),
        md("""**Where the report holds.** Far below one particle per cell the target is not a continuum: it
breaks up and the ball falls through to the floor (numerical fracture), as the report saw at 5e2.

**Where it was an artifact.** The steady drop of the penetration with N under the legacy mass model
follows k = N p_vol / V: the target's density and stiffness grow with N, and at large N it is tens of
times denser than the material asked for, so it acts almost rigid. With the consistent mass model the
target has the same mass whatever N is, and the penetration settles to one value as N grows."""),
    ]
    return _notebook(cells)


def _notebook(cells) -> nbf.NotebookNode:
    nb = nbf.v4.new_notebook()
    nb.cells = cells
    nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3", "language": "python"}
    nb.metadata["language_info"] = {"name": "python"}
    return nb


def main() -> None:
    nbf.write(youngs_modulus(), HERE / "youngs_modulus.ipynb")
    nbf.write(particle_count(), HERE / "particle_count.ipynb")


if __name__ == "__main__":
    main()
