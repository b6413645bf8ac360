//! Smoothing of generated motion: a 2nd-order Butterworth low-pass (docs/DESIGN.md 5: 2.5 Hz at
//! 20 fps), run forward-backward for files (zero phase, like `scipy.signal.filtfilt`) and
//! forward only, sample by sample, for live input.
//!
//! Filtering acts on rotation-vector components, never on Euler angles. At the low cut-off used
//! here neighbouring frames differ by small rotations, where rotation-vector components blend
//! like the rotations themselves.

/// Default cut-off of the motion low-pass.
pub const DEFAULT_CUTOFF_HZ: f32 = 2.5;

/// A biquad `b0 + b1 z^-1 + b2 z^-2 / (1 + a1 z^-1 + a2 z^-2)` in f64.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Biquad {
    pub b: [f64; 3],
    pub a: [f64; 2],
}

impl Biquad {
    /// 2nd-order Butterworth low-pass by the bilinear transform with pre-warping
    /// (what `scipy.signal.butter(2, cutoff_hz, fs=rate_hz)` designs).
    pub fn butterworth_lowpass(cutoff_hz: f32, rate_hz: f32) -> Self {
        let k = (std::f64::consts::PI * f64::from(cutoff_hz) / f64::from(rate_hz)).tan();
        let q = std::f64::consts::SQRT_2;
        let norm = 1.0 / (1.0 + q * k + k * k);
        let b0 = k * k * norm;
        Self {
            b: [b0, 2.0 * b0, b0],
            a: [2.0 * (k * k - 1.0) * norm, (1.0 - q * k + k * k) * norm],
        }
    }

    /// Group delay at `freq_hz` for a signal sampled at `rate_hz`, in seconds: how far the
    /// causal filter holds motion back around that frequency (the derivative of its phase).
    pub fn group_delay_s(&self, freq_hz: f64, rate_hz: f64) -> f64 {
        let phase = |w: f64| {
            // H(e^jw) = (b0 + b1 e^-jw + b2 e^-2jw) / (1 + a1 e^-jw + a2 e^-2jw).
            let num = (
                self.b[0] + self.b[1] * w.cos() + self.b[2] * (2.0 * w).cos(),
                -self.b[1] * w.sin() - self.b[2] * (2.0 * w).sin(),
            );
            let den = (
                1.0 + self.a[0] * w.cos() + self.a[1] * (2.0 * w).cos(),
                -self.a[0] * w.sin() - self.a[1] * (2.0 * w).sin(),
            );
            num.1.atan2(num.0) - den.1.atan2(den.0)
        };
        let w = 2.0 * std::f64::consts::PI * freq_hz / rate_hz;
        let dw = 1e-5;
        -(phase(w + dw) - phase(w - dw)) / (2.0 * dw) / rate_hz
    }

    /// Direct-form-II-transposed state for a signal that has been `x0` forever.
    fn steady_state(&self, x0: f64) -> [f64; 2] {
        let gain = self.b.iter().sum::<f64>() / (1.0 + self.a[0] + self.a[1]);
        [(gain - self.b[0]) * x0, (self.b[2] - self.a[1] * gain) * x0]
    }

    fn step(&self, state: &mut [f64; 2], x: f64) -> f64 {
        let y = self.b[0] * x + state[0];
        state[0] = self.b[1] * x - self.a[0] * y + state[1];
        state[1] = self.b[2] * x - self.a[1] * y;
        y
    }

    fn run(&self, signal: &mut [f64]) {
        let Some(&first) = signal.first() else {
            return;
        };
        let mut state = self.steady_state(first);
        for v in signal.iter_mut() {
            *v = self.step(&mut state, *v);
        }
    }

    /// Zero-phase filtering of one signal: odd extension at both ends, forward, backward
    /// (scipy's `filtfilt` with `padtype="odd"`, `padlen = 9`, shortened for short signals).
    pub fn filtfilt(&self, signal: &[f32]) -> Vec<f32> {
        let n = signal.len();
        if n < 2 {
            return signal.to_vec();
        }
        let pad = 9.min(n - 1);
        let x: Vec<f64> = signal.iter().map(|&v| f64::from(v)).collect();
        let mut ext = Vec::with_capacity(n + 2 * pad);
        ext.extend((1..=pad).rev().map(|i| 2.0 * x[0] - x[i]));
        ext.extend_from_slice(&x);
        ext.extend((1..=pad).map(|i| 2.0 * x[n - 1] - x[n - 1 - i]));
        self.run(&mut ext);
        ext.reverse();
        self.run(&mut ext);
        ext.reverse();
        ext[pad..pad + n].iter().map(|&v| v as f32).collect()
    }
}

/// Zero-phase low-pass of every column of `frames` (in place).
pub fn lowpass_frames<const D: usize>(frames: &mut [[f32; D]], cutoff_hz: f32, rate_hz: f32) {
    let filter = Biquad::butterworth_lowpass(cutoff_hz, rate_hz);
    for d in 0..D {
        let column: Vec<f32> = frames.iter().map(|f| f[d]).collect();
        for (frame, v) in frames.iter_mut().zip(filter.filtfilt(&column)) {
            frame[d] = v;
        }
    }
}

/// Causal smoother for live motion: the same Butterworth low-pass, forward only, one frame at a
/// time, starting from steady state on the first frame (so it does not swing in from zero).
#[derive(Debug, Clone)]
pub struct CausalSmoother<const D: usize> {
    filter: Biquad,
    state: Option<[[f64; 2]; D]>,
}

impl<const D: usize> CausalSmoother<D> {
    pub fn new(cutoff_hz: f32, rate_hz: f32) -> Self {
        Self {
            filter: Biquad::butterworth_lowpass(cutoff_hz, rate_hz),
            state: None,
        }
    }

    /// Smooths the next frame.
    pub fn push(&mut self, frame: &[f32; D]) -> [f32; D] {
        let filter = self.filter;
        let state = self.state.get_or_insert_with(|| {
            std::array::from_fn(|d| filter.steady_state(f64::from(frame[d])))
        });
        std::array::from_fn(|d| filter.step(&mut state[d], f64::from(frame[d])) as f32)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn group_delay_of_the_butterworth_is_the_analog_one_at_low_frequency() {
        // A 2nd-order Butterworth delays low frequencies by sqrt(2) / (2 pi fc).
        let filter = Biquad::butterworth_lowpass(2.5, 20.0);
        let analog = std::f64::consts::SQRT_2 / (2.0 * std::f64::consts::PI * 2.5);
        let delay = filter.group_delay_s(0.05, 20.0);
        assert!((delay - analog).abs() < 0.1 * analog, "{delay} vs {analog}");
        // The delay grows towards the cut-off.
        assert!(filter.group_delay_s(2.0, 20.0) > delay);
    }

    fn sine(freq_hz: f32, frames: usize) -> Vec<f32> {
        (0..frames)
            .map(|i| (2.0 * std::f32::consts::PI * freq_hz * i as f32 / 20.0).sin())
            .collect()
    }

    fn amplitude(x: &[f32]) -> f32 {
        x.iter().fold(0.0f32, |m, v| m.max(v.abs()))
    }

    #[test]
    fn design_matches_scipy_butter() {
        // scipy.signal.butter(2, 2.5, fs=20): b = [0.09763107, 0.19526215, 0.09763107],
        // a = [1, -0.94280904, 0.33333333].
        let f = Biquad::butterworth_lowpass(2.5, 20.0);
        let want_b = [0.097_631_07, 0.195_262_15, 0.097_631_07];
        let want_a = [-0.942_809_04, 0.333_333_33];
        for (got, want) in f.b.iter().zip(want_b).chain(f.a.iter().zip(want_a)) {
            assert!((got - want).abs() < 1e-7, "{got} vs {want}");
        }
    }

    #[test]
    fn filtfilt_keeps_slow_motion_and_removes_jitter_without_delay() {
        let f = Biquad::butterworth_lowpass(2.5, 20.0);
        let constant = vec![0.7f32; 50];
        assert!(f.filtfilt(&constant).iter().all(|v| (v - 0.7).abs() < 1e-6));
        let slow = sine(0.5, 200);
        let slow_out = f.filtfilt(&slow);
        // Zero phase: the slow sine passes with no lag (tolerate edge effects).
        let err = slow[20..180]
            .iter()
            .zip(&slow_out[20..180])
            .fold(0.0f32, |m, (a, b)| m.max((a - b).abs()));
        assert!(err < 0.01, "slow sine changed by {err}");
        let fast = sine(7.0, 200);
        assert!(amplitude(&f.filtfilt(&fast)[20..180]) < 0.02);
    }

    #[test]
    fn causal_smoother_lags_and_settles() {
        let mut s = CausalSmoother::<1>::new(2.5, 20.0);
        assert_eq!(s.push(&[1.0]), [1.0]); // starts at steady state
        let mut last = 0.0;
        for i in 0..40 {
            last = s.push(&[if i < 20 { 1.0 } else { 3.0 }])[0];
            if i == 20 {
                assert!(last > 1.0 && last < 2.0, "a step is smoothed, got {last}");
            }
        }
        assert!(
            (last - 3.0).abs() < 1e-3,
            "settles on the new value, got {last}"
        );
    }
}
