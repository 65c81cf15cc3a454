"""Shared by the package's tests: the package of this checkout (installed or not) and a real store.

The store is made once per session by the rodpack binary (RODPACK_BIN, default target/release/rodpack)
on the CPU: two small packings of 150 rods of aspect ratio 1 (phi 0.72 and 0.76), ramps at mu = 0 and
the paper's infinite friction mu = 10 slow enough (rate 1e-5) for the modulus window, an oscillation at
gamma_0 = 1e-4 and a quasistatic run; about ten seconds."""
import os
import pathlib
import subprocess
import sys

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "python"))
RODPACK = os.environ.get("RODPACK_BIN", str(ROOT / "target" / "release" / "rodpack"))

STORE_CAMPAIGN = """
name: analyst
store: store
packing: { n: 150, alpha: 1.0, phi: [0.72, 0.76], seed: 1, fire_tolerance: 1.0e-8 }
law: { mu: [0, 10] }
protocols:
  - { kind: ramp, strain_rate: 1.0e-5, final_strain: 1.0e-3, sampling: { smallest_strain: 1.0e-5, per_decade: 4, linear: 5 } }
  - { kind: oscillate, amplitude: 1.0e-4, strain_rate: 1.0e-4, cycles: 2, samples_per_cycle: 16 }
  - { kind: quasistatic, strain_step: 1.0e-4, final_strain: 5.0e-4 }
"""


# the calibration `campaign plan` estimates with, given (never measured or read from the user's cache;
# crates/campaign/src/testing.rs, PINNED_CALIBRATION)
os.environ.setdefault("RODPACK_CALIBRATION", "8e5")


def rodpack(*args, **kw):
    """The binary, with its output kept (shown when it fails)."""
    run = subprocess.run([RODPACK, *map(str, args)], capture_output=True, text=True, **kw)
    assert run.returncode == 0, f"rodpack {' '.join(map(str, args))} failed:\n{run.stdout}\n{run.stderr}"
    return run


def make_store(folder: pathlib.Path, text: str, *run_args) -> pathlib.Path:
    """Write campaign `text` into `folder` and run it on the CPU; the store folder."""
    folder.mkdir(parents=True, exist_ok=True)
    spec = folder / "campaign.yaml"
    spec.write_text(text)
    rodpack("campaign", "run", spec, "--backend", "cpu", *run_args)
    return folder / "store"


@pytest.fixture(scope="session")
def store(tmp_path_factory):
    return make_store(tmp_path_factory.mktemp("analyst"), STORE_CAMPAIGN)
