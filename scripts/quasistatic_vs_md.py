#!/usr/bin/env python3
"""The tables of docs/accuracy.md, "Frictional quasistatic at alpha 10" and "at alpha 5", from the curves
their campaigns wrote (docs/quasistatic-alpha10.csv, docs/quasistatic-alpha5.csv): every curve's slope over
one window, and the zero-rate stress change against the ramp's of the same mu at a few strains.

    python3 scripts/quasistatic_vs_md.py docs/quasistatic-alpha10.csv [LO HI]

The stress change is taken from sigma(0) of the packing, estimated from the finest mu = 10 zero-rate curve
(its first sample less its modulus over its first decade times that strain; the store holds no sample at
zero strain)."""
import sys

import numpy as np
import pandas as pd


def slope(g, s, lo, hi):
    m = (g >= lo * (1 - 1e-9)) & (g <= hi * (1 + 1e-9))
    return np.polyfit(g[m], s[m], 1)[0], int(m.sum())


def main(argv):
    table = pd.read_csv(argv[0])
    lo, hi = (float(argv[1]), float(argv[2])) if len(argv) > 2 else (1e-4, 1e-3)
    curves = {key: c.sort_values("strain") for key, c in table.groupby(["protocol", "mu", "setting"], sort=False)}
    for (protocol, mu, setting), c in curves.items():
        g, n = slope(c["strain"].to_numpy(), c["shear_stress"].to_numpy(), lo, hi)
        print(f"{protocol:12s} mu {mu:<5g} {setting:34s} slope over [{lo:g}, {hi:g}] {g:.6f} ({n} samples)")
    finest = min((c for k, c in curves.items() if k[0] == "quasistatic" and k[1] == 10.0), key=len)
    g, s = finest["strain"].to_numpy(), finest["shear_stress"].to_numpy()
    sigma0 = s[0] - slope(g, s, g[0], 10 * g[0])[0] * g[0]
    for mu in sorted({k[1] for k in curves if k[0] == "quasistatic" and k[1] > 0}):
        ramps = [c for k, c in curves.items() if k[0] == "ramp" and k[1] == mu]
        if not ramps:
            continue
        ramp = max(ramps, key=len)
        for (protocol, m, setting), c in curves.items():
            if protocol != "quasistatic" or m != mu:
                continue
            line = []
            for x in (1e-5, 1e-4, 1e-3, 3e-3, 1e-2, 2e-2, 3e-2):
                if x > c["strain"].max() * (1 + 1e-9):
                    continue
                q = c.iloc[(c["strain"] - x).abs().argmin()]["shear_stress"]
                r = ramp.iloc[(ramp["strain"] - x).abs().argmin()]["shear_stress"]
                line.append(f"{x:g}: {(q - r) / (r - sigma0):+.4f}")
            print(f"mu {mu:g} {setting}: zero rate against the ramp's stress change, relative: " + ", ".join(line))


if __name__ == "__main__":
    main(sys.argv[1:])
