//! The index of a store, written from the runner's table.

use rodpack_campaign::store::{short_hash, IndexRow, IndexTable, Status, Store};
use std::collections::BTreeMap;

/// The index is written from the table, not from the job files: a row updated in memory is what
/// `campaign.h5` says, in the layout h5py readers use.
#[test]
fn the_index_writes_the_rows_it_holds() {
    let file = rodpack_testkit::campaign_file(
        "index-table",
        "name: t\nstore: store\npacking: { n: 150, alpha: 1.0, phi: 0.76, seed: [1, 2] }\nlaw: { mu: 0.5 }\n\
         protocols:\n  - { kind: ramp, strain_rate: 1e-3, final_strain: 0.01 }\n",
    );
    let campaign = rodpack_campaign::load::load(&file).unwrap();
    let jobs = rodpack_campaign::jobs::expand(&campaign.spec);
    let store = Store::open(&campaign.store()).unwrap();
    let entries: Vec<_> = jobs.iter().map(|j| j.entry()).collect();
    let mut table = IndexTable::read(&store, &entries);
    assert!(table.rows().all(|(_, r)| r.status == Status::Pending && r.results.is_empty()));
    table.update(
        &jobs[2].id,
        IndexRow { status: Status::Done, results: BTreeMap::from([("modulus".to_string(), 2.5)]), warnings: "a bound\nanother".into() },
    );
    table.update(&jobs[3].id, IndexRow { status: Status::Failed, ..Default::default() });
    store.write_index("t", &campaign.text, &table).unwrap();
    let f = hdf5::File::open(store.root.join("campaign.h5")).unwrap();
    let strings = |name: &str| -> Vec<String> {
        let v: Vec<hdf5::types::VarLenUnicode> = f.dataset(name).unwrap().read_raw().unwrap();
        v.iter().map(|s| s.as_str().to_string()).collect()
    };
    assert_eq!(strings("index/id"), jobs.iter().map(|j| j.id.clone()).collect::<Vec<_>>());
    assert_eq!(strings("index/status"), ["pending", "pending", "done", "failed"]);
    assert_eq!(strings("index/depends_on")[2], jobs[0].id);
    let modulus: Vec<f64> = f.dataset("index/result_modulus").unwrap().read_raw().unwrap();
    assert!(modulus[2] == 2.5 && modulus.iter().enumerate().all(|(k, m)| k == 2 || m.is_nan()), "{modulus:?}");
    assert_eq!(strings("index/warnings"), ["", "", "a bound\nanother", ""]);
    let units = |name: &str| -> String {
        let u: hdf5::types::VarLenUnicode = f.dataset(name).unwrap().attr("units").unwrap().read_scalar().unwrap();
        u.as_str().to_string()
    };
    assert_eq!((units("index/phi"), units("index/result_modulus"), units("index/c_t")), ("1".into(), "k_n/d".into(), "sqrt(m k_n)".into()));
    let seed: Vec<f64> = f.dataset("index/seed").unwrap().read_raw().unwrap();
    assert_eq!(&seed[..2], [1.0, 2.0]);
    assert!(f.dataset("index/packing").is_err() && f.dataset("index/precision").is_err(), "text parameters have no column");
    let hash: hdf5::types::VarLenUnicode = f.attr("spec_hash").unwrap().read_scalar().unwrap();
    assert_eq!(hash.as_str(), short_hash(&campaign.text));
    assert_eq!(f.group("jobs").unwrap().member_names().unwrap().len(), 4);
}
