//! `rodpack export`: a job's configuration and contact network as files OVITO, ase and gsd open (the
//! formats: `docs/export.md`; the work: `rodpack_campaign::export`).

use anyhow::{bail, Result};
use clap::Args;
use rodpack_campaign::export::{export_job, jobs_at, Format};
use std::path::PathBuf;

#[derive(Args, Debug)]
pub struct ExportArgs {
    /// A job file (`<store>/jobs/<id>.h5`) or a store folder (every job in it that keeps a configuration).
    path: PathBuf,
    /// `xyz` (extended XYZ, with `<id>.contacts.xyz` beside it) or `gsd` (HOOMD schema, contacts as bonds).
    #[arg(long, default_value = "xyz")]
    format: String,
    /// Only these job ids (or unique beginnings of them), in a store.
    #[arg(long, value_delimiter = ',')]
    jobs: Vec<String>,
    /// The strain wanted: the kept configuration nearest it (a ramp's `snapshots`, or its last state),
    /// written as `<id>.strain-<gamma>.*`; refused, naming the strains kept, when none lies within 5%.
    #[arg(long)]
    strain: Option<f64>,
    /// Folder for the files (default: `<store>/export`).
    #[arg(long)]
    out: Option<PathBuf>,
}

pub fn run(a: ExportArgs) -> Result<()> {
    let format: Format = a.format.parse().map_err(anyhow::Error::msg)?;
    let (store, mut ids) = jobs_at(&a.path).map_err(anyhow::Error::msg)?;
    if !a.jobs.is_empty() {
        ids = rodpack_campaign::ids::resolve(&a.jobs, ids.iter().map(String::as_str))
            .map_err(|why| anyhow::anyhow!("--jobs {why} in {} (its ids: `ls {}`)", store.root.display(), store.jobs_dir().display()))?;
    }
    let out = a.out.unwrap_or_else(|| store.root.join("export"));
    let single = ids.len() == 1;
    let (mut written, mut skipped) = (0, Vec::new());
    for id in &ids {
        match export_job(&store, id, format, &out, a.strain) {
            Ok(files) => {
                for f in files {
                    println!("{}", f.display());
                }
                written += 1;
            }
            // one job asked for: its reason is the error; in a whole store, the others still go
            Err(e) if single => bail!(e),
            Err(e) => skipped.push(e),
        }
    }
    for e in &skipped {
        eprintln!("skipped: {e}");
    }
    if written == 0 {
        bail!("nothing exported from {}", a.path.display());
    }
    Ok(())
}
