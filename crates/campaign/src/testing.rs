//! Support for tests that run campaigns (this crate's and the binary's): a campaign file in a fresh
//! temporary folder of its own, and run options pinned to the CPU backend, so that what a test checks does
//! not change with the adapters of the machine it runs on.

use crate::run::RunOptions;
use rodpack_engine::select::BackendChoice;
use std::path::{Path, PathBuf};

/// `text` written as `campaign.yaml` in the folder `rodpack-<tag>-<pid>` of the temporary folder, emptied
/// first (so a test's reruns start clean and test binaries running at once never share one); returns the
/// file's path. A store given as `store: store` lands beside the file.
pub fn campaign_file(tag: &str, text: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("rodpack-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap_or_else(|e| panic!("{}: {e}", dir.display()));
    let file = dir.join("campaign.yaml");
    std::fs::write(&file, text).unwrap_or_else(|e| panic!("{}: {e}", file.display()));
    file
}

/// The default run options on the CPU backend.
pub fn on_cpu() -> RunOptions {
    RunOptions { backend: BackendChoice::Cpu, ..Default::default() }
}

/// The job files (`STORE/jobs/*.h5`) of a store, sorted: what tests compare between two stores.
pub fn job_files(store: &Path) -> Vec<PathBuf> {
    let dir = store.join("jobs");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "h5"))
        .collect();
    files.sort();
    files
}
