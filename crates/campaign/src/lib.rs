//! # rodpack-campaign
//!
//! Campaign files and the jobs they expand to: the YAML spec with its JSON Schema ([`spec`], its grid values
//! [`grid`], and the protocol kinds [`kinds`], each one definition of its block, job and parameters: [`kind`]), reading and
//! checking a file with errors that name the file, line, column and key ([`load`]), grid expansion (a block's settings as axes, multiplied or paired: [`axes`]) and job
//! identity ([`jobs`]), each job's parameters as the protocol's typed spec ([`job_spec`]), the plan a user
//! reviews before running ([`plan`], with the machine's speed kept by [`calibration`]), the HDF5 store written in whole generations ([`store`], the crate `rodpack-store`, layout in
//! `schemas/results.md`), the runner with workers, shards, checkpoints, resume, progress and per-job logs
//! on the chosen backend ([`run`]; one job's run in `execute`, what it leaves in its file in `records`),
//! the claims that let runners share a store ([`claim`]), job ids as a user types them ([`ids`]), a job's configuration as files viewers open ([`export`]), a packing made elsewhere as a campaign's start ([`import`]), the status of every job ([`status`]), the report
//! of accuracy against cost ([`report`]), the Slurm array script whose tasks each run one shard
//! ([`slurm`]; `campaign slurm` from its checks to the submission in [`slurm::array`]), and the unit of
//! every parameter and result ([`units`]). A run returns what it did job by job ([`run::RunSummary`]), and
//! every record it writes names the runner (host, pid, Slurm task).
//!
//! ```
//! let text = "
//! name: demo
//! packing: { n: 150, alpha: 1.0, phi: 0.78, seed: [1, 2] }
//! law: { mu: [0.1, inf] }
//! protocols:
//!   - { kind: ramp, strain_rate: 1e-4, final_strain: 0.01 }
//! ";
//! let spec = rodpack_campaign::load::parse("demo.yaml", text).unwrap();
//! let jobs = rodpack_campaign::jobs::expand(&spec);
//! assert_eq!(jobs.len(), 2 + 2 * 2); // two packings, each sheared with two frictions
//! ```
//!
//! It knows nothing of kernels: it drives `rodpack-protocols`, which drive an engine backend.

pub mod axes;
pub mod calibration;
pub mod claim;
mod error;
mod execute;
pub mod export;
pub mod grid;
pub mod ids;
pub mod import;
pub mod job_spec;
pub mod jobs;
pub mod kept;
pub mod kind;
pub mod kinds;
pub mod load;
pub mod plan;
mod records;
pub mod report;
pub mod run;
pub mod slurm;
pub mod slurm_task;
pub mod spec;
pub mod status;

/// The HDF5 store (the crate `rodpack-store`), which the runner writes into and everything else reads.
pub use rodpack_store as store;
/// The unit of every parameter and result (in the store's crate, whose attributes carry them).
pub use rodpack_store::units;

/// The JSON Schema of the campaign file, as checked in at `schemas/campaign.schema.json`.
pub fn campaign_schema() -> String {
    let schema = schemars::schema_for!(spec::CampaignSpec);
    serde_json::to_string_pretty(&schema).expect("the schema serialises") + "\n"
}
