//! Wall-clock timing: warm-up runs, then the median of timed runs.

use std::hint::black_box;
use std::time::Instant;

/// The result of [`time`], milliseconds.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Timing {
    /// Median of the timed runs.
    pub median_ms: f64,
    /// Fastest timed run.
    pub min_ms: f64,
    /// Timed runs (after the warm-up).
    pub runs: usize,
}

/// Runs `f` `warmup` times untimed, then `runs` times (at least once) timed, and
/// returns the median and the minimum.
///
/// ```
/// let t = vantage_bench::timing::time(1, 5, || (0..1000u64).sum::<u64>());
/// assert_eq!(t.runs, 5);
/// assert!(t.min_ms <= t.median_ms);
/// ```
pub fn time<T>(warmup: usize, runs: usize, mut f: impl FnMut() -> T) -> Timing {
    for _ in 0..warmup {
        black_box(f());
    }
    let runs = runs.max(1);
    let mut ms: Vec<f64> = (0..runs)
        .map(|_| {
            let start = Instant::now();
            black_box(f());
            start.elapsed().as_secs_f64() * 1e3
        })
        .collect();
    ms.sort_by(f64::total_cmp);
    let mid = runs / 2;
    let median_ms = if runs % 2 == 1 {
        ms[mid]
    } else {
        0.5 * (ms[mid - 1] + ms[mid])
    };
    Timing {
        median_ms,
        min_ms: ms[0],
        runs,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::Duration;

    #[test]
    fn median_tracks_a_known_sleep_and_counts_runs() {
        let mut calls = 0;
        let t = time(2, 3, || {
            calls += 1;
            std::thread::sleep(Duration::from_millis(5));
        });
        assert_eq!(calls, 5, "2 warm-up + 3 timed calls");
        assert_eq!(t.runs, 3);
        assert!(t.median_ms >= 5.0 && t.median_ms < 200.0, "{t:?}");
        assert!(t.min_ms <= t.median_ms);
    }

    #[test]
    fn zero_runs_still_times_once() {
        assert_eq!(time(0, 0, || 1).runs, 1);
    }
}
