//! Whether the CPU generator's next single chunk runs on one worker or split over two
//! (`split`), chosen from how long each way has taken lately. Pure, so that it builds natively
//! for its unit tests.
//!
//! Both ways give the same poses, so the choice is about time only, and that changes with the
//! load on the machine (the page's drawing, other tabs): it follows the faster way by a running
//! mean of each, and now and then runs the other way once so that its mean stays current. Two
//! workers must be clearly faster to be chosen ([`SPLIT_MIN_GAIN`]): on a machine whose cores
//! are all busy a second worker only competes with the page.

/// Two workers are used while their mean is below this fraction of one worker's.
pub const SPLIT_MIN_GAIN: f64 = 0.8;
/// Every this many runs, one runs the way not chosen.
pub const PROBE_EVERY_RUNS: u64 = 16;
/// Weight of the newest run in each way's running mean.
const MEAN_SMOOTHING: f64 = 0.2;

/// The choice between one worker and two.
#[derive(Debug, Clone, PartialEq)]
pub struct SplitChoice {
    /// `Some(two)` where the user fixed the number of workers.
    forced: Option<bool>,
    /// Running mean ms per chunk: one worker, two.
    mean_ms: [Option<f64>; 2],
    runs: u64,
}

impl SplitChoice {
    /// A choice with no times yet; `forced` fixes it (`Some(true)`: always two workers).
    pub fn new(forced: Option<bool>) -> Self {
        Self {
            forced,
            mean_ms: [None, None],
            runs: 0,
        }
    }

    /// Whether two workers are the faster way by the times so far (or forced).
    pub fn prefers_split(&self) -> bool {
        if let Some(two) = self.forced {
            return two;
        }
        match self.mean_ms {
            [Some(one), Some(two)] => two < SPLIT_MIN_GAIN * one,
            _ => false,
        }
    }

    /// Whether the next run should be split: the faster way, or the other one every
    /// [`PROBE_EVERY_RUNS`] runs (or while it has no time yet). Counts the run.
    pub fn next_is_split(&mut self) -> bool {
        self.runs += 1;
        let preferred = self.prefers_split();
        if self.forced.is_some() {
            return preferred;
        }
        let other_untimed = self.mean_ms[usize::from(!preferred)].is_none();
        if other_untimed || self.runs.is_multiple_of(PROBE_EVERY_RUNS) {
            !preferred
        } else {
            preferred
        }
    }

    /// Books a run's time.
    pub fn record(&mut self, split: bool, ms: f64) {
        if !ms.is_finite() || ms < 0.0 {
            return;
        }
        let mean = &mut self.mean_ms[usize::from(split)];
        *mean = Some(mean.map_or(ms, |m| m + MEAN_SMOOTHING * (ms - m)));
    }

    /// The running means: (one worker, two).
    pub fn mean_ms(&self) -> (Option<f64>, Option<f64>) {
        (self.mean_ms[0], self.mean_ms[1])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Runs `n` chunks where one worker takes `one_ms` and two take `two_ms`; returns how many
    /// were split.
    fn run(choice: &mut SplitChoice, n: usize, one_ms: f64, two_ms: f64) -> usize {
        (0..n)
            .filter(|_| {
                let split = choice.next_is_split();
                choice.record(split, if split { two_ms } else { one_ms });
                split
            })
            .count()
    }

    #[test]
    fn follows_the_faster_way_and_keeps_probing_the_other() {
        let mut c = SplitChoice::new(None);
        let split = run(&mut c, 160, 10.0, 6.0);
        assert!(c.prefers_split());
        // All but the first run and one in PROBE_EVERY_RUNS.
        assert!((140..160).contains(&split), "{split} of 160 split");
        // The load changes: two workers become slower; the choice follows within a few probes.
        run(&mut c, 160, 10.0, 12.0);
        assert!(!c.prefers_split());
        let split = run(&mut c, 160, 10.0, 12.0);
        assert_eq!(split, 10, "one probe in {PROBE_EVERY_RUNS}");
    }

    #[test]
    fn two_workers_must_be_clearly_faster() {
        let mut c = SplitChoice::new(None);
        run(&mut c, 100, 10.0, 8.5);
        assert!(!c.prefers_split(), "15 % faster is not enough");
        run(&mut c, 200, 10.0, 7.0);
        assert!(c.prefers_split());
    }

    #[test]
    fn forced_choice_never_probes_and_bad_times_are_ignored() {
        let mut c = SplitChoice::new(Some(true));
        assert_eq!(run(&mut c, 50, 1.0, 100.0), 50);
        let mut c = SplitChoice::new(Some(false));
        assert_eq!(run(&mut c, 50, 100.0, 1.0), 0);
        let mut c = SplitChoice::new(None);
        c.record(true, f64::NAN);
        c.record(false, -1.0);
        assert_eq!(c.mean_ms(), (None, None));
    }
}
