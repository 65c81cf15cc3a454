"""`rodpack.open` on a real store: one typed row per job with its packing joined, series, packing arrays."""
import math
import shutil

import h5py
import numpy as np
import pandas as pd
import pytest
from conftest import make_store, rodpack

import rodpack as rp


@pytest.fixture(scope="module")
def campaign(store):
    return rp.open(store)


def test_one_row_per_job_in_plan_order(campaign, store):
    with h5py.File(store / "campaign.h5", "r") as f:
        ids = list(f["index/id"].asstr()[()])
        kinds = list(f["index/kind"].asstr()[()])
    assert list(campaign.jobs["id"]) == ids and list(campaign.jobs["kind"]) == kinds
    assert sorted(set(kinds)) == ["oscillate", "packing", "quasistatic", "ramp"]
    assert (campaign.jobs["status"] == "done").all()
    assert campaign.name == "analyst" and "analyst" in campaign.spec
    assert rp.open(store / "campaign.h5").jobs.equals(campaign.jobs)


def test_every_attribute_of_every_job_file_is_a_column(campaign, store):
    """Read independently with h5py: each parameter, result, cost and indicator is in the row, by the
    naming rules of rodpack.store, with the same value."""
    jobs = campaign.jobs.set_index("id")
    with h5py.File(store / "campaign.h5", "r") as f:
        for ident in jobs.index:
            g = f["jobs"][ident]
            row = jobs.loc[ident]
            params = dict(g["parameters"].attrs)
            for group, prefix in (("parameters", ""), ("results", ""), ("cost", "cost_"), ("indicators", "indicator_")):
                for name, value in g[group].attrs.items():
                    col = "warnings" if name == "warnings" else prefix + name
                    if group == "results" and name in params:
                        col = "result_" + name
                    got = row[col]
                    if isinstance(value, str):
                        assert got == value, (ident, col)
                    elif math.isnan(value):
                        assert pd.isna(got), (ident, col)
                    else:
                        assert float(got) == float(value), (ident, col, got, value)


def test_the_index_results_agree_with_the_rows(campaign, store):
    with h5py.File(store / "campaign.h5", "r") as f:
        for name in f["index"]:
            if name.startswith("result_"):
                stored = f["index"][name][()]
                column = campaign.jobs[name[len("result_"):]].astype(float).to_numpy()
                np.testing.assert_array_equal(column, stored, err_msg=name)


def test_shear_rows_carry_their_packing(campaign):
    jobs = campaign.jobs
    packings = jobs[jobs["kind"] == "packing"].set_index("id")
    shear = jobs[jobs["kind"] != "packing"]
    assert len(shear) == 10
    for _, r in shear.iterrows():
        p = packings.loc[r["packing"]]
        for name in ("alpha", "phi", "n", "seed", "fire_tolerance" if r["kind"] != "quasistatic" else "packing_fire_tolerance"):
            assert r[name] == p[name.removeprefix("packing_")], name
        assert r["packing_contact_number"] == p["contact_number"] and r["packing_jammed"] == p["jammed"]
        assert r["packing_precision"] == p["precision"] == r["precision"] == "f64"
    # selection by physics, as the package promises
    one = jobs.query("kind == 'ramp' and mu == 10 and alpha == 1 and phi == 0.76")
    assert len(one) == 1 and one["modulus"].iloc[0] > 0
    assert len(jobs.query("kind == 'ramp' and mu == inf")) == 0


def test_columns_are_typed(campaign):
    j = campaign.jobs
    assert j["n"].dtype == np.int64 and j["seed"].dtype == np.int64  # every row has them (joined)
    assert str(j["per_decade"].dtype) == "Int64" and j.loc[j["kind"] == "ramp", "per_decade"].eq(4).all()
    assert str(j["cycles"].dtype) == "Int64" and j["cycles"].isna().sum() == len(j) - 4
    assert j["cost_steps"].dtype == np.int64 and j["cost_threads"].dtype == np.int64
    assert str(j["rattlers"].dtype) == "Int64" and str(j["packing_rattlers"].dtype) == "Int64"
    packings = j[j["kind"] == "packing"]
    assert packings["jammed"].map(type).eq(bool).all() and packings["jammed"].all()
    assert str(j["all_converged"].dtype) == "boolean"
    for name in ("id", "kind", "status", "packing", "cost_backend", "warnings"):
        assert all(isinstance(v, str) for v in j[name].dropna()), name
    assert j["mu"].dtype == float and j["modulus"].dtype == float
    assert isinstance(j["n"].iloc[0], (int, np.integer))


def test_the_store_writes_integer_parameters_as_integers(campaign, store):
    """The writer's side of the typing: `Value::Int` parameters are i64 attributes, numbers f64."""
    packing = campaign.jobs[campaign.jobs["kind"] == "packing"]["id"].iloc[0]
    with h5py.File(store / "jobs" / f"{packing}.h5", "r") as f:
        attrs = f["parameters"].attrs
        assert attrs["n"].dtype.kind == "i" and attrs["seed"].dtype.kind == "i"
        assert attrs["phi"].dtype.kind == "f" and isinstance(attrs["precision"], str)


def test_series_of_a_ramp_and_an_oscillation(campaign, store):
    ramp = campaign.jobs.query("kind == 'ramp' and mu == 10").iloc[0]
    s = campaign.series(ramp)
    with h5py.File(store / "jobs" / f"{ramp['id']}.h5", "r") as f:
        names = set(f["series"])
        np.testing.assert_array_equal(s["shear_stress"].to_numpy(), f["series/shear_stress"][()])
    assert set(s.columns) == names
    assert s.attrs["units"]["shear_stress"] == "k_n/d" and s.attrs["units"]["strain"] == "1"
    assert "sigma" in s.attrs["description"]["shear_stress"] and s.attrs["id"] == ramp["id"]
    assert s["sliding_contacts"].dtype == np.int64
    assert (np.diff(s["strain"]) > 0).all() and s["strain"].iloc[-1] == pytest.approx(1e-3, rel=1e-4)  # whole steps of gammadot dt
    assert campaign.series(ramp["id"]).equals(s) and campaign.series(campaign.jobs[campaign.jobs["id"] == ramp["id"]]).equals(s)
    osc = campaign.jobs.query("kind == 'oscillate'").iloc[0]
    cycles = campaign.cycles(osc)
    assert len(cycles) == 2 and set(cycles.columns) == {"cycle_storage_modulus", "cycle_loss_modulus", "cycle_loop_work", "cycle_dissipated"}
    assert len(campaign.series(osc)) == 32 and "cycle_loop_work" not in campaign.series(osc)
    with pytest.raises(rp.StoreError, match="no series"):
        campaign.series(ramp["packing"])


def test_packing_arrays(campaign):
    p_row = campaign.jobs.query("kind == 'packing' and phi == 0.76").iloc[0]
    p = campaign.packing(p_row)
    assert p.positions.shape == (150, 3) and p.axes.shape == (150, 3) and p.box.shape == (3,)
    np.testing.assert_allclose(np.linalg.norm(p.axes, axis=1), 1.0, rtol=1e-12)
    assert sorted(set(p.diameters)) == [1.0, 1.4] and (p.diameters == 1.4).sum() == 75
    np.testing.assert_allclose(p.lengths, p.diameters * 1.0)
    assert p.volume_fraction == pytest.approx(0.76, rel=1e-9)
    ramp = campaign.jobs.query("kind == 'ramp' and phi == 0.76").iloc[0]
    assert campaign.packing(ramp).id == p_row["id"]
    np.testing.assert_array_equal(campaign.packing(ramp).positions, p.positions)


def test_pending_jobs_have_rows_from_the_index(tmp_path):
    """A campaign run only in part: the jobs not run have no file; their rows come from the index, text
    parameters (box_rule) as text."""
    text = "name: part\nstore: store\npacking: { n: 150, alpha: 1.0, phi: 0.76, seed: [1, 2], fire_tolerance: 1.0e-6, box_rule: small_rods }\nlaw: { mu: 0.5 }\nprotocols:\n  - { kind: ramp, strain_rate: 1.0e-3, final_strain: 1.0e-3 }\n"
    (tmp_path / "campaign.yaml").write_text(text)
    plan = rodpack("campaign", "plan", tmp_path / "campaign.yaml", "--json").stdout
    import json

    first = [j for j in json.loads(plan)["jobs"] if j["kind"] == "packing"][0]["id"]
    store = make_store(tmp_path, text, "--jobs", first)
    j = rp.open(store).jobs
    assert list(j["status"]) == ["done", "pending", "pending", "pending"]
    assert list(j["kind"]) == ["packing", "packing", "ramp", "ramp"]
    assert list(j["seed"]) == [1, 2, 1, 2] and j["seed"].dtype == np.int64
    # the packings' box rule, on done and pending rows (a ramp's packing parameters carry the prefix)
    assert list(j["box_rule"][:2]) == ["small_rods", "small_rods"], j["box_rule"]
    with h5py.File(store / "campaign.h5") as f:
        assert list(f["index/box_rule"].asstr()[()]) == ["small_rods", "small_rods", "", ""]
    ramps = j[j["kind"] == "ramp"]
    assert ramps["mu"].eq(0.5).all() and ramps["packing"].notna().all()
    assert ramps["packing_contact_number"].isna().tolist() == [False, True]  # packing 1 is done, packing 2 is not
    with pytest.raises(rp.StoreError, match="pending"):
        rp.open(store).series(ramps.iloc[0])


def test_a_store_run_by_two_versions_of_a_file_gives_every_job_with_its_campaigns(tmp_path):
    """The file edited (one `mu` dropped) and run again on its store: `rodpack.open` still gives the dropped
    job's row, done, and the `campaigns` column (and `campaign=`) says which version asked for which job."""
    text = "name: edited\nstore: store\npacking: { n: 150, alpha: 1.0, phi: 0.76, seed: 1, fire_tolerance: 1.0e-8 }\nlaw: { mu: [0.1, 0.5] }\nprotocols:\n  - { kind: ramp, strain_rate: 1.0e-3, final_strain: 1.0e-3 }\n"
    store = make_store(tmp_path, text)
    edited = text.replace("mu: [0.1, 0.5]", "mu: 0.1")
    store = make_store(tmp_path, edited)
    c = rp.open(store)
    assert len(c.jobs) == 3 and (c.jobs["status"] == "done").all(), c.jobs[["id", "kind", "status"]]
    assert sorted(c.jobs["mu"].dropna()) == [0.1, 0.5]
    assert list(c.campaigns["name"]) == ["edited", "edited"] and set(c.campaigns["spec"]) == {text, edited}
    first, second = (c.campaigns.set_index("spec").loc[t, "spec_hash"] for t in (text, edited))
    dropped = c.jobs[c.jobs["mu"] == 0.5]
    assert list(dropped["campaigns"]) == [first]
    assert set(c.jobs[c.jobs["kind"] == "packing"]["campaigns"].iloc[0].split()) == {first, second}
    assert list(c.jobs[c.asked_by(second)]["mu"].dropna()) == [0.1]
    assert len(rp.open(store, campaign=first).jobs) == 3
    only = rp.open(store, campaign=second[:6]).jobs
    assert len(only) == 2 and 0.5 not in set(only["mu"].dropna())
    with pytest.raises(ValueError, match=first):
        rp.open(store, campaign="nosuchcampaign")


def test_an_unreadable_job_file_is_skipped_with_a_warning_and_the_repair(store, tmp_path):
    """`truncate -s 5000` on one job file: the store still opens, that row is `corrupt` with the index's
    parameters, and the warning names the file and the `campaign run` that repairs it."""
    copy = tmp_path / "store"
    shutil.copytree(store, copy)
    with h5py.File(copy / "campaign.h5", "r") as f:
        ids, kinds = list(f["index/id"].asstr()[()]), list(f["index/kind"].asstr()[()])
    bad = ids[kinds.index("ramp")]
    path = copy / "jobs" / f"{bad}.h5"
    with open(path, "r+b") as f:
        f.truncate(5000)
    with pytest.warns(UserWarning, match="campaign run") as caught:
        c = rp.open(copy)
    assert any(str(path) in str(w.message) for w in caught), [str(w.message) for w in caught]
    row = c.jobs.set_index("id").loc[bad]
    assert row["status"] == "corrupt" and str(path) in row["diagnosis"]
    assert row["mu"] in (0, 10) and not math.isnan(row["phi"])  # the index's parameters, and its packing's
    assert (c.jobs[c.jobs["id"] != bad]["status"] == "done").all()


def test_an_indicator_stored_under_its_old_name_reads_under_its_new_one(campaign, store, tmp_path):
    """A store written before `time_step_over_network_limit` had its name (stored as `time_step_over_limit`,
    the campaign key's name) reads as one written now: the same column, the same values, no old column."""
    copy = tmp_path / "store"
    shutil.copytree(store, copy)
    new, old = "time_step_over_network_limit", "time_step_over_limit"
    renamed = 0
    for path in (copy / "jobs").glob("*.h5"):
        with h5py.File(path, "r+") as f:
            indicators = f["indicators"].attrs
            if new in indicators:
                indicators[old] = indicators[new]
                del indicators[new]
                renamed += 1
    assert renamed > 0
    c = rp.open(copy)
    assert "indicator_" + old not in c.jobs.columns
    now, before = campaign.jobs.set_index("id")["indicator_" + new], c.jobs.set_index("id")["indicator_" + new]
    pd.testing.assert_series_equal(now, before)
    assert now.notna().any()


def test_a_job_file_under_another_jobs_name_is_not_taken_for_it(store, tmp_path):
    """Another job's file renamed to this job's id: not read as this job (whose parameters would be the
    other's), but set apart as corrupt, with a warning."""
    copy = tmp_path / "store"
    shutil.copytree(store, copy)
    with h5py.File(copy / "campaign.h5", "r") as f:
        ids, kinds = list(f["index/id"].asstr()[()]), list(f["index/kind"].asstr()[()])
    ramps = [i for i, k in zip(ids, kinds) if k == "ramp"]
    shutil.copy(copy / "jobs" / f"{ramps[1]}.h5", copy / "jobs" / f"{ramps[0]}.h5")
    with pytest.warns(UserWarning, match="renamed or copied"):
        c = rp.open(copy)
    rows = c.jobs.set_index("id")
    assert rows.loc[ramps[0], "status"] == "corrupt" and rows.loc[ramps[1], "status"] == "done"


def test_a_store_whose_first_job_still_runs_says_so(tmp_path):
    """Before the first job of a run ends there is no index yet, only jobs/ with a claim: the message says
    a run has begun, not to run `campaign run`."""
    (tmp_path / "jobs").mkdir()
    (tmp_path / "jobs" / "0123456789abcdef.claim").write_text("host 1 0 1\n")
    with pytest.raises(rp.StoreError, match="a run has begun") as e:
        rp.open(tmp_path)
    assert "rodpack campaign run" not in str(e.value)


def test_series_and_cycles_of_a_job_without_them_both_raise(campaign):
    packing = campaign.jobs.query("kind == 'packing'").iloc[0]
    ramp = campaign.jobs.query("kind == 'ramp'").iloc[0]
    with pytest.raises(rp.StoreError, match="no series"):
        campaign.series(packing)
    with pytest.raises(rp.StoreError, match="no cycles"):
        campaign.cycles(ramp)


def test_a_packing_prints_in_one_line(campaign):
    p = campaign.packing(campaign.jobs.query("kind == 'packing'").iloc[0])
    text = repr(p)
    assert "\n" not in text and len(text) < 200 and f"{p.n} rods" in text, text


def test_a_missing_store_is_named(tmp_path):
    with pytest.raises(rp.StoreError, match="no such store"):
        rp.open(tmp_path / "nowhere")
    (tmp_path / "empty").mkdir()
    with pytest.raises(rp.StoreError, match="campaign run"):
        rp.open(tmp_path / "empty")


def test_an_imported_packing_has_its_parameters_for_analysis(campaign, store, tmp_path):
    """A packing of the store exported to XYZ and imported (`packing: { from: FILE }`, n, alpha and phi left
    out): its row and its ramp's have the file's n, alpha and phi, typed, and its hash and path."""
    jobs = campaign.jobs
    source = jobs.query("kind == 'packing' and phi == 0.76").iloc[0]
    written = rodpack("export", store / "jobs" / f"{source['id']}.h5", "--format", "xyz", "--out", tmp_path / "export").stdout.split()
    # named by id, alpha and phi
    xyz = f"{source['id']}.alpha-1.0.phi-0.76.xyz"
    assert str(tmp_path / "export" / xyz) in written, written
    text = (
        f"name: imported\nstore: store\npacking: {{ from: export/{xyz}, fire_tolerance: 1.0e-8 }}\n"
        "law: { mu: 0.5 }\nprotocols:\n  - { kind: ramp, strain_rate: 1.0e-3, final_strain: 1.0e-3 }\n"
    )
    j = rp.open(make_store(tmp_path, text)).jobs
    assert list(j["kind"]) == ["packing", "ramp"] and list(j["status"]) == ["done", "done"]
    for _, r in j.iterrows():
        assert (r["n"], r["alpha"], r["phi"]) == (150, 1.0, 0.76)
        assert len(r["source_sha256"]) == 64
    assert j["n"].dtype == np.int64
    p = j.iloc[0]
    assert p["fire_iterations"] == 0 and p["contact_number"] == source["contact_number"] and p["pressure"] == source["pressure"]
    with h5py.File(tmp_path / "store" / "jobs" / f"{p['id']}.h5") as f:
        assert f.attrs["source"].endswith(f"export/{xyz}")
