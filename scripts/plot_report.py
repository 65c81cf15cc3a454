"""Error against wall time from the CSV of `rodpack campaign report` (the command runs this script itself).

Usage: python3 plot_report.py REPORT.csv OUT.png

One panel per error that some job has (modulus, crossover strain, stress curve, ...), log-log, one point per
member of a group (the reference, whose error is zero by definition, is left out), coloured by the setting
that differs from the reference; the Pareto front of each group is drawn as a line through its points."""
import csv
import math
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

SETTINGS = ["time_step_over_default", "time_step_over_limit", "time_step", "strain_rate", "fire_tolerance", "precision", "backend", "skin"]
LABELS = {"time_step_over_default": "dt/default", "time_step_over_limit": "dt/limit", "fire_tolerance": "FIRE tol"}


def number(s):
    try:
        return float(s)
    except ValueError:
        return math.nan


def main(src, out):
    rows = list(csv.DictReader(open(src, newline="")))
    errors = [k[len("error_"):] for k in (rows[0].keys() if rows else []) if k.startswith("error_")]
    errors = [e for e in errors if any(number(r["error_" + e]) > 0 for r in rows if r["is_reference"] != "true")]
    if not errors:
        raise SystemExit("nothing to plot: no group has a member besides its reference")
    ref = {r["id"]: r for r in rows if r["is_reference"] == "true"}
    fig, axes = plt.subplots(1, len(errors), figsize=(4.6 * len(errors), 4.2), squeeze=False)
    for ax, e in zip(axes[0], errors):
        groups = sorted({r["group"] for r in rows})
        for g in groups:
            pts = []
            for r in rows:
                x, y = number(r["total_wall_seconds"]), number(r["error_" + e])
                if r["group"] != g or r["is_reference"] == "true" or not (x > 0 and y > 0):
                    continue
                base = ref[r["reference"]]
                diff = [k for k in SETTINGS if r.get("setting_" + k, "") != base.get("setting_" + k, "")]
                label = ", ".join(f"{LABELS.get(k, k)} {r['setting_' + k]}" for k in diff) or "same settings"
                pts.append((x, y, label, r["pareto_" + e] == "true", diff[0] if diff else ""))
            kinds = sorted({p[4] for p in pts})
            for kind, marker in zip(kinds, "osD^v<>"):
                sel = [p for p in pts if p[4] == kind]
                ax.scatter([p[0] for p in sel], [p[1] for p in sel], marker=marker, s=30, alpha=0.8,
                           label=f"g{g}: {LABELS.get(kind, kind)} varies" if kind else f"g{g}")
            front = sorted((p for p in pts if p[3]), key=lambda p: p[0])
            if front:
                ax.plot([p[0] for p in front], [p[1] for p in front], "k-", lw=1, zorder=0)
                ax.scatter([p[0] for p in front], [p[1] for p in front], s=90, facecolors="none", edgecolors="k",
                           label=f"g{g}: Pareto front")
            if len(pts) <= 16:
                for p in pts:
                    ax.annotate(p[2], (p[0], p[1]), fontsize=6, xytext=(3, 2), textcoords="offset points")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("wall seconds (job + its packing)")
        ax.set_ylabel(f"relative error of {e.replace('_', ' ')}")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=6)
    fig.suptitle("error against the most accurate member of each group, against cost")
    fig.tight_layout()
    fig.savefig(out, dpi=120)


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
