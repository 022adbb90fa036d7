"""Dam-break front under refinement: Z(T) of each run of a dam-break sweep against the experiment
(Martin & Moyce 1952, a = 2.25 in), Koshizuka & Oka's MPS solution of the same column (n^2 = 2) and
Ritter's dry-bed bound Z = 1 + 2 T.

    python analysis/dam_break_front.py results/verification-dam_break_refinement-full [--figure FILE.png]

Prints a markdown table: Z at a few T (with the percentage against the experiment) and the mean front
speed dZ/dT over 2 <= T <= 4 (Ritter: 2) for every point of the sweep.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np

from experiments.api import list_points
from experiments.metrics.verification import MARTIN_MOYCE
from experiments.storage import RUN_FILE, open_run_file

# Koshizuka & Oka 1996 (Nucl. Sci. Eng. 123:421, MPS, inviscid incompressible), front Z against T, as
# digitised in the public pysph project (pysph/examples/db_exp_data.py).
KOSHIZUKA_OKA = np.array([[0.0, 1.000], [0.381, 1.111], [0.769, 1.252], [1.153, 1.505], [1.537, 1.892],
                          [1.935, 2.241], [2.323, 2.615], [2.719, 3.003], [3.096, 3.624]])
TIMES = (1.2, 2.0, 3.0, 4.0)


def front(run) -> tuple[np.ndarray, np.ndarray]:
    """T = t sqrt(2 g / a) and Z = (furthest particle + half a spacing) / a of the run's water column."""
    import json

    scene = json.loads(run.attrs["scene"])
    o = scene["objects"]["water"]
    a = float(o["shape"]["size"][0])
    g = abs(float(scene["gravity"][1]))
    i = list(run["object_name"].values).index("water")
    n = int(np.sum(run["object"].values == i))
    half = 0.5 * math.sqrt(a * 2 * a / n)
    x = run["bbox_max"].isel(object=i, axis=0).values.astype(float) + half
    return run["time"].values.astype(float) * math.sqrt(2 * g / a), x / a


def speed(T: np.ndarray, Z: np.ndarray, lo: float, hi: float) -> float:
    """Least-squares dZ/dT over lo <= T <= hi."""
    sel = (T >= lo) & (T <= hi)
    return float(np.polyfit(T[sel], Z[sel], 1)[0]) if sel.sum() >= 2 else float("nan")


def best_lag(T: np.ndarray, Z: np.ndarray, data: np.ndarray) -> tuple[float, float]:
    """The delay dT of the experiment (a slow gate release) that best aligns the run with it, and the RMS
    in Z left after it, over the data points inside the run's time range and short of the far wall."""
    use = data[(data[:, 0] <= T[-1]) & (data[:, 1] <= Z.max() - 0.5)]
    lags = np.linspace(0.0, 1.0, 201)
    rms = [np.sqrt(np.mean((np.interp(use[:, 0] - d, T, Z) - use[:, 1]) ** 2)) for d in lags]
    i = int(np.argmin(rms))
    return float(lags[i]), float(rms[i])


def table(sweep_dir: str) -> tuple[list[str], list[tuple]]:
    mm = MARTIN_MOYCE["mm2"]
    rows, curves = [], []
    head = ("| point | " + " | ".join(f"Z(T={T})" for T in TIMES)
            + " | dZ/dT, T 2-4 | dZ/dT, T 4-5.5 | lag dT | RMS after the lag |")
    rows.append(head)
    rows.append("|" + "---|" * (len(TIMES) + 5))
    for label, ref in (("Martin & Moyce (experiment)", mm), ("Koshizuka & Oka (MPS, inviscid)", KOSHIZUKA_OKA)):
        zs = [f"{np.interp(T, ref[:, 0], ref[:, 1]):.2f}" if T <= ref[-1, 0] else "-" for T in TIMES]
        rows.append(f"| {label} | " + " | ".join(zs) + f" | {speed(ref[:, 0], ref[:, 1], 2, 4):.2f} | "
                    f"{speed(ref[:, 0], ref[:, 1], 4, 5.7):.2f} | - | - |")
    rows.append("| Ritter, Z = 1 + 2 T | " + " | ".join(f"{1 + 2 * T:.2f}" for T in TIMES) + " | 2 | 2 | - | - |")
    df = list_points(sweep_dir)
    aliases = list(df.columns[:list(df.columns).index("status")])
    for _, p in df.iterrows():
        if p["status"] != "ok":
            continue
        axes = {k: p[k] for k in aliases}
        with open_run_file(Path(p["path"]) / RUN_FILE) as run:
            T, Z = front(run)
        label = ", ".join(f"{k} {v}" for k, v in axes.items())
        zs = []
        for t in TIMES:
            z = np.interp(t, T, Z)
            zs.append(f"{z:.2f} ({100 * (z / np.interp(t, mm[:, 0], mm[:, 1]) - 1):+.0f} %)")
        lag, rms = best_lag(T, Z, mm)
        rows.append(f"| {label} | " + " | ".join(zs) + f" | {speed(T, Z, 2, 4):.2f} | {speed(T, Z, 4, 5.5):.2f} | "
                    f"{lag:.2f} | {rms:.3f} |")
        curves.append((label, T, Z))
    return rows, curves


def figure(curves, path: str) -> None:
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4.5))
    mm = MARTIN_MOYCE["mm2"]
    ax.plot(mm[:, 0], mm[:, 1], "ko", label="Martin & Moyce 1952 (a = 2.25 in)")
    ax.plot(KOSHIZUKA_OKA[:, 0], KOSHIZUKA_OKA[:, 1], "s", color="gray", label="Koshizuka & Oka 1996 (MPS)")
    T = np.linspace(0, 6, 50)
    ax.plot(T, 1 + 2 * T, "k--", label="Ritter, Z = 1 + 2T")
    for label, t, z in curves:
        ax.plot(t, z, label=label, lw=1.2)
    ax.set(xlabel="T = t sqrt(2g/a)", ylabel="Z = x_front / a", xlim=(0, 6), ylim=(1, 10))
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=120)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("sweep_dir")
    ap.add_argument("--figure", default=None)
    args = ap.parse_args()
    rows, curves = table(args.sweep_dir)
    print("\n".join(rows))
    if args.figure:
        figure(curves, args.figure)


if __name__ == "__main__":
    main()
