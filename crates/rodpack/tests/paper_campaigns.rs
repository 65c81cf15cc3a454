//! The paper's campaigns (campaigns/paper/) plan: they parse, expand into every kind of job the figures
//! need, and cover the paper's ranges. They are written in the campaign syntax of issue 10 (lists of
//! packing grids, `n: auto`, a law per protocol block).

use rodpack_campaign::calibration::CALIBRATION_VAR;
use rodpack_testkit::PINNED_CALIBRATION;
use std::path::Path;
use std::process::Command;

/// `rodpack campaign plan --json` of one paper campaign, parsed.
fn plan(name: &str) -> serde_json::Value {
    let file = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../campaigns/paper").join(format!("{name}.yaml"));
    let out = Command::new(env!("CARGO_BIN_EXE_rodpack"))
        .args(["campaign", "plan", "--json"])
        .arg(&file)
        .env("RUST_LOG", "warn")
        .env(CALIBRATION_VAR, PINNED_CALIBRATION)
        .output()
        .expect("rodpack runs");
    assert!(out.status.success(), "plan of {}: {}", file.display(), String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&out.stdout).expect("the plan is JSON")
}

/// The values a parameter takes among the planned jobs of one kind.
fn values(plan: &serde_json::Value, kind: &str, key: &str) -> Vec<f64> {
    let mut v: Vec<f64> =
        plan["jobs"].as_array().unwrap().iter().filter(|j| j["kind"] == kind).filter_map(|j| j["parameters"][key].as_f64()).collect();
    v.sort_by(f64::total_cmp);
    v.dedup();
    v
}

#[test]
fn the_paper_campaigns_plan_with_every_kind_of_job_over_the_papers_ranges() {
    for (name, alpha_max, slowest_rate, mu_min) in [("workstation", 20.0, 5e-7, 1e-5), ("full", 40.0, 1e-8, 1e-7)] {
        let p = plan(name);
        for kind in ["packing", "ramp", "oscillate", "quasistatic"] {
            assert!(p["jobs"].as_array().unwrap().iter().any(|j| j["kind"] == kind), "{name}: no {kind} job");
        }
        assert_eq!(values(&p, "packing", "alpha").last(), Some(&alpha_max), "{name}");
        assert_eq!(values(&p, "ramp", "strain_rate").first(), Some(&slowest_rate), "{name}");
        let mu = values(&p, "ramp", "mu");
        assert_eq!(mu.first(), Some(&0.0), "{name}: the viscous sweep at mu = 0");
        assert_eq!(mu[1], mu_min, "{name}");
        assert_eq!(mu.last(), Some(&10.0), "{name}: the paper's infinite friction");
        let c_t = values(&p, "ramp", "c_t");
        assert!(c_t.first() == Some(&0.05) && c_t.last() == Some(&2.0), "{name}: c_t/c_n = 0.1 ... 4, got {c_t:?}");
        assert_eq!(values(&p, "oscillate", "amplitude"), [1e-4], "{name}");
        assert!(p["total_seconds"].as_f64().unwrap() > 0.0, "{name}: a cost");
        // the cost per grid and block adds up to the total
        let blocks = p["blocks"].as_array().unwrap();
        let sum = |key: &str| blocks.iter().map(|b| b[key].as_u64().unwrap()).sum::<u64>();
        assert_eq!(sum("jobs"), p["jobs"].as_array().unwrap().len() as u64, "{name}");
        assert_eq!(sum("estimated_particle_steps"), p["total_particle_steps"].as_u64().unwrap(), "{name}");
    }
}

/// full.yaml's friction and viscous sweeps run from one packing per alpha (`packings:`), its other blocks
/// from all 32.
#[test]
fn the_full_campaigns_sweeps_run_from_one_packing_per_alpha() {
    let p = plan("full");
    let jobs: Vec<u64> = p["blocks"].as_array().unwrap().iter().map(|b| b["jobs"].as_u64().unwrap()).collect();
    // 4 grids of 8 packings; quasistatic, moduli ramps at two rates, friction sweep (8 mu), the cycle,
    // viscous sweep (6 c_t x 3 rates)
    assert_eq!(jobs, [8, 8, 8, 8, 32, 32 * 2, 4 * 8, 32, 4 * 18]);
    let packing_of = |id: &str| p["jobs"].as_array().unwrap().iter().find(|j| j["id"] == id).unwrap()["parameters"].clone();
    let mut swept: Vec<(f64, f64, u64)> = p["jobs"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|j| j["kind"] == "ramp" && j["parameters"]["mu"].as_f64() == Some(1e-7))
        .map(|j| {
            let q = packing_of(j["depends_on"].as_str().unwrap());
            (q["alpha"].as_f64().unwrap(), q["phi"].as_f64().unwrap(), q["seed"].as_u64().unwrap())
        })
        .collect();
    swept.sort_by(|a, b| a.partial_cmp(b).unwrap());
    assert_eq!(swept, [(5.0, 0.57, 1), (10.0, 0.42, 1), (20.0, 0.23, 1), (40.0, 0.11, 1)]);
}

/// frictional-packings.yaml (issue 25): 40 packings of the frictional preparation, mu 0 and 1e-3 ... 1 at
/// two pressures, alpha 10 and 20; g_inf at mu = 10 on every one, g_0 on the 20 of seed 1, and each packing
/// jammed with friction sheared at its own preparation mu (8 a mu).
#[test]
fn the_frictional_packings_campaign_jams_with_five_mu_and_shears_every_packing_at_mu_10() {
    let p = plan("frictional-packings");
    let jobs: Vec<u64> = p["blocks"].as_array().unwrap().iter().map(|b| b["jobs"].as_u64().unwrap()).collect();
    assert_eq!(jobs, [10, 10, 10, 10, 40, 20, 8, 8, 8, 8]);
    let by_id: std::collections::HashMap<&str, &serde_json::Value> =
        p["jobs"].as_array().unwrap().iter().map(|j| (j["id"].as_str().unwrap(), j)).collect();
    let own = p["jobs"].as_array().unwrap().iter().filter(|j| {
        let mu = j["parameters"]["mu"].as_f64();
        j["kind"] == "quasistatic" && mu.is_some_and(|m| m < 10.0)
    });
    for j in own {
        let packing = by_id[j["depends_on"].as_str().unwrap()];
        assert_eq!(j["parameters"]["mu"], packing["parameters"]["preparation_mu"], "sheared at its own friction");
    }
    assert_eq!(values(&p, "packing", "preparation_mu"), [0.0, 1e-3, 1e-2, 0.1, 1.0]);
    assert_eq!(values(&p, "packing", "pressure_target"), [1e-4, 1e-3]);
    let g_inf = p["jobs"].as_array().unwrap().iter().filter(|j| j["kind"] == "quasistatic" && j["parameters"]["mu"].as_f64() == Some(10.0));
    assert_eq!(g_inf.count(), 40);
    assert!(p["total_seconds"].as_f64().unwrap() > 0.0);
}
