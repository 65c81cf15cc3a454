//! What else ran on the machine during a benchmark.

use std::time::Instant;

/// CPU time that other processes used while a benchmark ran, from `/proc` (Linux; `None` elsewhere).
/// On a small machine a concurrent build or test run would otherwise silently slow the numbers down.
pub struct OtherLoad {
    start: Instant,
    busy: u64,
    own: u64,
}

impl OtherLoad {
    /// Clock ticks (USER_HZ, 100 per second on Linux) of all CPUs busy, and of this process.
    fn ticks() -> Option<(u64, u64)> {
        let stat = std::fs::read_to_string("/proc/stat").ok()?;
        let cpu: Vec<u64> = stat.lines().next()?.split_whitespace().skip(1).take(8).map(|v| v.parse().unwrap_or(0)).collect();
        let busy = cpu.iter().sum::<u64>() - cpu.get(3)? - cpu.get(4)?;
        let own = std::fs::read_to_string("/proc/self/stat").ok()?;
        let fields: Vec<u64> = own.rsplit_once(')')?.1.split_whitespace().skip(11).take(2).map(|v| v.parse().unwrap_or(0)).collect();
        Some((busy, fields.iter().sum()))
    }

    pub fn start() -> Option<Self> {
        let (busy, own) = Self::ticks()?;
        Some(OtherLoad { start: Instant::now(), busy, own })
    }

    /// CPU seconds this process used since `start` (all its threads).
    pub fn own_seconds(&self) -> Option<f64> {
        let (_, own) = Self::ticks()?;
        Some((own - self.own) as f64 / 100.0)
    }

    /// Average number of cores kept busy by other processes since `start`.
    pub fn cores(&self) -> Option<f64> {
        let (busy, own) = Self::ticks()?;
        let other = (busy - self.busy).saturating_sub(own - self.own);
        Some(other as f64 / 100.0 / self.start.elapsed().as_secs_f64())
    }
}
