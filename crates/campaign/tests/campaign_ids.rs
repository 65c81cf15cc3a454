//! Every job of the campaign files in `campaigns/` keeps its id: `campaign_ids.txt` beside this file lists
//! them as the string-keyed expansion made them before the job parameters were typed (`file id kind`,
//! in plan order). A change to how jobs are described or expanded must not rename a job, or every store
//! made with the file would recompute it. `campaigns/paper/full.yaml`'s lines are the 264 of its first
//! 992 that remain since its sweeps were attached to one packing per alpha (`packings:`), in the same
//! order and with the same ids. `campaigns/quickstart.yaml`'s four quasistatic runs were added after its
//! ten jobs, which kept their ids; `campaigns/paper/crossover.yaml`'s 12 jobs from `first_strain: 1e-10`
//! were added after its friction sweep (2026-12-24), the 170 before them keeping theirs, and renamed the
//! same day when they gained `relative_tolerance` (a new numerical rule: new jobs, the four run without
//! it stay in the store under their old ids); its 12 frictionless jobs from `1e-10` came last (the 182
//! before them keeping theirs), then the 18 of `mu` 1e-2 to 1 in the `1e-10` block (the 194 keeping theirs).
//! `campaigns/paper/frictional-packings.yaml`'s 32 jobs at each packing's own preparation `mu` came after
//! its 100 (2026-12-25), which kept theirs.

use rodpack_campaign::jobs::expand;
use rodpack_campaign::load::load;
use std::path::Path;

#[test]
fn every_job_of_the_campaign_files_keeps_its_id() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let listed = include_str!("campaign_ids.txt");
    let mut files: Vec<&str> = listed.lines().filter_map(|l| l.split_whitespace().next()).collect();
    files.dedup();
    assert!(files.len() >= 5, "the list covers the campaign files: {files:?}");
    for file in files {
        let want: Vec<String> = listed
            .lines()
            .filter(|l| l.split_whitespace().next() == Some(file))
            .map(|l| l.split_whitespace().skip(1).collect::<Vec<_>>().join(" "))
            .collect();
        let campaign = load(&root.join(file)).unwrap_or_else(|e| panic!("{file}: {e}"));
        let got: Vec<String> = expand(&campaign.spec).iter().map(|j| format!("{} {}", j.id, j.kind())).collect();
        assert_eq!(got, want, "{file}: the jobs and their ids");
    }
}
