"""Exported configurations opened by the readers other people use (pytest): ase.io for extended XYZ, the
gsd package for GSD, and OVITO's Python module for both (each test is skipped, with the reason, where its
reader cannot be imported; `scripts/setup` installs them with ensure_export_readers).

Runs a small campaign (a packing and a ramp) with the rodpack binary (conftest.py's `make_store`), exports the packing and the sheared ramp with `rodpack export`, and checks what
the readers see against the job files read with h5py."""

import subprocess

import h5py
import numpy as np
import pytest
from conftest import RODPACK, make_store, rodpack

CAMPAIGN = """
name: export
store: store
backend: cpu
packing: { n: 150, alpha: 1.0, phi: 0.76, seed: 1, fire_tolerance: 1.0e-8 }
law: { mu: 0.5 }
protocols:
  - { kind: ramp, strain_rate: 1.0e-2, final_strain: 0.3, snapshots: [1.0e-2, 0.1],
      sampling: { smallest_strain: 1.0e-3, per_decade: 2, linear: 3 } }
"""


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    store = make_store(tmp_path_factory.mktemp("export"), CAMPAIGN)
    with h5py.File(store / "campaign.h5", "r") as f:
        ids = list(f["index/id"].asstr()[()])
        kinds = list(f["index/kind"].asstr()[()])
    jobs = {"packing": ids[kinds.index("packing")], "ramp": ids[kinds.index("ramp")]}
    # the exported files are named by id, then alpha, phi and mu (the ramp's alpha and phi are its packing's)
    jobs["packing_name"] = f"{jobs['packing']}.alpha-1.0.phi-0.76"
    jobs["ramp_name"] = f"{jobs['ramp']}.alpha-1.0.phi-0.76.mu-0.5"
    for fmt in ["xyz", "gsd"]:
        rodpack("export", store, "--format", fmt)
        # the ramp's snapshot at 0.1, from its job file
        rodpack("export", store / "jobs" / f"{jobs['ramp']}.h5", "--format", fmt, "--strain", "0.1")
    return store, jobs


def snapshot_name(store, jobs):
    """The export name of the ramp's snapshot at 0.1, and its group in the job file."""
    with job_file(store, "ramp", jobs) as f:
        strain = f["snapshots/1"].attrs["strain"]
    return f"{jobs['ramp_name']}.strain-{strain:.4e}".replace("e-0", "e-").replace("e+0", "e")


def job_file(store, kind, jobs):
    return h5py.File(store / "jobs" / f"{jobs[kind]}.h5", "r")


def axis_of(q_wxyz):
    """The image of z under each unit quaternion (w, x, y, z)."""
    w, x, y, z = q_wxyz.T
    return np.stack([2 * (x * z + w * y), 2 * (y * z - w * x), 1 - 2 * (x * x + y * y)], axis=1)


def test_ase_reads_the_packing_and_its_contacts(exported):
    ase_io = pytest.importorskip("ase.io", reason="ase is not installed (pip install ase)")
    store, jobs = exported
    rods = ase_io.read(store / "export" / f"{jobs['packing_name']}.xyz")
    contacts = ase_io.read(store / "export" / f"{jobs['packing_name']}.contacts.xyz")
    with job_file(store, "packing", jobs) as f:
        positions, axes = f["packing/positions"][()], f["packing/axes"][()]
        box, diameters, lengths = f["packing/box"][()], f["packing/diameters"][()], f["packing/lengths"][()]
        z = f["results"].attrs["contact_number"]
    assert len(rods) == len(positions)
    # an unsheared packing: a rectangular cell, the positions those of the job file moved by half the box
    assert np.allclose(rods.cell[:], np.diag(box))
    shifted = np.mod(rods.positions + box / 2, box)
    assert np.allclose(np.mod(shifted - positions + box / 2, box) - box / 2, 0, atol=1e-12)
    assert np.array_equal(rods.arrays["axis"], axes)
    # OVITO's (x, y, z, w) quaternions turn z onto the axes; the shape is radius, radius, length
    q = rods.arrays["orientation"]
    assert np.allclose(axis_of(q[:, [3, 0, 1, 2]]), axes, atol=1e-12)
    assert np.allclose(rods.arrays["aspherical_shape"], np.stack([diameters / 2, diameters / 2, lengths], axis=1))
    # the contact network: z = 2 N_c / N, forces along and across the normals, pairs in canonical order
    assert 2 * len(contacts) / len(rods) == pytest.approx(z)
    i, j = contacts.arrays["i"], contacts.arrays["j"]
    assert np.all(i < j)
    n, fn, ft = contacts.arrays["normal"], contacts.arrays["normal_force"], contacts.arrays["tangential_force"]
    assert np.allclose(np.einsum("ij,ij->i", ft, n), 0, atol=1e-12)
    # the elastic law of a relaxed packing: F_n = k_n delta along the normal, but for nearly parallel rods
    # (the gradient of the regularised distance, docs/model-notes.md)
    exact = np.linalg.norm(np.cross(fn, n), axis=1) < 1e-12 * np.linalg.norm(fn, axis=1)
    assert exact.mean() > 0.8
    assert np.allclose(np.linalg.norm(fn[exact], axis=1), contacts.arrays["overlap"][exact], rtol=1e-9)


def test_the_sheared_cell_is_tilted_by_the_lees_edwards_offset(exported):
    ase_io = pytest.importorskip("ase.io", reason="ase is not installed (pip install ase)")
    store, jobs = exported
    rods = ase_io.read(store / "export" / f"{jobs['ramp_name']}.xyz")
    strain = rods.info["strain"]
    assert strain == pytest.approx(0.3, rel=1e-3)  # the last sample of the schedule
    lx, ly = rods.cell[0, 0], rods.cell[1, 1]
    tilt = rods.cell[1, 0]
    offset = np.mod(strain * ly, lx)
    assert min(abs(tilt - offset), abs(tilt - offset + lx)) < 1e-9 * lx
    assert abs(tilt) <= lx / 2


def test_a_sheared_snapshot_opens_in_the_readers(exported):
    ase_io = pytest.importorskip("ase.io", reason="ase is not installed (pip install ase)")
    hoomd = pytest.importorskip("gsd.hoomd", reason="gsd is not installed (pip install gsd)")
    store, jobs = exported
    name = snapshot_name(store, jobs)
    with job_file(store, "ramp", jobs) as f:
        g = f["snapshots/1"]
        assert g.attrs["requested_strain"] == 0.1
        strain, offset, box = g.attrs["strain"], g.attrs["shear_offset"], g["box"][()]
        positions, axes, pairs = g["positions"][()], g["axes"][()], g["contacts/pairs"][()]
        normal_forces = g["contacts/normal_forces"][()]
        # the snapshot stands on a sample: its strain is one of the series'
        assert strain in f["series/strain"][()]
    rods = ase_io.read(store / "export" / f"{name}.xyz")
    contacts = ase_io.read(store / "export" / f"{name}.contacts.xyz")
    assert rods.info["strain"] == strain
    assert np.array_equal(rods.arrays["axis"], axes)
    # the cell is tilted by the snapshot's Lees-Edwards offset, taken into [-Lx/2, Lx/2)
    tilt = rods.cell[1, 0]
    assert min(abs(tilt - offset), abs(tilt - offset + box[0])) < 1e-9 * box[0]
    # the same rods as the job file's, up to the periodic images of the tilted cell: compare the y and z
    # images (a shift in x by whole box lengths and the tilt)
    d = rods.positions + box / 2 - positions
    assert np.allclose(d[:, 2] - box[2] * np.round(d[:, 2] / box[2]), 0, atol=1e-9)
    assert np.array_equal(np.stack([contacts.arrays["i"], contacts.arrays["j"]], axis=1), pairs)
    assert np.array_equal(contacts.arrays["normal_force"], normal_forces)
    with hoomd.open(store / "export" / f"{name}.gsd", "r") as t:
        frame = t[0]
    assert frame.particles.N == len(positions)
    assert frame.bonds.N == len(pairs)
    assert np.array_equal(frame.bonds.group, pairs)
    assert frame.log["strain"][0] == strain
    lx, ly, lz, xy, xz, yz = frame.configuration.box
    assert xy * ly == pytest.approx(tilt, abs=1e-5)


def test_gsd_reads_spherocylinders_and_the_contact_bonds(exported):
    hoomd = pytest.importorskip("gsd.hoomd", reason="gsd is not installed (pip install gsd)")
    ase_io = pytest.importorskip("ase.io", reason="ase is not installed (pip install ase)")
    store, jobs = exported
    for kind in ["packing", "ramp"]:
        with hoomd.open(store / "export" / f"{jobs[kind + '_name']}.gsd", "r") as t:
            frame = t[0]
        rods = ase_io.read(store / "export" / f"{jobs[kind + '_name']}.xyz")
        contacts = ase_io.read(store / "export" / f"{jobs[kind + '_name']}.contacts.xyz")
        assert frame.particles.N == len(rods)
        assert np.allclose(frame.particles.position, rods.positions, atol=1e-5)
        assert np.allclose(axis_of(frame.particles.orientation.astype(float)), rods.arrays["axis"], atol=1e-6)
        lx, ly, lz, xy, xz, yz = frame.configuration.box
        assert np.allclose([lx, ly, lz, xy * ly], [rods.cell[0, 0], rods.cell[1, 1], rods.cell[2, 2], rods.cell[1, 0]], rtol=1e-6, atol=1e-5)
        for name, shape in zip(frame.particles.types, frame.particles.type_shapes):
            assert shape["type"] == "ConvexPolyhedron" and len(shape["vertices"]) == 2
            d = float(name[1:])
            assert shape["rounding_radius"] == pytest.approx(d / 2)
        assert frame.bonds.N == len(contacts)
        assert np.array_equal(frame.bonds.group, np.stack([contacts.arrays["i"], contacts.arrays["j"]], axis=1))
        assert np.array_equal(frame.log["bonds/normal_force"], contacts.arrays["normal_force"])
        assert frame.log["strain"][0] == rods.info["strain"]


def test_ovito_opens_both_formats(exported):
    try:
        from ovito.io import import_file
    except Exception as e:  # ovito needs its Qt libraries as well
        pytest.skip(f"ovito cannot be imported here ({e}); pip install ovito")
    store, jobs = exported
    ramp = jobs["ramp_name"]
    xyz = import_file(str(store / "export" / f"{ramp}.xyz")).compute()
    gsd = import_file(str(store / "export" / f"{ramp}.gsd")).compute()
    for data in (xyz, gsd):
        assert data.particles.count == 150
        assert "Orientation" in data.particles
    assert "Aspherical Shape" in xyz.particles
    # the same tilted cell, and the contact network as OVITO bonds
    assert np.allclose(xyz.cell[:, :3], gsd.cell[:, :3], atol=1e-5)
    assert xyz.cell[0, 1] != 0
    contacts = import_file(str(store / "export" / f"{ramp}.contacts.xyz")).compute()
    assert gsd.particles.bonds.count == contacts.particles.count
    assert "normal_force" in gsd.particles.bonds
    # OVITO's spherocylinder for each type, from type_shapes
    types = gsd.particles.particle_types.types
    assert len(types) == 2 and all(t.shape is not None for t in types)


def test_a_strain_not_kept_is_refused_naming_the_strains_kept(exported):
    """`--strain` between the kept states (1e-2, 0.1 and the end at 0.3): refused in one line that names them."""
    store, jobs = exported
    run = subprocess.run(
        [RODPACK, "export", str(store / "jobs" / f"{jobs['ramp']}.h5"), "--strain", "0.05"], capture_output=True, text=True
    )
    assert run.returncode != 0
    message = run.stderr.strip().splitlines()[-1]
    assert "keeps no configuration within 5% of strain 0.05" in message and "  " not in message, message
    # the two snapshots and the end, each on its sample step (within half a step of 1e-2, 0.1 and 0.3)
    kept = [float(g) for g in message.split("it keeps strains ")[1].split(" (")[0].split(", ")]
    assert np.allclose(kept, [1e-2, 0.1, 0.3], rtol=1e-2), message
