"""scripts/side_by_side.py on made-up rows whose ratios are known: per rod, medians over rounds, each code's
own step, and rodpack's thread count paired with the LAMMPS mode the issue names."""
import pathlib
import sys

import pandas as pd
import pytest

sys.path.insert(0, str(pathlib.Path(__file__).parents[1] / "scripts"))
import side_by_side  # noqa: E402


def lammps(rows):
    cols = ["N", "alpha", "phi", "pair", "mode", "steps_per_s", "z_rod", "cpu_pct"]
    return pd.DataFrame([dict(zip(cols, r)) for r in rows])


def rodpack(rows):
    cols = ["n", "alpha", "phi", "threads", "dt", "steps_per_s", "z", "other_load"]
    return pd.DataFrame([dict(zip(cols, r)) for r in rows])


def test_ratios_are_per_rod_medians_of_simulated_time_per_second():
    lam = lammps(
        [
            (2048, 10, 0.436, "hh", "serial", 100.0, 8.8, "99.0%"),
            (2048, 10, 0.436, "hh", "serial", 300.0, 8.8, "99.0%"),  # median 200 steps/s: 10 time/s
            (2048, 40, 0.168, "hh", "mpi2", 50.0, 8.4, "195%"),  # 2.5 time/s, 5120 rod-time/s
            (2048, 40, 0.168, "hh", "omp2", 1e6, 8.4, "195%"),  # not the pairing at 2 threads: ignored
        ]
    )
    rod = rodpack(
        [
            (2048, 10, 0.41, 1, 0.02, 1000.0, 8.9, "0.00"),  # 20 time/s: twice LAMMPS, per rod too
            (2048, 10, 0.41, 1, 0.02, 1000.0, 8.9, "0.00"),
            (2048, 10, 0.42, 1, 0.02, 500.0, 9.4, "0.00"),  # a second packing: its own ratio, 1.0
            (8000, 40, 0.11, 2, 0.01, 100.0, 8.5, "0.01"),  # 1 time/s: 0.4 of LAMMPS, 1.5625 per rod
        ]
    )
    table = side_by_side.rows(lam, rod)
    r = side_by_side.ratios(table).set_index(["alpha", "rodpack phi"]).drop(columns="rodpack n")
    assert r.loc[(10, 0.41), "time per s"] == pytest.approx(2.0)
    assert r.loc[(10, 0.41), "per rod"] == pytest.approx(2.0)
    assert r.loc[(10, 0.42), "per rod"] == pytest.approx(1.0)
    r = r.droplevel("rodpack phi")
    assert r.loc[40, "time per s"] == pytest.approx(0.4)
    assert r.loc[40, "per rod"] == pytest.approx(8000 / 2048 * 0.4)
    assert r.loc[40, "z rodpack / lammps"] == "8.50 / 8.40"


def test_a_case_without_its_peer_row_has_no_ratio():
    lam = lammps([(2048, 10, 0.436, "hh", "mpi2", 100.0, 8.8, "190%")])
    rod = rodpack([(2048, 10, 0.41, 1, 0.02, 1000.0, 8.9, "0.00")])
    assert side_by_side.ratios(side_by_side.rows(lam, rod)).empty


def test_only_the_peers_hh_runs_and_rodpacks_cpu_rows_alone_are_compared():
    lam = lammps([(2048, 10, 0.436, "hh", "serial", 100.0, 8.8, "99%"), (2048, 10, 0.436, "gr", "serial", 1.0, 8.8, "99%")])
    rod = rodpack([(2048, 10, 0.41, 1, 0.02, 500.0, 8.9, "0.00")] * 3)
    rod = rod.assign(backend=["cpu", "gpu", "cpu"], batch=[1, 1, 4])
    rod.loc[1, "steps_per_s"] = rod.loc[2, "steps_per_s"] = 1e9  # would move any median they entered
    r = side_by_side.ratios(side_by_side.rows(*side_by_side.comparable(lam, rod)))
    assert len(r) == 1 and r.loc[0, "per rod"] == pytest.approx(500.0 * 0.02 / (100.0 * 0.05))
