#!/usr/bin/env python3
"""What campaigns/paper/crossover.yaml's store holds so far (docs/paper.md, "The crossover law"): its
packings with the paper's isostatic count at jamming `z_c = 8 + 2f` beside their contact number, and every
finished frictional start-up with its crossover, the slip estimate and the scaled crossover. Prints both
tables and writes docs/crossover-packings.csv and docs/crossover-curves.csv (the rows a figure needs),
rewriting both from the store: run it again as the study goes on.

    cd python && python3 ../scripts/crossover_study.py [STORE]      # default ../runs/paper-crossover
"""
import pathlib
import sys

import numpy as np
import pandas as pd

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1] / "python"))
import rodpack  # noqa: E402
from rodpack import analysis, figures  # noqa: E402

ROOT = pathlib.Path(__file__).resolve().parents[1]
store = sys.argv[1] if len(sys.argv) > 1 else str(ROOT / "runs" / "paper-crossover")
jobs = rodpack.open(store).jobs
done = jobs[jobs.status == "done"]
pd.set_option("display.width", 250)
pd.set_option("display.max_columns", 40)

packing_columns = [
    "id", "alpha", "n", "seed", "pressure_target", "pressure", "phi_reached", "contact_number",
    "contact_number_without_rattlers", "rattlers", "one_cap_rod_fraction", "both_caps_rod_fraction",
    "mean_normal_force", "median_normal_force", "virial_ratio", "pressure_rescales", "pressure_converged",
    "fire_iterations",
]
packings = done[done.kind == "packing"].reindex(columns=packing_columns + ["pressure_start_shared"])
packings = packings.sort_values(["alpha", "pressure_target", "seed"]).copy()
# the paper's count at jamming from the rods whose own caps touch (its f), against the rattler-free z
packings["z_c_paper"] = 8.0 + 2.0 * packings["one_cap_rod_fraction"]
packings["z_nr_minus_z_c"] = packings["contact_number_without_rattlers"] - packings["z_c_paper"]
print("packings:")
print(packings.drop(columns=["id"]).to_string(index=False, float_format=lambda v: f"{v:.5g}"))
packings.to_csv(ROOT / "docs" / "crossover-packings.csv", index=False, float_format="%.6g")

curve_columns = [
    "id", "kind", "alpha", "seed", "pressure_target", "mu", "strain_rate", "first_strain", "relative_tolerance", "final_strain", "packing",
    "packing_pressure", "packing_mean_normal_force", "start_mean_normal_force", "modulus", "crossover_strain",
    "crossover_estimate", "crossover_strain_scaled", "large_strain_modulus", "plateau_stress",
]
curves = done[done.kind.isin(["quasistatic", "ramp"])].reindex(columns=curve_columns)
curves["crossover_over_mu"] = curves["crossover_strain"] / curves["mu"]
# every zero-rate curve's small-strain modulus and where it stops being linear (figures.linear_range_of),
# from its series: near jamming the default window of the mu = 10 curves (to 1e-3, its line set by its largest strains) lies past that strain
campaign = rodpack.open(store)
ranges = [figures.linear_range_of(campaign, row) for _, row in curves.iterrows()]
curves["linear_modulus"] = [r.modulus for r in ranges]
curves["linear_limit"] = [r.limit for r in ranges]
# a frictional crossover against the strain where the same packing's mu = 10 curve (the figures' choice of
# it) stops being linear: a crossover near or past it is the network's softening, not (only) the sliding
infinite = curves[curves["id"].isin(figures.infinite_friction_moduli(jobs)["id"])].set_index("packing")
curves["crossover_over_infinite_limit"] = curves["crossover_strain"] / curves["packing"].map(infinite["linear_limit"])
# the onset of sliding over the slip estimate, on the curves that resolve it (figure 9's)
onset = figures.sliding_onsets(campaign).set_index("id")
curves["sliding_onset"] = curves["id"].map(onset["sliding_onset"])
curves["onset_over_estimate"] = curves["id"].map(onset["onset_over_estimate"])
if not curves.empty:
    curves = curves.sort_values(["alpha", "pressure_target", "seed", "kind", "mu"]).copy()
    print("\nstart-ups:")
    print(curves.drop(columns=["id", "packing"]).to_string(index=False, float_format=lambda v: f"{v:.4g}"))
curves.to_csv(ROOT / "docs" / "crossover-curves.csv", index=False, float_format="%.6g")
if not infinite.empty:
    table = infinite.reset_index()[["alpha", "seed", "pressure_target", "packing_pressure", "modulus", "linear_modulus", "linear_limit"]]
    table = table.rename(columns={"modulus": "g_inf_window", "linear_modulus": "g_inf_linear"})
    table["window_over_linear"] = table["g_inf_window"] / table["g_inf_linear"]
    table["limit_over_pressure"] = table["linear_limit"] / table["packing_pressure"]
    print(f"\nmu = 10: the modulus over the default window against the small-strain one, and where the curve stops being linear (secant {analysis.LINEAR_DROP:.0%} below):")
    print(table.sort_values(["alpha", "pressure_target", "seed"]).to_string(index=False, float_format=lambda v: f"{v:.4g}"))
onsets = curves[curves["onset_over_estimate"].notna()]
if not onsets.empty:
    print("\nthe onset of sliding over the slip estimate mu <f_n>/(k_t delta_t/gamma), beside the crossover (the lines' meeting) over it:")
    print(onsets.assign(crossover_over_estimate=onsets["crossover_strain"] / onsets["crossover_estimate"])[
        ["alpha", "seed", "pressure_target", "mu", "sliding_onset", "crossover_strain", "crossover_estimate", "onset_over_estimate", "crossover_over_estimate"]
    ].to_string(index=False, float_format=lambda v: f"{v:.3g}"))
    print(onsets.groupby(["alpha", "pressure_target"])["onset_over_estimate"].describe()[["count", "min", "50%", "max"]].to_string(float_format=lambda v: f"{v:.3g}"))
# the mu = 10 curves' contacts over the start-up: the softening past the linear range is contacts opening
if not infinite.empty:
    rows = []
    for packing, r in infinite.iterrows():
        s = campaign.series(r["id"])
        row = {"alpha": r["alpha"], "seed": r["seed"], "pressure_target": r["pressure_target"], "z_first": s["contact_number"].iloc[0],
               "z_last": s["contact_number"].iloc[-1], "most_sliding": int(s["sliding_contacts"].max())}
        # the samples' own forces, where the run recorded them (NaN before the build that did)
        for name in ("median_normal_force", "one_cap_rod_fraction"):
            values = s[name] if name in s else pd.Series([float("nan")])
            row[f"{name}_first"], row[f"{name}_last"] = values.iloc[0], values.iloc[-1]
        rows.append(row)
    print("\nmu = 10: z, the median normal force and the cap fraction at the first and last sample, and the most contacts sliding at any sample:")
    print(pd.DataFrame(rows).sort_values(["alpha", "pressure_target", "seed"]).to_string(index=False, float_format=lambda v: f"{v:.4g}"))


def line_slope(series, lo, hi):
    """The least-squares slope of the stress over the samples in [lo, hi]."""
    inside = series[(series["strain"] >= lo * (1 - 1e-9)) & (series["strain"] <= hi * (1 + 1e-9))]
    return analysis.line_fit(inside["strain"], inside["shear_stress"]).slope


# the MD check: every ramp beside the zero-rate start-up on its packing at its mu, fitted over the same
# windows, and the stress change from the first sample at common strains (docs/paper.md, "The MD check")
ramps = done[done.kind == "ramp"]
for _, ramp in ramps.iterrows():
    zero = done[(done.kind == "quasistatic") & (done.packing == ramp["packing"]) & (done["mu"] == ramp["mu"]) & (done["cycles"].fillna(0) == 0)]
    if zero.empty:
        continue
    a, b = campaign.series(ramp["id"]), campaign.series(zero.iloc[0]["id"])
    print(f"\nMD check: ramp {ramp['id']} (rate {ramp['strain_rate']:g}) against zero rate {zero.iloc[0]['id']}, alpha {ramp['alpha']:g}, "
          f"pressure {ramp['pressure_target']:g}, mu {ramp['mu']:g}")
    for lo, hi in [(1e-4, 1e-3), (5.5e-5, 2e-4)]:
        x, y = line_slope(a, lo, hi), line_slope(b, lo, hi)
        print(f"  slope over [{lo:g}, {hi:g}]: ramp {x:.4g}, zero rate {y:.4g}, ratio {x / y:.3f}")
    change = lambda s, g: float(np.interp(g, s["strain"], s["shear_stress"] - s["shear_stress"].iloc[0]))
    print("  stress change, ramp over zero rate: " + ", ".join(f"{g:g}: {change(a, g) / change(b, g):.3f}" for g in (1e-5, 1e-4, 1e-3, 5e-3, 1e-2) if g <= a["strain"].max()))

print(f"\n{len(done)} of {len(jobs)} jobs done; wrote docs/crossover-packings.csv, docs/crossover-curves.csv")
