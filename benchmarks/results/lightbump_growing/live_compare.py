"""The growing bank live (live.sh): per scene and threshold, what grew in the live session (its summary.json) beside
what grew when its capture was replayed offline (the g25-live-<thr> sweeps), the learner's timing, and the offline
AUC ratio of safe with growth against from scratch on that capture (the report's per_log.csv)."""
from __future__ import annotations

import argparse
import json
from pathlib import Path

import pandas as pd
from mlflow.tracking import MlflowClient


def _f(v, fmt=".1f"):
    return "–" if v is None else format(v, fmt)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--root", type=Path, required=True, help="live.sh's paths.root (runs/g25live)")
    ap.add_argument("--out", type=Path, required=True, help="the markdown table to write")
    a = ap.parse_args()
    client = MlflowClient(f"sqlite:///{a.root / 'mlflow.db'}")
    exps = [e.experiment_id for e in client.search_experiments()]
    rows = []
    for summ in sorted((a.root / "live").glob("*.oi.summary.json")):
        s = json.loads(summ.read_text())
        cap = Path(s["capture"]).name
        name, thr = cap[:-3].rsplit("-", 1)
        g = s.get("grow") or {}
        m = (g.get("members") or [None])[0]
        off = client.search_runs(exps, f"tags.sweep = 'g25-live-{thr}' and tags.arm = 'safe' and "
                                       f"tags.real_log = '{cap}' and tags.stage = 'real'", max_results=5)
        om = off[0].data.metrics if off else {}
        per_log = a.root / "reports" / f"g25-live-{thr}" / "per_log.csv"
        ratio = None
        if per_log.exists():
            p = pd.read_csv(per_log)
            hit = p[(p.arm == "safe") & (p.real_log == cap)]
            ratio = float(hit.auc_ratio.iloc[0]) if len(hit) else None
        rows.append({"scene": name, "explained": thr, "exit": s["exit_code"], "steps": s["steps"],
                     "max step ms": s["max_step_ms"], "max backlog": s["max_backlog_frames"],
                     "live: grew": m["hypothesis"] if m else "none",
                     "live: trigger s": m and m["trigger_s"], "live: fit on s": m and m["fit_at_s"],
                     "live: fit wall s": m and m["fit_wall_s"], "live: train wall s": m and m["train_wall_s"],
                     "live: joined s": m and m["joined_s"],
                     "offline: trigger s": om.get("grow/0/trigger_s"), "offline: joined s": om.get("grow/0/joined_s"),
                     "safe AUC ratio (offline)": ratio})
    df = pd.DataFrame(rows)
    cols = list(df.columns)
    lines = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    for r in rows:
        lines.append("| " + " | ".join(
            v if isinstance(v, str) else _f(v, ".3f" if k == "safe AUC ratio (offline)" else ".1f")
            if isinstance(v, float) or v is None else str(v) for k, v in r.items()) + " |")
    a.out.write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
