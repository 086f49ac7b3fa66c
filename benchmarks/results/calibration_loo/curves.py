"""Issue 25, Deliver 2: the converged leave-one-log-out calibration's search, per fold: the best score after each
CMA-ES generation (generation 0: the nominal robot) as a figure, and the fitted robot parameters against the nominal
ones as a table (which parameters move, and by how much of their range).

    python benchmarks/results/calibration_loo/curves.py --store runs/c25/calibrations.json \
        --out benchmarks/results/calibration_loo
"""
from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--store", type=Path, required=True, help="the --out of `python -m transfer.calibrate.study "
                    "calibrations`")
    ap.add_argument("--out", type=Path, required=True)
    a = ap.parse_args(argv)
    store = json.loads(a.store.read_text())
    cache = Path(store["settings"]["cache_dir"])
    folds = {}
    shipped = Path(__file__).resolve().parents[3] / "conf" / "calibrations"  # when the run's cache is gone
    for name, c in store["calibrations"].items():
        f = cache / f"calib-{c['key']}.json"
        folds[name] = json.loads((f if f.is_file() else shipped / f.name).read_text())["result"]
    fig, ax = plt.subplots(figsize=(7, 4))
    for name, r in folds.items():
        g = r["generation_best"]
        short = name.removeprefix("LightBump_").removesuffix(".txt")
        ax.plot(range(len(g)), g, marker="o", ms=3, label=f"held out {short} ({r['generations']} gen., "
                f"{'converged' if r['converged'] else 'budget'})")
    conv = next(iter(folds.values()))["converge"]
    ax.set_xlabel("CMA-ES generation (0: the nominal robot)")
    ax.set_ylabel("best objective so far (prediction, 90-s proxy)")
    ax.set_title(f"LOO calibration per fold: stop when < {100 * conv['tol']:g} % better over {conv['patience']} "
                 "generations", fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(a.out / "convergence.png", dpi=120)
    params = next(iter(folds.values()))["params"]
    robot = [p for p in params if p["path"].startswith("domain.")]
    names = list(folds)
    lines = ["| parameter [range] | nominal | " + " | ".join(n.removeprefix("LightBump_").removesuffix(".txt")
                                                         for n in names) + " |",
             "|---|---|" + "---|" * len(names)]
    for p in robot:
        lo, hi, log = p["low"], p["high"], p.get("log", False)

        def frac(v):  # where v lies in the range (0..1; log scale if the range is)
            return (math.log(v / lo) / math.log(hi / lo)) if log else (v - lo) / (hi - lo)

        nom = folds[names[0]]["nominal"][p["path"]]
        cells = []
        for n in names:
            v = folds[n]["best"][p["path"]]
            cells.append(f"{v:.4g} ({frac(v) - frac(nom):+.2f})")
        lines.append(f"| `{p['path'].removeprefix('domain.')}` [{lo:g}, {hi:g}{', log' if log else ''}] | {nom:g} | "
                     + " | ".join(cells) + " |")
    lines += ["", "(in brackets: the move from nominal as a fraction of the parameter's range)", "",
              "| held out | candidates | generations | simulations | objective: nominal -> calibrated | per "
              "calibration log: nominal -> calibrated |", "|---|---|---|---|---|---|"]
    for n, r in folds.items():
        per = ", ".join(f"{k.removeprefix('LightBump_').removesuffix('.txt')} {r['per_log_initial'][k]:.3f} -> "
                        f"{r['per_log_final'][k]:.3f}" for k in sorted(r["per_log_final"]))
        lines.append(f"| {n.removeprefix('LightBump_').removesuffix('.txt')} | {len(r['history'])} | "
                     f"{r['generations']} | {r['simulations']} | {r['initial']:.4f} -> {r['final']:.4f} | {per} |")
    (a.out / "folds.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
