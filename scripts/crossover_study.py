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

import pandas as pd

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1] / "python"))
import rodpack  # noqa: E402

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
if not curves.empty:
    curves = curves.sort_values(["alpha", "pressure_target", "seed", "kind", "mu"]).copy()
    print("\nstart-ups:")
    print(curves.drop(columns=["id", "packing"]).to_string(index=False, float_format=lambda v: f"{v:.4g}"))
curves.to_csv(ROOT / "docs" / "crossover-curves.csv", index=False, float_format="%.6g")
print(f"\n{len(done)} of {len(jobs)} jobs done; wrote docs/crossover-packings.csv, docs/crossover-curves.csv")
