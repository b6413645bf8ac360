//! Streaming band-limited resampler to the 16 kHz analysis rate.
//!
//! Why our own: the extractor must give identical frames whether audio arrives all at once
//! (files) or in arbitrary blocks (an AudioWorklet delivers 128 samples at a time), and must not
//! allocate after construction. A sample-by-sample windowed-sinc interpolator with an exact
//! rational time base gives both for any input rate from 8 kHz to 192 kHz.
//!
//! Output sample `m` is the band-limited value of the input at time `m / 16000 s`, i.e. at input
//! position `m * fs_in / 16000`, computed exactly in integers. The kernel is a Kaiser-windowed
//! sinc (cut-off at 0.45 of the lower of the two rates, 16 zero crossings of that rate on each
//! side), tabulated 512 times per unit and linearly interpolated. Input before the first sample is
//! taken as silence, so output starts at time zero without delay.

/// Target (analysis) rate of the resampler.
pub const OUTPUT_RATE_HZ: u32 = 16_000;

const ZERO_CROSSINGS: usize = 16;
const TABLE_OVERSAMPLING: usize = 512;
const CUTOFF: f64 = 0.45;
const KAISER_BETA: f64 = 8.0;

/// Converts a stream at `input_rate_hz` to 16 kHz, one input sample at a time.
#[derive(Debug, Clone)]
pub struct Resampler {
    input_rate_hz: u64,
    /// Interpolation kernel `h(t)` for `t` in lower-rate samples, `0 ..= ZERO_CROSSINGS`.
    table: Vec<f32>,
    /// Input samples per lower-rate sample (>= 1 when downsampling), as a multiplier for `t`.
    units_per_input: f64,
    /// Half-width of the kernel in input samples.
    half_taps: i64,
    /// Gain that keeps unit DC gain when downsampling.
    gain: f32,
    /// Ring of recent input samples (power-of-two length).
    history: Vec<f32>,
    mask: usize,
    /// Number of input samples pushed so far.
    inputs_seen: u64,
    /// Index of the next output sample.
    next_output: u64,
}

impl Resampler {
    /// A resampler from `input_rate_hz` (must be non-zero) to 16 kHz.
    pub fn new(input_rate_hz: u32) -> Self {
        let input_rate_hz = u64::from(input_rate_hz.max(1));
        let passthrough = input_rate_hz == u64::from(OUTPUT_RATE_HZ);
        // Conversion from input samples to samples of the lower of the two rates.
        let units_per_input = (OUTPUT_RATE_HZ as f64 / input_rate_hz as f64).min(1.0);
        let half_taps = if passthrough {
            0
        } else {
            (ZERO_CROSSINGS as f64 / units_per_input).ceil() as i64 + 1
        };
        let table = if passthrough {
            Vec::new()
        } else {
            kernel_table()
        };
        let ring_len = ((2 * half_taps + 2) as usize).next_power_of_two();
        Self {
            input_rate_hz,
            table,
            units_per_input,
            half_taps,
            gain: units_per_input as f32,
            history: vec![0.0; ring_len],
            mask: ring_len - 1,
            inputs_seen: 0,
            next_output: 0,
        }
    }

    /// True when the input is already at 16 kHz and samples pass through unchanged.
    pub fn is_passthrough(&self) -> bool {
        self.half_taps == 0
    }

    /// Number of output samples the input so far will produce once flushed:
    /// `ceil(inputs * 16000 / fs_in)`.
    pub fn total_output_len(&self) -> u64 {
        (self.inputs_seen * u64::from(OUTPUT_RATE_HZ)).div_ceil(self.input_rate_hz)
    }

    /// Pushes one input sample and hands every output sample it completes to `emit`.
    #[inline]
    pub fn push(&mut self, sample: f32, emit: &mut impl FnMut(f32)) {
        if self.is_passthrough() {
            self.inputs_seen += 1;
            self.next_output += 1;
            emit(sample);
            return;
        }
        let slot = (self.inputs_seen as usize) & self.mask;
        self.history[slot] = sample;
        self.inputs_seen += 1;
        self.drain(self.inputs_seen, emit);
    }

    /// Emits the remaining outputs, treating input after the end as silence, and resets the
    /// stream so it can be reused.
    pub fn finish(&mut self, emit: &mut impl FnMut(f32)) {
        if !self.is_passthrough() {
            let total = self.total_output_len();
            while self.next_output < total {
                let y = self.interpolate(self.next_output);
                self.next_output += 1;
                emit(y);
            }
        }
        self.reset();
    }

    /// Forgets all input, ready for a new stream.
    pub fn reset(&mut self) {
        self.history.fill(0.0);
        self.inputs_seen = 0;
        self.next_output = 0;
    }

    /// Emits outputs whose kernel lies entirely within the first `available` inputs.
    fn drain(&mut self, available: u64, emit: &mut impl FnMut(f32)) {
        loop {
            let centre = (self.next_output * self.input_rate_hz) / u64::from(OUTPUT_RATE_HZ);
            let last_needed = centre as i64 + self.half_taps;
            if last_needed >= available as i64 {
                break;
            }
            let y = self.interpolate(self.next_output);
            self.next_output += 1;
            emit(y);
        }
    }

    /// The band-limited input value at the time of output sample `m`.
    fn interpolate(&self, m: u64) -> f32 {
        let numerator = m * self.input_rate_hz;
        let base = (numerator / u64::from(OUTPUT_RATE_HZ)) as i64;
        let frac = (numerator % u64::from(OUTPUT_RATE_HZ)) as f64 / OUTPUT_RATE_HZ as f64;
        let first = base - self.half_taps + 1;
        let last = base + self.half_taps;
        let mut acc = 0.0f32;
        for k in first..=last {
            if k < 0 || k >= self.inputs_seen as i64 {
                continue;
            }
            let distance = ((base - k) as f64 + frac).abs() * self.units_per_input;
            acc += self.history[(k as usize) & self.mask] * self.kernel(distance);
        }
        acc * self.gain
    }

    #[inline]
    fn kernel(&self, t: f64) -> f32 {
        let pos = t * TABLE_OVERSAMPLING as f64;
        let i = pos as usize;
        if i + 1 >= self.table.len() {
            return 0.0;
        }
        let f = (pos - i as f64) as f32;
        self.table[i] * (1.0 - f) + self.table[i + 1] * f
    }
}

/// Tabulates the Kaiser-windowed sinc kernel, in lower-rate sample units.
fn kernel_table() -> Vec<f32> {
    let n = ZERO_CROSSINGS * TABLE_OVERSAMPLING + 2;
    let i0_beta = bessel_i0(KAISER_BETA);
    (0..n)
        .map(|i| {
            let t = i as f64 / TABLE_OVERSAMPLING as f64;
            if t >= ZERO_CROSSINGS as f64 {
                return 0.0;
            }
            let x = 2.0 * CUTOFF * t;
            let sinc = if x == 0.0 {
                1.0
            } else {
                (std::f64::consts::PI * x).sin() / (std::f64::consts::PI * x)
            };
            let r = t / ZERO_CROSSINGS as f64;
            let window = bessel_i0(KAISER_BETA * (1.0 - r * r).sqrt()) / i0_beta;
            (2.0 * CUTOFF * sinc * window) as f32
        })
        .collect()
}

/// Modified Bessel function of the first kind, order 0 (power series).
fn bessel_i0(x: f64) -> f64 {
    let mut sum = 1.0;
    let mut term = 1.0;
    let half = x / 2.0;
    for k in 1..50 {
        term *= (half / k as f64) * (half / k as f64);
        sum += term;
        if term < 1e-12 * sum {
            break;
        }
    }
    sum
}

#[cfg(test)]
mod tests {
    use super::*;

    fn resample_all(input: &[f32], rate: u32) -> Vec<f32> {
        let mut r = Resampler::new(rate);
        let mut out = Vec::new();
        for &x in input {
            r.push(x, &mut |y| out.push(y));
        }
        r.finish(&mut |y| out.push(y));
        out
    }

    fn sine(freq_hz: f64, rate: u32, seconds: f64) -> Vec<f32> {
        let n = (seconds * rate as f64) as usize;
        (0..n)
            .map(|i| {
                (0.5 * (2.0 * std::f64::consts::PI * freq_hz * i as f64 / rate as f64).sin()) as f32
            })
            .collect()
    }

    #[test]
    fn output_length_is_ceil_of_duration_at_16k() {
        for rate in [
            8_000, 11_025, 22_050, 44_100, 48_000, 96_000, 192_000, 12_345,
        ] {
            let input = vec![0.0f32; 10_007];
            let out = resample_all(&input, rate);
            let expected = (10_007u64 * 16_000).div_ceil(u64::from(rate));
            assert_eq!(out.len() as u64, expected, "rate {rate}");
        }
    }

    #[test]
    fn sine_survives_resampling_at_every_rate() {
        for rate in [8_000, 22_050, 44_100, 48_000, 96_000, 192_000, 12_345] {
            let input = sine(440.0, rate, 1.0);
            let out = resample_all(&input, rate);
            let reference = sine(440.0, 16_000, 1.0);
            // Skip the edges, where the input starts and stops abruptly.
            let max_err = (800..15_200)
                .map(|i| (out[i] - reference[i]).abs())
                .fold(0.0f32, f32::max);
            assert!(max_err < 2e-3, "rate {rate}: max error {max_err}");
        }
    }

    #[test]
    fn content_above_8khz_is_removed_when_downsampling() {
        let input = sine(11_000.0, 48_000, 1.0);
        let out = resample_all(&input, 48_000);
        let rms = (out[800..15_200].iter().map(|x| x * x).sum::<f32>() / 14_400.0).sqrt();
        assert!(rms < 1e-3, "alias rms {rms}");
    }

    #[test]
    fn passthrough_at_16k_is_exact() {
        let input = sine(300.0, 16_000, 0.1);
        assert_eq!(resample_all(&input, 16_000), input);
    }
}
