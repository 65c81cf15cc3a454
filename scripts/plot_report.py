"""Error against wall time from the CSV of `rodpack campaign report` (the command runs this script itself).

Usage: python3 plot_report.py REPORT.csv OUT.png

One panel per error that some job has (modulus, crossover strain, stress curve, ...), log-log, one point per
member of a group (the reference, whose error is zero by definition, is left out), coloured by the first
numerical setting that varies in the group and marked by the second; the Pareto front of each group is drawn
as a line through its points."""
import csv
import math
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import matplotlib.ticker  # noqa: E402

# the numerical settings a job carries (NUMERICAL_SETTINGS in crates/campaign/src/report.rs), in plotting order
SETTINGS = ["strain_rate", "time_step_over_default", "time_step_over_limit", "time_step", "fire_tolerance", "precision"]
LABELS = {"time_step_over_default": "dt/default", "time_step_over_limit": "dt/limit", "fire_tolerance": "FIRE tol", "strain_rate": "rate"}
MARKERS = "osD^v<>pP*X"


def number(s):
    try:
        return float(s)
    except ValueError:
        return math.nan


def sort_key(v):
    x = number(v)
    return (0, x, "") if x == x else (1, 0.0, v)


def main(src, out):
    rows = list(csv.DictReader(open(src, newline="")))
    errors = [k[len("error_"):] for k in (rows[0].keys() if rows else []) if k.startswith("error_")]
    errors = [e for e in errors if any(number(r["error_" + e]) > 0 for r in rows if r["is_reference"] != "true")]
    if not errors:
        raise SystemExit("nothing to plot: no group has a member besides its reference")
    fig, axes = plt.subplots(1, len(errors), figsize=(4.8 * len(errors), 4.4), squeeze=False)
    cmap = plt.get_cmap("viridis")
    for ax, e in zip(axes[0], errors):
        for g in sorted({r["group"] for r in rows}, key=int):
            members = [r for r in rows if r["group"] == g]
            pts = [r for r in members if r["is_reference"] != "true"
                   and number(r["total_wall_seconds"]) > 0 and number(r["error_" + e]) > 0]
            if not pts:
                continue
            # colour by the first setting that varies in the group, marker by the second
            varying = [k for k in SETTINGS if len({r.get("setting_" + k, "") for r in members}) > 1]
            colour_key = varying[0] if varying else None
            marker_key = varying[1] if len(varying) > 1 else None
            values = lambda k: sorted({r.get("setting_" + k, "") for r in members}, key=sort_key) if k else [""]
            cvals, mvals = values(colour_key), values(marker_key)
            for r in pts:
                c = cvals.index(r.get("setting_" + colour_key, "")) if colour_key else 0
                m = mvals.index(r.get("setting_" + marker_key, "")) if marker_key else 0
                ax.scatter(number(r["total_wall_seconds"]), number(r["error_" + e]), marker=MARKERS[m % len(MARKERS)],
                           color=cmap(c / max(1, len(cvals) - 1)), s=36, alpha=0.85, zorder=2)
            front = sorted((r for r in pts if r["pareto_" + e] == "true"), key=lambda r: number(r["total_wall_seconds"]))
            if front:
                ax.plot([number(r["total_wall_seconds"]) for r in front], [number(r["error_" + e]) for r in front],
                        "k-", lw=1, zorder=1)
                ax.scatter([number(r["total_wall_seconds"]) for r in front], [number(r["error_" + e]) for r in front],
                           s=110, facecolors="none", edgecolors="k", zorder=3)
            handles = [plt.Line2D([], [], ls="", marker="o", color=cmap(i / max(1, len(cvals) - 1)),
                                  label=f"{LABELS.get(colour_key, colour_key)} {v}") for i, v in enumerate(cvals) if colour_key]
            handles += [plt.Line2D([], [], ls="", marker=MARKERS[i % len(MARKERS)], color="grey",
                                   label=f"{LABELS.get(marker_key, marker_key)} {v}") for i, v in enumerate(mvals) if marker_key]
            handles.append(plt.Line2D([], [], ls="-", marker="o", mfc="none", color="k", label="Pareto front"))
            ax.legend(handles=handles, fontsize=6, title=f"group {g}", title_fontsize=6)
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
        ax.set_xlabel("wall seconds (job + its packing)")
        ax.set_ylabel(f"relative error of {e.replace('_', ' ')}")
        ax.grid(True, which="both", alpha=0.3)
    fig.suptitle("error against the most accurate member of each group (not shown), against cost")
    fig.tight_layout()
    fig.savefig(out, dpi=120)


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
