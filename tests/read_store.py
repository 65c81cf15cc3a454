"""Run a small campaign with the rodpack binary and read its store with h5py, as an analyst would,
checking it against the layout documented in schemas/results.md.  Usage: python3 tests/read_store.py RODPACK"""
import math
import pathlib
import subprocess
import sys
import tempfile

import h5py

ROOT = pathlib.Path(__file__).resolve().parent.parent
CAMPAIGN = """
name: read-store
store: store
packing: { n: 150, alpha: 1.0, phi: 0.76, seed: 1, fire_tolerance: 1.0e-8 }
law: { mu: [0.1, inf] }
protocols:
  - { kind: ramp, strain_rate: 1.0e-3, final_strain: 0.005, sampling: { smallest_strain: 1.0e-5, per_decade: 3, linear: 5 } }
"""

def required_paths():
    text = (ROOT / "schemas" / "results.md").read_text()
    block = text.split("```required", 1)[1].split("```", 1)[0]
    return [line.strip() for line in block.splitlines() if line.strip()]

def main():
    rodpack = sys.argv[1]
    passed, failed = 0, 0

    def check(ok, what):
        nonlocal passed, failed
        if ok:
            passed += 1
        else:
            failed += 1
            print(f"FAIL: {what}")

    with tempfile.TemporaryDirectory() as tmp:
        spec = pathlib.Path(tmp) / "c.yaml"
        spec.write_text(CAMPAIGN)
        subprocess.run([rodpack, "campaign", "run", str(spec)], check=True, capture_output=True)
        store = pathlib.Path(tmp) / "store"
        with h5py.File(store / "campaign.h5", "r") as f:
            ids = list(f["index/id"].asstr()[()])
            kinds = list(f["index/kind"].asstr()[()])
            statuses = list(f["index/status"].asstr()[()])
            check(isinstance(f.attrs["spec"], str) and "read-store" in f.attrs["spec"], "the spec is a str attribute")
            check(statuses == ["done"] * len(ids), f"every job done: {statuses}")
            check(kinds.count("packing") == 1 and kinds.count("ramp") == 2, f"kinds {kinds}")
            jobs = {"packing": ids[kinds.index("packing")], "ramp": ids[kinds.index("ramp")]}
            for path in required_paths():
                where, inner = path.split(":", 1)
                obj = f if where == "campaign.h5" else f["jobs"][jobs[where.strip("<>")]]
                if "@" in inner:
                    group, attr = inner.rsplit("@", 1)
                    node = obj[group.rstrip("/")] if group.rstrip("/") else obj
                    check(attr in node.attrs, path)
                else:
                    check(inner in obj, path)
            ramp = f["jobs"][jobs["ramp"]]
            strain, stress = ramp["series/strain"][()], ramp["series/shear_stress"][()]
            check(len(strain) == len(stress) > 5 and all(b > a for a, b in zip(strain, strain[1:])), "strain grows sample by sample")
            check(ramp["series/shear_stress"].attrs["units"] == "k_n/d", "series carry units")
            check(math.isfinite(ramp["results"].attrs["modulus"]) and ramp["results"].attrs["modulus"] > 0, "a positive modulus")
            pos = f["jobs"][jobs["packing"]]["packing/positions"]
            check(pos.shape == (150, 3), f"positions shape {pos.shape}")
    print(f"store layout: {passed} passed, {failed} failed")
    return 1 if failed else 0

if __name__ == "__main__":
    sys.exit(main())
