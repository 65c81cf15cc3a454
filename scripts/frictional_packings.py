#!/usr/bin/env python3
"""What campaigns/paper/frictional-packings.yaml's store holds so far (docs/paper.md, "Below z = 8"): its
packings of the MD compression (z and phi against the preparation mu, 0 included, the fraction of contacts at
the Coulomb cap, stability) and g_inf (the frictional quasistatic at mu = 10) on each, with the FIRE-prepared
frictionless packings of the crossover study beside them (from docs/crossover-packings.csv and
docs/crossover-curves.csv). Prints the table and writes docs/frictional-packings.csv (one row per packing,
its g_inf where done), rewriting it from the store: run it again as the study goes on.

    cd python && python3 ../scripts/frictional_packings.py [STORE]   # default ../runs/paper-frictional-packings
"""
import pathlib
import sys

import numpy as np
import pandas as pd

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1] / "python"))
import rodpack  # noqa: E402
from rodpack import figures  # noqa: E402

ROOT = pathlib.Path(__file__).resolve().parents[1]
G_INF_MU = 10.0
store = sys.argv[1] if len(sys.argv) > 1 else str(ROOT / "runs" / "paper-frictional-packings")
jobs = rodpack.open(store).jobs
done = jobs[jobs.status == "done"]
pd.set_option("display.width", 250)
pd.set_option("display.max_columns", 40)

columns = [
    "id", "alpha", "n", "seed", "preparation_mu", "compression_rate", "pressure_target", "pressure",
    "phi_reached", "contact_number", "contact_number_without_rattlers", "rattlers", "at_cap_fraction",
    "stable", "jammed", "pressure_target_reached", "relaxations", "rescales", "md_steps", "max_overlap_ratio",
    "cost_wall_seconds",
]
packings = done[done.kind == "packing"].reindex(columns=columns).copy()
packings["preparation"] = "MD compression"  # mu 0 included: the protocol's own frictionless limit


def g_inf_of(curves: pd.DataFrame) -> pd.DataFrame:
    """The mu = 10 quasistatic curve of each packing: its modulus over the default window (g_inf) and at
    small strain (g_inf_linear, rodpack.analysis.linear_range) by packing id."""
    curves = curves.reindex(columns=["kind", "mu", "packing", "modulus", "linear_modulus", "linear_limit"])
    inf = curves[(curves.kind == "quasistatic") & (curves.mu == G_INF_MU)].drop_duplicates("packing")
    return inf[["packing", "modulus", "linear_modulus", "linear_limit"]].rename(
        columns={"packing": "id", "modulus": "g_inf", "linear_modulus": "g_inf_linear", "linear_limit": "g_inf_linear_to"}
    )


campaign = rodpack.open(store)
mine = done[done.kind.isin(["quasistatic", "ramp"])].copy()
ranges = [figures.linear_range_of(campaign, row) for _, row in mine.iterrows()]
mine["linear_modulus"], mine["linear_limit"] = [r.modulus for r in ranges], [r.limit for r in ranges]
packings = packings.merge(g_inf_of(mine), on="id", how="left")

# the frictionless preparation of the crossover study, at the same n, box rule and pressures
crossover = ROOT / "docs" / "crossover-packings.csv"
if crossover.exists():
    frictionless = pd.read_csv(crossover).reindex(columns=[c for c in columns if c != "cost_wall_seconds"])
    frictionless["preparation_mu"] = 0.0
    frictionless["preparation"] = "FIRE (crossover study)"
    curves = pd.read_csv(ROOT / "docs" / "crossover-curves.csv")
    frictionless = frictionless.merge(g_inf_of(curves), on="id", how="left")
    packings = pd.concat([packings, frictionless], ignore_index=True)

packings = packings.sort_values(["alpha", "pressure_target", "preparation_mu", "seed"])

# the line g_inf = a (z - z_0) through every packing with a g_inf, per alpha and pressure where the MD
# compression has one, both preparations
# (the paper's fit is over its FIRE packings alone: figure 1 of python -m rodpack.figures)
# both with g_inf over the default window and at small strain (near jamming the window lies past the
# linear range: docs/paper.md, "The crossover law")
for name in ("g_inf", "g_inf_linear"):
    for (alpha, pressure), group in packings[packings[name].notna()].groupby(["alpha", "pressure_target"]):
        z, g = group["contact_number"].to_numpy(float), group[name].to_numpy(float)
        if not (group["preparation"] == "MD compression").any() or len(set(z)) < 2:
            continue  # the FIRE seeds alone span no range of z
        slope, intercept = np.polyfit(z, g, 1)
        print(f"alpha {alpha:g}, pressure {pressure:g}: {name} = {slope:.4g} (z - {-intercept / slope:.3f}) over {len(z)} packings, z {z.min():.2f} to {z.max():.2f}")
    # and over every pressure of an alpha, with the scatter about the line
    for alpha, group in packings[packings[name].notna()].groupby("alpha"):
        z, g = group["contact_number"].to_numpy(float), group[name].to_numpy(float)
        if len(set(z)) < 2:
            continue
        slope, intercept = np.polyfit(z, g, 1)
        rms = float(np.sqrt(np.mean((g - (slope * z + intercept)) ** 2)))
        print(
            f"alpha {alpha:g}, every pressure ({', '.join(f'{p:g}' for p in sorted(group['pressure_target'].unique()))}): {name} = {slope:.4g} (z - {-intercept / slope:.3f}) "
            f"over {len(z)} packings, z {z.min():.2f} to {z.max():.2f}, rms off the line {rms:.3g}"
        )

print(packings.drop(columns=["id"]).to_string(index=False, float_format=lambda v: f"{v:.5g}"))
packings.to_csv(ROOT / "docs" / "frictional-packings.csv", index=False, float_format="%.6g")

# each packing sheared at the friction it was jammed with (the blocks with `packings: { preparation_mu }`),
# beside its g_inf: the contacts at the Coulomb cap slide at once under the same friction
own = mine[(mine["kind"] == "quasistatic") & (mine["mu"] > 0) & (mine["mu"] < G_INF_MU)].copy()
if not own.empty:
    of_packing = packings.set_index("id")
    own["preparation_mu"] = own["packing"].map(of_packing["preparation_mu"])
    own = own[own["mu"] == own["preparation_mu"]]
    for name in ("alpha", "seed", "pressure_target", "contact_number", "at_cap_fraction", "g_inf", "g_inf_linear"):
        own[name] = own["packing"].map(of_packing[name])
    own["linear_over_g_inf"] = own["linear_modulus"] / own["g_inf_linear"]
    columns = ["alpha", "seed", "pressure_target", "mu", "contact_number", "at_cap_fraction", "modulus", "linear_modulus", "g_inf_linear",
               "linear_over_g_inf", "linear_limit", "crossover_strain", "crossover_estimate", "plateau_stress", "large_strain_modulus"]
    print("\nsheared at the preparation's own mu (small-strain modulus against the same packing's g_inf at small strain):")
    print(own.sort_values(["alpha", "pressure_target", "mu", "seed"])[columns].to_string(index=False, float_format=lambda v: f"{v:.4g}"))
    own[["id", "packing"] + columns].to_csv(ROOT / "docs" / "frictional-own-mu.csv", index=False, float_format="%.6g")
print(f"\n{len(done)} of {len(jobs)} jobs of the study done; wrote docs/frictional-packings.csv (and docs/frictional-own-mu.csv)")
