"""The table of `scripts/side-by-side`: rodpack's `bench step --tsv` rows beside the LAMMPS peer's
results.tsv, as simulated time per wall second and per rod (times N), with z beside every row.

Usage: python3 scripts/side_by_side.py LAMMPS_TSV RODPACK_TSV
The peer's time step is its bench.sh's DT (0.05 in units of sqrt(m/k_n), as rodpack's). Ratios compare
medians over the timed runs, one row per rodpack packing: rodpack on one thread against LAMMPS serial at alpha 10, rodpack on two threads
against LAMMPS with 2 MPI ranks at alpha 40.
"""

import sys

import pandas as pd

LAMMPS_DT = 0.05
# which rodpack thread count is compared with which LAMMPS mode (the targets)
PAIRING = {1: "serial", 2: "mpi2"}
PARALLEL = {"serial": 1, "mpi2": 2, "omp2": 2}


def _one_code(code: str, df: pd.DataFrame, n: str, z: str, **own) -> pd.DataFrame:
    """One code's rows in the table's columns: its own names for `n` and `z`, and the columns it has alone."""
    columns = {"n": df[n].astype(int), "alpha": df["alpha"].astype(float), "phi": df["phi"].astype(float)}
    columns |= {"z": df[z].astype(float), "steps_per_s": df["steps_per_s"].astype(float)}
    return pd.DataFrame({"code": code, **columns, **own})


def comparable(lammps: pd.DataFrame, rodpack: pd.DataFrame) -> tuple[pd.DataFrame, pd.DataFrame]:
    """The rows the table compares: the peer's `pair gran/hooke/history` runs (its README's numbers), and
    rodpack's CPU backend alone (no GPU rows, no batches)."""
    lammps = lammps[lammps["pair"] == "hh"]
    rodpack = rodpack[(rodpack["backend"] == "cpu") & (rodpack["batch"] == 1)]
    return lammps, rodpack


def rows(lammps: pd.DataFrame, rodpack: pd.DataFrame) -> pd.DataFrame:
    threads = rodpack["threads"].astype(int)
    out = pd.concat(
        [
            _one_code(
                "lammps",
                lammps,
                "N",
                "z_rod",
                parallel=lammps["mode"].map(PARALLEL),
                mode=lammps["mode"],
                dt=LAMMPS_DT,
                quiet=lammps["cpu_pct"].astype(str),
            ),
            _one_code(
                "rodpack",
                rodpack,
                "n",
                "z",
                parallel=threads,
                mode=threads.map(lambda t: f"{t} thread" + ("s" if t > 1 else "")),
                dt=rodpack["dt"].astype(float),
                quiet="other " + rodpack["other_load"].astype(str),
            ),
        ],
        ignore_index=True,
    )
    out["time_per_s"] = out["steps_per_s"] * out["dt"]
    out["rod_time_per_s"] = out["time_per_s"] * out["n"]
    return out


def ratios(table: pd.DataFrame) -> pd.DataFrame:
    """rodpack's median rod-time per second over LAMMPS's, per alpha, pairing and rodpack packing (n, phi)."""
    found = []
    for (alpha, parallel), group in table.groupby(["alpha", "parallel"]):
        lam = group[(group["code"] == "lammps") & (group["mode"] == PAIRING.get(parallel))]
        if lam.empty:
            continue
        for (n, phi), rod in group[group["code"] == "rodpack"].groupby(["n", "phi"]):
            found.append(
                {
                    "alpha": alpha,
                    "parallel": parallel,
                    "rodpack n": n,
                    "rodpack phi": phi,
                    "z rodpack / lammps": f"{rod['z'].median():.2f} / {lam['z'].median():.2f}",
                    "time per s": rod["time_per_s"].median() / lam["time_per_s"].median(),
                    "per rod": rod["rod_time_per_s"].median() / lam["rod_time_per_s"].median(),
                }
            )
    return pd.DataFrame(found)


def markdown(df: pd.DataFrame) -> str:
    cols = list(df.columns)
    lines = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    for _, r in df.iterrows():
        lines.append("| " + " | ".join(f"{v:.4g}" if isinstance(v, float) else str(v) for v in r) + " |")
    return "\n".join(lines)


def main(argv: list[str]) -> int:
    if len(argv) != 3:
        print(__doc__, file=sys.stderr)
        return 2
    table = rows(*comparable(pd.read_csv(argv[1], sep="\t"), pd.read_csv(argv[2], sep="\t")))
    table = table.sort_values(["alpha", "parallel", "code"], kind="stable")
    print(markdown(table[["alpha", "code", "n", "phi", "z", "mode", "dt", "steps_per_s", "time_per_s", "rod_time_per_s", "quiet"]]))
    print()
    print(markdown(ratios(table)))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
