#!/usr/bin/env python3
"""The energy budget of campaigns/budget-alpha20.yaml, term by term, at each time step (docs/accuracy.md,
"The energy budget at deep overlaps"). Prints the table and the step-ratio of the residual, the agreement of
the stress curves between steps, and writes docs/budget-alpha20.csv.

    cd python && python3 ../scripts/budget_alpha20.py [STORE]      # default ../runs/budget-alpha20
"""
import pathlib
import sys

import numpy as np
import pandas as pd

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1] / "python"))
import rodpack  # noqa: E402

ROOT = pathlib.Path(__file__).resolve().parents[1]
store = sys.argv[1] if len(sys.argv) > 1 else str(ROOT / "runs" / "budget-alpha20")
c = rodpack.open(store)
jobs = c.jobs
ramps = jobs[(jobs.kind == "ramp") & (jobs.status == "done")].copy()
if ramps.empty:
    sys.exit("no finished ramps in " + store)

names = {
    "budget_work": "W",
    "budget_normal_energy_change": "dE_n",
    "budget_tangential_energy_change": "dE_t",
    "budget_kinetic_energy_change": "dK",
    "budget_viscous_dissipation": "D_visc",
    "budget_coulomb_dissipation": "D_coul",
    "budget_residual": "residual",
    "indicator_energy_balance_relative": "residual/W",
    "indicator_energy_balance_over_flows": "residual/flows",
    "indicator_max_overlap_ratio": "max_overlap",
    "packing_pressure": "packing_pressure",
    "modulus": "modulus",
    "cost_time_step": "dt",
    "cost_wall_seconds": "wall_s",
}
rows = []
for _, j in ramps.sort_values(["phi", "mu", "time_step_over_default"], ascending=[True, True, False]).iterrows():
    s = c.series(j)
    row = {"id": j["id"], "phi": j["phi"], "mu": j["mu"], "dt/default": j["time_step_over_default"]}
    row.update({short: j.get(col, np.nan) for col, short in names.items()})
    row["final_shear_stress"] = float(s["shear_stress"].iloc[-1])
    row["final_pressure"] = float(s["pressure"].iloc[-1])
    row["final_contact_number"] = float(s["contact_number"].iloc[-1])
    # the rearrangement: the first sample whose normal energy is 1e-4 below the largest before it
    en = s["energy_normal"].to_numpy()
    drop = np.nonzero(en < (1 - 1e-4) * np.maximum.accumulate(en))[0]
    row["event_strain"] = float(s["strain"].iloc[drop[0]]) if len(drop) else np.nan
    before = drop[0] - 1 if len(drop) else len(en) - 1
    row["residual_before_event"] = float(s["energy_balance_residual"].iloc[before] - s["energy_balance_residual"].iloc[0])
    row["work_before_event"] = float(s["work"].iloc[before] - s["work"].iloc[0])
    # the modulus the ramps' default window could not give (NaN above): the slope of the stress from strain
    # 2e-3 (past the start-up) to 7e-3 or the last sample before the rearrangement, whichever is first
    hi = min(7.05e-3, float(s["strain"].iloc[before]) + 1e-9)
    w = (s["strain"] >= 1.95e-3) & (s["strain"] <= hi)
    row["slope_window_hi"] = float(s["strain"][w].max())
    row["slope"] = float(np.polyfit(s["strain"][w], s["shear_stress"][w], 1)[0])
    rows.append(row)
t = pd.DataFrame(rows)

# the residual and the curves against the finest step of each (phi, mu)
t["residual/residual(default)"] = np.nan
t["curve_error_vs_finest"] = np.nan
t["curve_error_before_event"] = np.nan
for (phi, mu), g in t.groupby(["phi", "mu"]):
    default = g[g["dt/default"] == 1.0]
    finest = g.loc[g["dt/default"].idxmin()]
    ref = c.series(finest["id"])
    # the strains before the earliest event of the group (the samples before it)
    quiet = ref.strain < np.nanmin(g["event_strain"]) if g["event_strain"].notna().any() else ref.strain <= ref.strain.max()
    for i, r in g.iterrows():
        if not default.empty:
            t.loc[i, "residual/residual(default)"] = r["residual"] / default["residual"].iloc[0]
        s = c.series(r["id"])
        lo, hi = max(s.strain.min(), ref.strain.min()), min(s.strain.max(), ref.strain.max())
        m = (ref.strain >= lo) & (ref.strain <= hi)
        x = ref.strain[m].to_numpy()
        y_ref = ref.shear_stress[m].to_numpy()
        y = np.interp(x, s.strain.to_numpy(), s.shear_stress.to_numpy())
        t.loc[i, "curve_error_vs_finest"] = np.sqrt(np.trapezoid((y - y_ref) ** 2, x) / np.trapezoid(y_ref**2, x))
        q = quiet[m].to_numpy()
        t.loc[i, "curve_error_before_event"] = np.sqrt(np.trapezoid((y[q] - y_ref[q]) ** 2, x[q]) / np.trapezoid(y_ref[q] ** 2, x[q]))

pd.set_option("display.width", 250)
pd.set_option("display.max_columns", 40)
cols = ["phi", "mu", "dt/default", "W", "dE_n", "dE_t", "dK", "D_visc", "D_coul", "residual",
        "residual/W", "residual/flows", "residual/residual(default)", "max_overlap", "packing_pressure"]
print(t[cols].to_string(index=False, float_format=lambda v: f"{v:.4g}"))
print()
print(t[["phi", "mu", "dt/default", "event_strain", "residual_before_event", "work_before_event"]].to_string(index=False, float_format=lambda v: f"{v:.4g}"))
print()
print(t[["phi", "mu", "dt/default", "dt", "final_shear_stress", "final_pressure", "final_contact_number", "modulus",
         "slope", "slope_window_hi", "curve_error_vs_finest", "curve_error_before_event", "wall_s"]].to_string(index=False, float_format=lambda v: f"{v:.6g}"))

# where along the ramp the residual grows: its series at a few strains, and the largest jumps between samples
for _, r in t.iterrows():
    s = c.series(r["id"])
    res = s.energy_balance_residual.to_numpy() - s.energy_balance_residual.iloc[0]
    en = s.energy_normal.to_numpy()
    k = np.argmax(np.abs(np.diff(res))) if len(res) > 1 else 0
    print(f"phi {r.phi} mu {r.mu:g} dt/default {r['dt/default']}: residual at strain "
          + ", ".join(f"{g:.0e}: {np.interp(g, s.strain, res):.3g}" for g in (1e-4, 1e-3, 3e-3, 1e-2))
          + f"; largest jump {np.diff(res)[k]:.3g} between strains {s.strain.iloc[k]:.4g} and {s.strain.iloc[k + 1]:.4g}"
          + f" (E_n there {en[k]:.5g} -> {en[k + 1]:.5g})")

out = ROOT / "docs" / "budget-alpha20.csv"
t.drop(columns=["id"]).assign(id=t["id"]).to_csv(out, index=False, float_format="%.6g")
print("wrote", out)
