#!/usr/bin/env python3
"""The numbers docs/paper.md reads off the workstation store beyond the figure command's own fits: the
overlaps of an alpha-20 packing's contact network, where sigma/gamma halves from g_inf over gamma/mu
(figure 5's curves), and the energy balance of the friction sweep.

    rodpack campaign figures campaigns/paper/workstation.yaml     # first: figure 5's CSV
    python3 scripts/paper_numbers.py runs/paper-workstation
"""
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
import pandas as pd

import rodpack

store = Path(sys.argv[1] if len(sys.argv) > 1 else "runs/paper-workstation")
rodpack_bin = sys.argv[2] if len(sys.argv) > 2 else "rodpack"
jobs = rodpack.open(store).jobs

# the contact network of the alpha-20, phi-0.24 packing, through `rodpack export`
packing = jobs.query("kind == 'packing' and alpha == 20 and phi == 0.24").iloc[0]
with tempfile.TemporaryDirectory() as out:
    subprocess.run([rodpack_bin, "export", str(store / "jobs" / f"{packing['id']}.h5"), "--out", out], check=True, capture_output=True)
    lines = (Path(out) / f"{packing['id']}.contacts.xyz").read_text().splitlines()
    props = lines[1].split("Properties=")[1].split()[0].split(":")
    # the column of `overlap` among the per-contact properties (name:type:count triples)
    names, counts = props[0::3], [int(c) for c in props[2::3]]
    column = sum(counts[: names.index("overlap")])
    overlap = np.array([float(l.split()[column]) for l in lines[2:]])
print(
    f"alpha 20, phi 0.24: {len(overlap)} contacts, overlap rms {np.sqrt((overlap**2).mean()):.3f} d, "
    f"median {np.median(overlap):.3f} d, largest {overlap.max():.3f} d, {(overlap > 0.1).sum()} above 0.1 d"
)

# figure 5 (drawn on alpha 20, phi 0.23): where sigma/gamma falls to half of that packing's g_inf, past the
# start-up transient (strain > 2e-5)
fig5 = pd.read_csv(store / "figures" / "fig5_stress_strain.csv")
g_inf = jobs.query("kind == 'ramp' and mu == 10 and alpha == 20 and phi == 0.23")["modulus"].iloc[0]
for mu in (1.0, 0.1, 0.01):
    c = fig5[(fig5["mu"] == mu) & (fig5["strain"] > 2e-5)]
    secant = (c["shear_stress_change"] / c["strain"]).to_numpy()
    below = np.argmax(secant < 0.5 * g_inf)
    print(f"mu {mu}: sigma/gamma below g_inf/2 = {0.5 * g_inf:.4g} from gamma/mu = {c['strain'].to_numpy()[below] / mu:.2g}")

# the energy balance (W - dE - D)/W of the friction sweep, per packing and mu
sweep = jobs.query("kind == 'ramp' and mu > 0 and mu < 10")
print(sweep.pivot_table(index=["alpha", "phi"], columns="mu", values="indicator_energy_balance_relative").to_string(float_format=lambda v: f"{v:.1e}"))
