//! Per-frame analysis: power and F0 candidates from the normalised autocorrelation.
//!
//! This is Praat's autocorrelation method (Boersma 1993, "Accurate short-term analysis of the
//! fundamental frequency and the harmonics-to-noise ratio of a sampled sound"): the frame is
//! mean-removed and Hann-windowed, its autocorrelation (by FFT) is divided by the window's own
//! autocorrelation, and every local maximum above half the voicing threshold in the lag range
//! of the pitch floor and ceiling becomes a candidate, located by parabolic interpolation.
//! Choosing among candidates (and "unvoiced") is left to the path search in [`crate::viterbi`].

use std::sync::Arc;

use realfft::num_complex::Complex;
use realfft::{ComplexToReal, RealFftPlanner, RealToComplex};

use crate::config::ProsodyConfig;
use crate::ANALYSIS_RATE_HZ;

/// Upper bound on candidates per frame (voiced ones plus the unvoiced one).
pub const MAX_CANDIDATES: usize = 64;

/// What the analysis of one frame yields, before the path search.
#[derive(Debug, Clone, Copy)]
pub struct FrameCandidates {
    /// Power of the mean-removed frame, in dB relative to a full-scale square wave.
    pub power_db: f32,
    /// Local peak amplitude divided by the reference peak, clamped to 1.
    pub intensity: f32,
    /// Number of voiced candidates in `freq_hz` / `strength`.
    pub len: usize,
    /// Candidate frequencies, in Hz.
    pub freq_hz: [f32; MAX_CANDIDATES],
    /// Candidate strengths: the interpolated normalised autocorrelation (at most 1).
    pub strength: [f32; MAX_CANDIDATES],
}

impl FrameCandidates {
    fn empty(power_db: f32, intensity: f32) -> Self {
        Self {
            power_db,
            intensity,
            len: 0,
            freq_hz: [0.0; MAX_CANDIDATES],
            strength: [0.0; MAX_CANDIDATES],
        }
    }
}

/// Analyses fixed-length frames at 16 kHz; owns its FFT plans and scratch buffers so that
/// analysing a frame never allocates.
pub struct FrameAnalyzer {
    config: ProsodyConfig,
    window: Vec<f32>,
    window_energy: f32,
    /// Normalised autocorrelation of the window itself, by lag.
    window_acf: Vec<f32>,
    min_lag: usize,
    max_lag: usize,
    half_period: usize,
    /// Intensity below which the unvoiced state wins the path search whatever the candidates.
    ///
    /// A voiced candidate scores at most 1 (strength <= 1, octave cost >= 0) and, against an
    /// unvoiced state in the same place, saves at most two voiced/unvoiced transitions. The
    /// unvoiced score `vt + 2 - intensity (1 + vt) / st` reaches `1 + 2 vuc` below
    /// `st (1 + vt - 2 vuc) / (1 + vt)`, so such frames need no autocorrelation at all.
    certainly_unvoiced_below: f32,
    forward: Arc<dyn RealToComplex<f32>>,
    inverse: Arc<dyn ComplexToReal<f32>>,
    buf: Vec<f32>,
    spectrum: Vec<Complex<f32>>,
    acf: Vec<f32>,
    scratch_fwd: Vec<Complex<f32>>,
    scratch_inv: Vec<Complex<f32>>,
    r: Vec<f32>,
}

impl std::fmt::Debug for FrameAnalyzer {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("FrameAnalyzer")
            .field("window_len", &self.window.len())
            .field("lags", &(self.min_lag..=self.max_lag))
            .finish()
    }
}

impl FrameAnalyzer {
    /// Builds the analyser for a validated configuration.
    pub fn new(config: &ProsodyConfig) -> Self {
        let fs = ANALYSIS_RATE_HZ as f32;
        let window_len = window_len(config);
        let max_lag = ((fs / config.pitch_floor_hz).ceil() as usize).min(window_len - 2);
        let min_lag = ((fs / config.pitch_ceiling_hz).floor() as usize).max(2);
        let fft_len = (window_len + max_lag + 2).next_power_of_two();
        let mut planner = RealFftPlanner::<f32>::new();
        let forward = planner.plan_fft_forward(fft_len);
        let inverse = planner.plan_fft_inverse(fft_len);
        let window: Vec<f32> = (0..window_len)
            .map(|j| {
                let phase = 2.0 * std::f64::consts::PI * (j + 1) as f64 / (window_len + 1) as f64;
                (0.5 - 0.5 * phase.cos()) as f32
            })
            .collect();
        let window_energy = window.iter().map(|w| w * w).sum();
        let mut analyzer = Self {
            config: config.clone(),
            window_acf: Vec::new(),
            window_energy,
            min_lag,
            max_lag,
            half_period: (fs / config.pitch_floor_hz / 2.0) as usize + 1,
            certainly_unvoiced_below: (config.silence_threshold
                * (1.0 + config.voicing_threshold - 2.0 * config.voiced_unvoiced_cost)
                / (1.0 + config.voicing_threshold))
                .max(0.0),
            buf: forward.make_input_vec(),
            spectrum: forward.make_output_vec(),
            acf: inverse.make_output_vec(),
            scratch_fwd: forward.make_scratch_vec(),
            scratch_inv: inverse.make_scratch_vec(),
            r: vec![0.0; max_lag + 2],
            forward,
            inverse,
            window,
        };
        // The window's autocorrelation, used to undo the taper's bias towards short lags.
        analyzer.buf.fill(0.0);
        analyzer.buf[..window_len].copy_from_slice(&analyzer.window);
        analyzer.autocorrelate();
        let zero = analyzer.acf[0];
        analyzer.window_acf = analyzer.acf[..max_lag + 2]
            .iter()
            .map(|a| a / zero)
            .collect();
        analyzer
    }

    /// Samples per analysis window.
    pub fn window_len(&self) -> usize {
        self.window.len()
    }

    /// Analyses one frame of `window_len()` samples (at 16 kHz, centred on the frame time).
    /// `reference_peak` is the amplitude that counts as loud (see [`crate::stream`]).
    pub fn analyze(&mut self, frame: &[f32], reference_peak: f32) -> FrameCandidates {
        let n = self.window.len();
        debug_assert_eq!(frame.len(), n);
        let mean = frame.iter().sum::<f32>() / n as f32;
        self.buf.fill(0.0);
        let mut energy = 0.0f32;
        for ((b, &x), &w) in self.buf.iter_mut().zip(frame).zip(&self.window) {
            *b = (x - mean) * w;
            energy += *b * *b;
        }
        let power = energy / self.window_energy;
        let power_db = if power > 0.0 {
            (10.0 * power.log10()).max(self.config.power_floor_db)
        } else {
            self.config.power_floor_db
        };
        let centre = n / 2;
        let lo = centre.saturating_sub(self.half_period);
        let hi = (centre + self.half_period).min(n);
        let local_peak = self.buf[lo..hi].iter().fold(0.0f32, |m, x| m.max(x.abs()));
        let intensity = if reference_peak > 0.0 {
            (local_peak / reference_peak).min(1.0)
        } else {
            0.0
        };
        let mut out = FrameCandidates::empty(power_db, intensity);
        // Absolute silence is always unvoiced, and so is a frame too quiet for any voiced
        // candidate to win the path search (see `certainly_unvoiced_below`): skip its FFTs.
        if local_peak <= 0.0 || intensity < self.certainly_unvoiced_below || !self.autocorrelate() {
            return out;
        }
        let zero = self.acf[0];
        if zero <= 0.0 {
            return out;
        }
        for lag in 0..self.max_lag + 2 {
            self.r[lag] = self.acf[lag] / zero / self.window_acf[lag].max(1e-6);
        }
        self.collect_candidates(&mut out);
        out
    }

    /// Local maxima of the normalised autocorrelation, strongest `max_candidates` kept.
    fn collect_candidates(&self, out: &mut FrameCandidates) {
        let fs = ANALYSIS_RATE_HZ as f32;
        let cfg = &self.config;
        let keep = cfg.max_candidates.min(MAX_CANDIDATES);
        let floor = cfg.pitch_floor_hz;
        // Praat's rank for replacing the weakest candidate: strength with an octave cost.
        let rank = |f: f32, s: f32| s - cfg.octave_cost * (floor / f).log2();
        let r = &self.r;
        for lag in self.min_lag.max(2)..=self.max_lag {
            let (a, b, c) = (r[lag - 1], r[lag], r[lag + 1]);
            if !(b > 0.5 * cfg.voicing_threshold && b > a && b >= c) {
                continue;
            }
            let dr = 0.5 * (c - a);
            let d2r = 2.0 * b - a - c;
            let (offset, mut strength) = if d2r > 0.0 {
                (dr / d2r, b + 0.5 * dr * dr / d2r)
            } else {
                (0.0, b)
            };
            let freq = fs / (lag as f32 + offset);
            if !(freq >= floor && freq <= cfg.pitch_ceiling_hz) {
                continue;
            }
            // Values above 1 come from short windows; Praat reflects them around 1.
            if strength > 1.0 {
                strength = 1.0 / strength;
            }
            let place = if out.len < keep {
                out.len += 1;
                Some(out.len - 1)
            } else {
                let (weakest, weakest_rank) = (0..out.len)
                    .map(|i| (i, rank(out.freq_hz[i], out.strength[i])))
                    .fold(
                        (0, f32::INFINITY),
                        |best, x| if x.1 < best.1 { x } else { best },
                    );
                (rank(freq, strength) > weakest_rank).then_some(weakest)
            };
            if let Some(i) = place {
                out.freq_hz[i] = freq;
                out.strength[i] = strength;
            }
        }
    }

    /// Autocorrelation of `buf` (zero-padded) into `acf`, through the FFT.
    fn autocorrelate(&mut self) -> bool {
        if self
            .forward
            .process_with_scratch(&mut self.buf, &mut self.spectrum, &mut self.scratch_fwd)
            .is_err()
        {
            return false;
        }
        for c in self.spectrum.iter_mut() {
            *c = Complex::new(c.norm_sqr(), 0.0);
        }
        self.inverse
            .process_with_scratch(&mut self.spectrum, &mut self.acf, &mut self.scratch_inv)
            .is_ok()
    }
}

/// Samples per analysis window at 16 kHz (an even number).
pub fn window_len(config: &ProsodyConfig) -> usize {
    let n = (config.window_s * ANALYSIS_RATE_HZ as f32).round() as usize;
    n + (n % 2)
}
