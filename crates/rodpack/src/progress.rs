//! What a user sees of running jobs: bars on a terminal, log lines elsewhere.

use rodpack_campaign::run::ProgressSink;
use rodpack_protocols::record::Progress;
use std::time::Instant;

/// Progress of running jobs: a bar per job on a terminal (samples, strain, steps per second, ETA);
/// elsewhere a log line per job at most every 30 s.
pub fn sink(total_jobs: usize) -> ProgressSink {
    use indicatif::{MultiProgress, ProgressBar, ProgressStyle};
    use std::collections::HashMap;
    use std::sync::{Arc, Mutex};
    if std::io::IsTerminal::is_terminal(&std::io::stderr()) {
        let multi = MultiProgress::new();
        let campaign = multi.add(ProgressBar::new(total_jobs as u64));
        campaign.set_style(
            ProgressStyle::with_template("{prefix:28} [{bar:30}] {pos}/{len} jobs finished here, {elapsed}")
                .expect("a valid template")
                .progress_chars("=> "),
        );
        campaign.set_prefix("campaign");
        let bars: Mutex<HashMap<String, ProgressBar>> = Mutex::new(HashMap::new());
        let style = ProgressStyle::with_template("{prefix:28} [{bar:30}] {pos}/{len} {msg} ETA {eta}")
            .expect("a valid template")
            .progress_chars("=> ");
        // a count without a known end (a frictional preparation's rescales): no bar, no ETA
        let open = ProgressStyle::with_template("{prefix:28} {spinner} {pos} {msg}").expect("a valid template");
        Arc::new(move |job| {
            let mut bars = bars.lock().unwrap();
            let Some(p) = &job.now else {
                if let Some(bar) = bars.remove(&job.id) {
                    bar.finish_and_clear();
                }
                campaign.inc(1);
                return;
            };
            let bar = bars.entry(job.id.clone()).or_insert_with(|| {
                let bar = multi.add(ProgressBar::new(p.samples_total as u64));
                bar.set_style(style.clone());
                bar.set_prefix(format!("{} {}", job.kind, job.id));
                bar
            });
            bar.set_style(if p.samples_total > 0 { style.clone() } else { open.clone() });
            bar.set_length(p.samples_total as u64);
            bar.set_position(p.samples_done as u64);
            bar.set_message(format!("{}s, {}", unit(p), state(p)));
        })
    } else {
        let last: Mutex<HashMap<String, Instant>> = Mutex::new(HashMap::new());
        Arc::new(move |job| {
            let Some(p) = &job.now else { return };
            let mut last = last.lock().unwrap();
            let due = last.get(&job.id).is_none_or(|t| t.elapsed().as_secs_f64() >= 30.0) || p.samples_done == p.samples_total;
            if due {
                last.insert(job.id.clone(), Instant::now());
                // a total of 0: not known ahead (a frictional preparation's rescales)
                let total = if p.samples_total > 0 { format!("/{}", p.samples_total) } else { String::new() };
                tracing::info!("{} {}: {} {}{total}, {}", job.kind, job.id, unit(p), p.samples_done, state(p));
            }
        })
    }
}

/// What a job counts: samples, or FIRE iterations while a packing is relaxed (out of its most).
fn unit(p: &Progress) -> &'static str {
    if p.minimisation.is_some() {
        "FIRE iteration"
    } else {
        "sample"
    }
}

/// Where a job stands: for a packing, FIRE's largest force and torque against the tolerance and the
/// energy; for a shear job, the strain and the speed.
fn state(p: &Progress) -> String {
    match &p.minimisation {
        Some(m) => format!(
            "force {:.2e}, torque/(l/2) {:.2e} (tolerance {:.0e}), energy {:.4e}",
            m.max_force, m.max_torque_over_half_length, m.force_tolerance, m.energy
        ),
        None => format!("strain {:.3e}, {:.0} steps/s", p.strain, p.steps_per_second),
    }
}
