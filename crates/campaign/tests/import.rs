//! `packing: { from: FILE }`: a packing exported from one store (XYZ, GSD) or its job file, imported as
//! the start of another campaign; its hash in the job id; the errors of a file that does not fit.

use rodpack_campaign::export::{export_job, job_state, Format};
use rodpack_campaign::import::{self, ImportError, NotTheModel};
use rodpack_campaign::jobs::{expand, expansion, Job, JobKind};
use rodpack_campaign::load::{load, parse};
use rodpack_campaign::plan::plan;
use rodpack_campaign::run::run;
use rodpack_campaign::store::{Status, Store};
use rodpack_engine::prelude::*;
use rodpack_export::{xyz, Frame};
use rodpack_testkit::{campaign_file, on_cpu};
use std::path::{Path, PathBuf};

const RAMP: &str = "law: { mu: 0.5 }
protocols:
  - { kind: ramp, strain_rate: 1.0e-3, final_strain: 0.002, sampling: { smallest_strain: 1.0e-4, per_decade: 2, linear: 3 } }
";

fn source_campaign(tag: &str) -> PathBuf {
    campaign_file(
        tag,
        &format!("name: source\nstore: source\npacking: {{ n: 150, alpha: 1.0, phi: 0.76, seed: 1, fire_tolerance: 1.0e-8 }}\n{RAMP}"),
    )
}

/// A campaign file beside `beside` (in its folder) importing `from`, with more packing keys `extra`.
fn importing(beside: &Path, name: &str, from: &str, extra: &str) -> PathBuf {
    let file = beside.parent().unwrap().join(format!("{name}.yaml"));
    let text = format!("name: {name}\nstore: {name}\npacking: {{ from: {from}, fire_tolerance: 1.0e-8{extra} }}\n{RAMP}");
    std::fs::write(&file, text).unwrap();
    file
}

fn packing_of(jobs: &[Job]) -> &Job {
    jobs.iter().find(|j| j.kind() == JobKind::Packing).unwrap()
}

fn results(store: &Store, id: &str) -> std::collections::BTreeMap<String, f64> {
    store.read_results(id)
}

fn shear_stress(store: &Store, id: &str) -> Vec<f64> {
    let f = hdf5::File::open(store.job_path(id)).unwrap();
    f.dataset("series/shear_stress").unwrap().read_raw::<f64>().unwrap()
}

/// Largest distance between the centres of two configurations of one box (minimum image) and largest
/// difference of their axes.
fn distance(a: &Configuration, b: &Configuration) -> (f64, f64) {
    let mut dx: f64 = 0.0;
    let mut dn: f64 = 0.0;
    for k in 0..a.len() {
        dx = dx.max(a.bx.minimum_image(a.positions[k] - b.positions[k]).norm());
        dn = dn.max((a.axes[k] - b.axes[k]).norm());
    }
    (dx, dn)
}

/// Export a finished packing to XYZ and to GSD, import each and the job file itself in three campaigns,
/// and run their ramps. The job file gives the source's state to the bit (so its ramp is the source's to
/// the bit); the XYZ gives the positions to rounding (the centres are shifted into the centred cell and
/// back) and converges at once; the GSD's `float32` positions, orientations and box are relaxed back to
/// a packing of the same contacts and nearly the same pressure.
#[test]
fn an_exported_packing_imported_and_sheared_reproduces_its_source() {
    let source_file = source_campaign("import-round-trip");
    let source = load(&source_file).unwrap();
    let summary = run(&source, &on_cpu(), &|_, _| {}).unwrap();
    assert_eq!((summary.done.len(), summary.failed.len()), (2, 0), "{summary:?}");
    let source_jobs = expand(&source.spec);
    let packing = packing_of(&source_jobs);
    let source_store = Store::open(&source.store()).unwrap();
    let source_state = job_state(&source_store, &packing.id).unwrap();
    let source_results = results(&source_store, &packing.id);
    assert_eq!(source_results["jammed"], 1.0, "the source must be jammed for its ramp to run");
    let dir = source_file.parent().unwrap();
    let written = |format| export_job(&source_store, &packing.id, format, &dir.join("export"), None).unwrap()[0].clone();
    let name = |path: std::path::PathBuf| path.file_name().unwrap().to_string_lossy().to_string();
    let (xyz, gsd) = (name(written(Format::Xyz)), name(written(Format::Gsd)));
    // named by id, alpha and phi (a packing has no mu)
    assert_eq!(xyz, format!("{}.alpha-1.0.phi-0.76.xyz", packing.id));

    let ramp_of = |jobs: &[Job]| jobs.iter().find(|j| j.kind() == JobKind::Ramp).unwrap().id.clone();
    // a shear job's file is no packing to import
    let ramp_file = source_store.job_path(&ramp_of(&source_jobs));
    let refused = import::read(&ramp_file).unwrap_err();
    assert!(matches!(&refused, ImportError::NotAPacking { kind, .. } if kind == "ramp"), "{refused:?}");
    for (name, from) in [
        ("from-job", format!("source/jobs/{}.h5", packing.id)),
        ("from-xyz", format!("export/{xyz}")),
        ("from-gsd", format!("export/{gsd}")),
    ] {
        let c = load(&importing(&source_file, name, &from, "")).unwrap_or_else(|e| panic!("{name}: {e}"));
        let jobs = expand(&c.spec);
        let imported = packing_of(&jobs);
        // the keys left out are the file's, for analysis
        assert_eq!((imported.real("n"), imported.real("alpha")), (Some(150.0), Some(1.0)), "{name}");
        let phi = imported.real("phi").unwrap();
        let summary = run(&c, &on_cpu(), &|_, _| {}).unwrap();
        assert_eq!((summary.done.len(), summary.failed.len(), summary.skipped.len()), (2, 0, 0), "{name}: {summary:?}");
        let store = Store::open(&c.store()).unwrap();
        let state = job_state(&store, &imported.id).unwrap();
        let got = results(&store, &imported.id);
        let (dx, dn) = distance(&state.configuration, &source_state.configuration);
        let dp = (got["pressure"] - source_results["pressure"]).abs() / source_results["pressure"];
        eprintln!(
            "{name}: phi {phi:?}, FIRE iterations {}, max |dx| {dx:.2e}, max |dn| {dn:.2e}, z {} (source {}), pressure {:.6e} (source {:.6e}, relative {dp:.1e})",
            got["fire_iterations"], got["contact_number"], source_results["contact_number"], got["pressure"], source_results["pressure"]
        );
        assert_eq!(got["contact_number"], source_results["contact_number"], "{name}: the same contacts");
        // relaxed to the campaign's tolerance: force balanced, whatever the file's rounding
        let residual = store.read_job_data(&imported.id).unwrap().2.indicators["fire_residual"];
        assert!(got["fire_converged"] == 1.0 && residual < 1e-8, "{name}: residual {residual:e}");
        let f = hdf5::File::open(store.job_path(&imported.id)).unwrap();
        let recorded: hdf5::types::VarLenUnicode = f.attr("source").unwrap().read_scalar().unwrap();
        assert!(recorded.as_str().ends_with(&from), "{name}: the source path is recorded: {recorded}");
        match name {
            "from-job" => {
                assert_eq!(phi, 0.76);
                assert_eq!(got["fire_iterations"], 0.0, "a converged packing converges at once");
                assert_eq!(state.configuration, source_state.configuration, "the job file's state to the bit");
                assert_eq!(got["pressure"].to_bits(), source_results["pressure"].to_bits());
                let (a, b) = (shear_stress(&store, &ramp_of(&jobs)), shear_stress(&source_store, &ramp_of(&source_jobs)));
                assert!(a.len() > 3 && a.iter().zip(&b).all(|(x, y)| x.to_bits() == y.to_bits()), "the source's ramp to the bit");
            }
            "from-xyz" => {
                assert_eq!(phi, 0.76);
                assert_eq!(got["fire_iterations"], 0.0, "a converged packing converges at once");
                // the centres pass through the centred cell: a few ulps of the box edge (about 6)
                assert!(dx < 1e-14 && dn == 0.0, "{dx:e} {dn:e}");
                assert!(dp < 1e-12, "{dp:e}");
            }
            _ => {
                // float32: centres to about 3e-7 (half an ulp of 6), axes to about 1e-7, the box edge too; FIRE
                // brings the centres back to the source's minimum to about 1e-7
                assert!((phi - 0.76).abs() < 1e-6, "{phi}");
                assert!(dx < 1e-6 && dn < 1e-6, "{dx:e} {dn:e}");
                // the box edge's float32 rounding moves phi by about 2e-8 relative: the pressure, about 0.06
                // above jamming in phi, by about 2e-8 / 0.06 ~ 4e-7 relative, well within this
                assert!(dp < 1e-5, "{dp:e}");
            }
        }
        assert_eq!(store.read_status(&ramp_of(&jobs)).unwrap().0, Status::Done, "{name}: its ramp ran");
    }
}

/// A small XYZ file of 150 random rods of aspect ratio 1 at phi 0.6 (seed `seed`) in `dir`, as
/// `rodpack export` writes one.
fn random_xyz(dir: &Path, name: &str, seed: u64) -> PathBuf {
    let c = random_configuration(150, 1.0, 0.6, seed, DEFAULT_SKIN).unwrap();
    let state = CpuBackend::new(c, ContactParameters::elastic(), CpuOptions::default()).unwrap().export_state();
    let mut text = Vec::new();
    xyz::write_rods(&mut text, &Frame::of(&state), "").unwrap();
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path
}

fn folder(tag: &str) -> PathBuf {
    campaign_file(tag, "name: unused\npacking: { n: 150, alpha: 1.0, phi: 0.6, seed: 1 }\n").parent().unwrap().to_path_buf()
}

fn import_text(from: &str, extra: &str) -> String {
    format!("name: i\npacking: {{ from: {from}{extra} }}\n{RAMP}")
}

fn error_of(file: &Path, from: &str, extra: &str) -> String {
    parse(&file.display().to_string(), &import_text(from, extra)).unwrap_err().to_string()
}

#[test]
fn a_key_that_the_file_contradicts_is_named_with_both_values_and_the_fix() {
    let dir = folder("import-mismatch");
    random_xyz(&dir, "p.xyz", 1);
    let file = dir.join("i.yaml");
    let e = error_of(&file, "p.xyz", ", alpha: 5.0");
    assert!(e.contains("packing.alpha: the file has rods of aspect ratio 1.0, the campaign says 5.0: drop alpha or set it to 1.0"), "{e}");
    assert!(e.starts_with(&format!("{}:2:", file.display())), "at the packing's line: {e}");
    let e = error_of(&file, "p.xyz", ", n: 200");
    assert!(e.contains("packing.n: the file has 150 rods, the campaign says 200: drop n or set it to 150"), "{e}");
    let e = error_of(&file, "p.xyz", ", phi: 0.7");
    assert!(e.contains("packing.phi: the file's rods fill 0.6") && e.contains("drop phi or set it to 0.6"), "{e}");
    let e = error_of(&file, "p.xyz", ", alpha: [1.0, 2.0]");
    assert!(e.contains("packing.alpha: an imported packing has one aspect ratio"), "{e}");
    let e = error_of(&file, "p.xyz", ", seed: 3");
    assert!(e.contains("packing.seed: an imported packing has no random start"), "{e}");
    // the keys that agree are accepted, and a grid without `from` still needs its keys
    let spec = parse(&file.display().to_string(), &import_text("p.xyz", ", n: 150, alpha: 1.0, phi: 0.6")).unwrap();
    assert_eq!(packing_of(&expand(&spec)).real("phi"), Some(0.6));
    let e = parse("g.yaml", &format!("name: g\npacking: {{ n: 150, alpha: 1.0, phi: 0.6 }}\n{RAMP}")).unwrap_err().to_string();
    assert!(
        e.contains("packing: a grid of packings needs n, alpha, seed, and phi or pressure as its target (seed missing), or `from: FILE`"),
        "{e}"
    );
}

#[test]
fn the_file_hash_is_the_identity_a_changed_file_a_new_job_a_moved_one_the_same() {
    let dir = folder("import-identity");
    random_xyz(&dir, "p.xyz", 1);
    let file = dir.join("i.yaml");
    let ids = |from: &str| {
        let spec = parse(&file.display().to_string(), &import_text(from, "")).unwrap();
        expand(&spec).into_iter().map(|j| (j.id, j.source)).collect::<Vec<_>>()
    };
    let first = ids("p.xyz");
    assert_eq!(first.len(), 2, "a packing and its ramp");
    assert_eq!(first, ids("p.xyz"), "the same file, the same jobs");
    // the same bytes elsewhere: the same ids, the new path
    std::fs::create_dir_all(dir.join("moved")).unwrap();
    std::fs::copy(dir.join("p.xyz"), dir.join("moved/q.xyz")).unwrap();
    let moved = ids("moved/q.xyz");
    assert_eq!(moved.iter().map(|j| &j.0).collect::<Vec<_>>(), first.iter().map(|j| &j.0).collect::<Vec<_>>());
    assert_eq!(moved[0].1.as_deref(), Some(dir.join("moved/q.xyz").as_path()));
    // other rods: other jobs, the ramp with them (its packing's id changed)
    random_xyz(&dir, "p.xyz", 2);
    let changed = ids("p.xyz");
    assert!(changed[0].0 != first[0].0 && changed[1].0 != first[1].0, "{changed:?} {first:?}");
    let spec = parse(&file.display().to_string(), &import_text("p.xyz", "")).unwrap();
    let packing = expand(&spec).remove(0);
    let sha = packing.parameters()["source_sha256"].plain();
    assert_eq!(sha.len(), 64);
    assert!(
        packing.canonical.contains(&format!("source_sha256=\"{sha}\"")) && !packing.canonical.contains("seed"),
        "{}",
        packing.canonical
    );
    // the plan shows the hash in short as a column and names the file
    let table = plan(&expansion(&spec), 1.0, &Default::default()).table();
    assert!(table.contains("source_sha256") && table.contains(&format!(" {}", &sha[..12])) && !table.contains(&sha), "{table}");
    let note =
        format!("note: packing: packing {} is imported from {} (SHA-256 {}...)", packing.id, dir.join("p.xyz").display(), &sha[..12]);
    assert!(table.contains(&note), "{table}");
}

/// A file changed between reading the campaign and running its packing: the job fails saying so (the
/// campaign read again has a new job for it).
#[test]
fn a_file_changed_after_loading_fails_its_job_saying_so() {
    let dir = folder("import-changed");
    random_xyz(&dir, "p.xyz", 1);
    let file = dir.join("i.yaml");
    std::fs::write(&file, format!("store: store\n{}", import_text("p.xyz", ""))).unwrap();
    let c = load(&file).unwrap();
    random_xyz(&dir, "p.xyz", 2);
    let summary = run(&c, &on_cpu(), &|_, _| {}).unwrap();
    assert_eq!((summary.done.len(), summary.failed.len()), (0, 2), "{summary:?}");
    let packing = packing_of(&expand(&c.spec)).id.clone();
    let (status, diagnosis) = Store::open(&c.store()).unwrap().read_status(&packing).unwrap();
    assert_eq!(status, Status::Failed, "{diagnosis}");
    // refused as changed: the file's hash now against the job's, which the diagnosis words
    let sha = packing_of(&expand(&c.spec)).parameters()["source_sha256"].plain();
    let refused = import::start_state(&dir.join("p.xyz"), &sha, 1.0, CpuOptions::default()).unwrap_err();
    let ImportError::Changed { path, sha256, expected } = &refused else { panic!("{refused:?}") };
    assert!(path.ends_with("p.xyz") && *expected == sha && *sha256 != sha && sha256.len() == 64, "{refused:?}");
    assert_eq!(diagnosis, refused.to_string());
    // status shows the hash in short among the packing's parameters
    let rows = rodpack_campaign::status::statuses(&c).unwrap();
    assert!(rows[0].columns.contains(&("source_sha256".to_string(), sha[..12].to_string())), "{:?}", rows[0].columns);
    assert_ne!(packing_of(&expand(&load(&file).unwrap().spec)).id, packing);
}

#[test]
fn a_missing_unreadable_or_sheared_file_is_refused_saying_why() {
    let dir = folder("import-refused");
    let file = dir.join("i.yaml");
    // what the file is refused for, as a value; the loader's message names the key and says it
    let refused = |name: &str| import::read(&dir.join(name)).err().unwrap_or_else(|| panic!("{name} is read"));
    assert!(matches!(refused("nowhere.xyz"), ImportError::Missing { ref path, .. } if path.ends_with("nowhere.xyz")));
    let e = error_of(&file, "nowhere.xyz", "");
    assert!(e.contains("packing.from: cannot read") && e.contains("nowhere.xyz"), "{e}");
    std::fs::write(dir.join("junk.xyz"), [0xffu8, 0xfe, 0x00, 0x01]).unwrap();
    assert!(matches!(refused("junk.xyz"), ImportError::UnknownFormat { .. }));
    let e = error_of(&file, "junk.xyz", "");
    assert!(e.contains("packing.from:") && e.contains("neither a job file (HDF5), a GSD file nor an extended XYZ text"), "{e}");
    std::fs::write(dir.join("short.xyz"), "150\nLattice=\"6 0 0 0 6 0 0 0 6\" Properties=pos:R:3\n1 2 3\n").unwrap();
    assert!(matches!(refused("short.xyz"), ImportError::Frame { error: rodpack_export::ExportError::Format(_), .. }));
    let e = error_of(&file, "short.xyz", "");
    assert!(e.contains("packing.from:") && e.contains("150 lines announced, 1 found"), "{e}");
    // an HDF5 file that is no job file of a store
    std::fs::write(dir.join("other.h5"), b"\x89HDF\r\n\x1a\nnot really").unwrap();
    assert!(matches!(refused("other.h5"), ImportError::JobFile { .. }));
    // a sheared frame: the strain and tilt of a snapshot
    let path = random_xyz(&dir, "sheared.xyz", 1);
    let mut c = rodpack_export::xyz::read_rods(&std::fs::read_to_string(&path).unwrap()).unwrap().configuration().unwrap();
    c.bx.strain = 0.01;
    let mut text = Vec::new();
    xyz::write_rods(&mut text, &Frame::of_configuration(&c), "").unwrap();
    std::fs::write(&path, text).unwrap();
    let sheared = refused("sheared.xyz");
    assert!(matches!(sheared, ImportError::Sheared { strain, .. } if strain == 0.01), "{sheared:?}");
    let e = error_of(&file, "sheared.xyz", "");
    assert!(e.contains("packing.from:") && e.contains("holds a sheared configuration (strain 0.01"), "{e}");
    // rods that are not the model's: one diameter 2
    let path = random_xyz(&dir, "odd.xyz", 1);
    let text = std::fs::read_to_string(&path).unwrap();
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    let k = (2..lines.len()).find(|&k| lines[k].starts_with("d1 ")).unwrap();
    lines[k] = lines[k].replacen("d1 ", "d2 ", 1).replace(" 0.5 0.5 1.0 0.5 ", " 1.0 1.0 1.0 1.0 ");
    std::fs::write(&path, lines.join("\n") + "\n").unwrap();
    let (_, odd) = import::read(&path).unwrap();
    assert_eq!(import::describe(odd.configuration()), Err(NotTheModel::Diameter { rod: k - 2, diameter: 2.0 }));
    let e = error_of(&file, "odd.xyz", "");
    assert!(e.contains(&format!("rod {} has diameter 2: the model's rods have diameters 1 and 1.4", k - 2)), "{e}");
}
