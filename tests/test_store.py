"""A real store read with h5py, as an analyst would (pytest).

Runs a small campaign with the rodpack binary (RODPACK_BIN, default target/release/rodpack) on the CPU
backend (whatever adapters the machine has), checks the store against the layout in schemas/results.md, and does what the README shows: list the jobs with their
parameters, read a ramp's series and results through the external link, and plot stress against strain."""
import math
import os
import pathlib
import subprocess

import h5py
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import pytest  # noqa: E402

ROOT = pathlib.Path(__file__).resolve().parent.parent
RODPACK = os.environ.get("RODPACK_BIN", str(ROOT / "target" / "release" / "rodpack"))
CAMPAIGN = """
name: read-store
store: store
packing: { n: 150, alpha: 1.0, phi: 0.76, seed: 1, fire_tolerance: 1.0e-8 }
law: { mu: [1.0, inf] }
# slow enough that the default modulus window (past the start-up transient, below 1e-3) holds samples
protocols:
  - { kind: ramp, strain_rate: 2.0e-6, final_strain: 0.002, sampling: { smallest_strain: 1.0e-5, per_decade: 5, linear: 5 } }
"""


@pytest.fixture(scope="module")
def store(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("campaign")
    spec = tmp / "c.yaml"
    spec.write_text(CAMPAIGN)
    subprocess.run([RODPACK, "campaign", "run", str(spec), "--backend", "cpu"], check=True, capture_output=True)
    subprocess.run([RODPACK, "campaign", "report", str(spec)], check=True, capture_output=True)
    return tmp / "store"


def required_paths():
    text = (ROOT / "schemas" / "results.md").read_text()
    block = text.split("```required", 1)[1].split("```", 1)[0]
    return [line.strip() for line in block.splitlines() if line.strip()]


def test_the_store_has_every_documented_path(store):
    with h5py.File(store / "campaign.h5", "r") as f:
        ids = list(f["index/id"].asstr()[()])
        kinds = list(f["index/kind"].asstr()[()])
        assert list(f["index/status"].asstr()[()]) == ["done"] * len(ids)
        assert isinstance(f.attrs["spec"], str) and "read-store" in f.attrs["spec"]
        jobs = {"packing": ids[kinds.index("packing")], "ramp": ids[kinds.index("ramp")]}
        missing = []
        for path in required_paths():
            where, inner = path.split(":", 1)
            obj = f if where == "campaign.h5" else f["jobs"][jobs[where.strip("<>")]]
            if "@" in inner:
                group, attr = inner.rsplit("@", 1)
                node = obj[group.rstrip("/")] if group.rstrip("/") else obj
                ok = attr in node.attrs
            else:
                ok = inner in obj
            if not ok:
                missing.append(path)
        assert not missing, missing
        assert f["jobs"][jobs["packing"]]["packing/positions"].shape == (150, 3)
        assert f["jobs"][jobs["ramp"]]["series/shear_stress"].attrs["units"] == "k_n/d"


def test_what_the_readme_shows_an_analyst(store, tmp_path):
    f = h5py.File(store / "campaign.h5", "r")
    ids = f["index/id"].asstr()[()]
    kinds = f["index/kind"].asstr()[()]
    mu = f["index/mu"][()]
    ramps = [i for i, k in enumerate(kinds) if k == "ramp"]
    assert len(ramps) == 2 and sorted(mu[ramps].tolist())[1] == math.inf
    fig, ax = plt.subplots()
    for i in ramps:
        job = f["jobs"][ids[i]]
        gamma, sigma = job["series/strain"][()], job["series/shear_stress"][()]
        assert len(gamma) == len(sigma) > 5 and all(b > a for a, b in zip(gamma, gamma[1:]))
        assert job["results"].attrs["modulus"] > 0
        ax.loglog(gamma, abs(sigma - sigma[0]), label=f"mu = {mu[i]}")
    ax.set_xlabel("strain")
    ax.set_ylabel("shear stress change")
    ax.legend()
    png = tmp_path / "stress-strain.png"
    fig.savefig(png)
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 1000


def test_the_report_reads_as_documented(store):
    f = h5py.File(store / "campaign.h5", "r")
    r = f["report"]
    ids = list(r["id"].asstr()[()])
    assert sorted(ids) == sorted(f["index/id"].asstr()[()])  # every job finished, every job reported
    refs = r["reference"].asstr()[()]
    is_ref = r["is_reference"][()].astype(bool)
    for i, ident in enumerate(ids):
        assert is_ref[i] == (refs[i] == ident)
        if is_ref[i] and r["kind"].asstr()[i] == "ramp":
            assert r["error_modulus"][i] == 0.0
    assert all(w > 0 for w in r["total_wall_seconds"][()])
    assert list(r["backend"].asstr()[()]) == ["cpu"] * len(ids)
    # settings keep their types: the precision as text, the FIRE tolerance as a number
    assert list(r["setting_precision"].asstr()[()]) == ["f64"] * len(ids)
    assert all(t == 1.0e-8 for t in r["setting_fire_tolerance"][()])
    assert (store / "report.csv").read_text().splitlines()[0].startswith("group,id,kind,reference")
