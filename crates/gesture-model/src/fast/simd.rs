//! The fast generator's SIMD layer: one small vector trait, three backends, one dispatch.
//!
//! The kernels in [`super::kernels`] are written once, generic over [`Simd`], and instantiated
//! for each backend:
//! - [`Avx2`]: x86-64 with AVX2, detected at run time (the default x86-64 target only
//!   guarantees SSE2, so the binary must not assume it);
//! - [`Wasm128`]: wasm32 built with the `simd128` target feature (chosen at compile time: a
//!   wasm module either validates with SIMD instructions or not at all);
//! - [`Portable`]: plain Rust over `[f32; 8]`, which the compiler vectorises for whatever the
//!   target has; the fallback everywhere else and the path the tests compare the others with.
//!
//! This is the only module of the crate with `unsafe` code. It has two kinds:
//! - the `core::arch` intrinsics, which are `unsafe` to call outside functions compiled with
//!   their target feature. [`Avx2`] can only be made by [`Avx2::detect`] after the CPU has
//!   reported AVX2, so every intrinsic behind it runs on a CPU that has it;
//! - unaligned loads and stores, each from a slice whose length is checked first.
//!
//! Every backend method is `#[inline(always)]`, so that after monomorphisation the kernels
//! inline into [`dispatch`]'s `#[target_feature]` entry and compile to that instruction set.
#![allow(unsafe_code)]

/// Lanes of every backend's vector: the packing of the weights does not depend on the backend.
pub const LANES: usize = 8;

/// An 8-lane f32 vector type and its operations.
pub trait Simd: Copy {
    type V: Copy;

    /// Rows the GEMM microkernel takes per call: as many as keep its `MR x 2` accumulators
    /// in registers (AVX2: 16 ymm registers; wasm engines map a `V` to two xmm registers).
    const MR: usize;

    /// Panels a single-row product takes per call ([`super::kernels::gemm`]): enough
    /// independent accumulators to cover the multiply-add latency.
    const ROW_PANELS: usize;

    fn splat(self, x: f32) -> Self::V;
    /// The first [`LANES`] values of `s` (panics when `s` is shorter).
    fn load(self, s: &[f32]) -> Self::V;
    /// Stores into the first [`LANES`] values of `s` (panics when `s` is shorter).
    fn store(self, v: Self::V, s: &mut [f32]);
    fn add(self, a: Self::V, b: Self::V) -> Self::V;
    fn sub(self, a: Self::V, b: Self::V) -> Self::V;
    fn mul(self, a: Self::V, b: Self::V) -> Self::V;
    fn div(self, a: Self::V, b: Self::V) -> Self::V;
    /// `a * b + c`, rounded after the product and after the sum, never fused: then every
    /// backend gives the same bits as the others and as the reference's dot products (a seed
    /// means the same motion in the CLI and the page), where fused multiply-adds drifted to
    /// 1.8e-5 from the reference over a 70-chunk sequence.
    fn mul_add(self, a: Self::V, b: Self::V, c: Self::V) -> Self::V;
    fn max(self, a: Self::V, b: Self::V) -> Self::V;
    fn min(self, a: Self::V, b: Self::V) -> Self::V;
    /// Rounds to the nearest integer, ties to even.
    fn round(self, a: Self::V) -> Self::V;
    /// `2^n` for integer-valued `n` in `[-126, 127]`.
    fn pow2i(self, n: Self::V) -> Self::V;

    /// `e^x`, Cephes' single-precision polynomial (relative error about 2e-7 in the range the
    /// gates use); inputs beyond ±87 are clamped, so it never returns infinity or zero.
    #[inline(always)]
    fn exp(self, x: Self::V) -> Self::V {
        let x = self.min(self.max(x, self.splat(-87.0)), self.splat(87.0));
        let n = self.round(self.mul(x, self.splat(std::f32::consts::LOG2_E)));
        // x - n ln 2, with ln 2 split in two so that the product stays exact.
        let r = self.mul_add(n, self.splat(-0.693_359_4), x);
        let r = self.mul_add(n, self.splat(2.121_944_4e-4), r);
        let mut p = self.splat(1.987_569_1e-4);
        for c in [
            1.398_199_9e-3,
            8.333_452e-3,
            4.166_579_6e-2,
            0.166_666_65,
            0.5,
        ] {
            p = self.mul_add(p, r, self.splat(c));
        }
        let r2 = self.mul(r, r);
        let p = self.add(self.mul_add(p, r2, r), self.splat(1.0));
        self.mul(p, self.pow2i(n))
    }

    /// `1 / (1 + e^-x)`.
    #[inline(always)]
    fn sigmoid(self, x: Self::V) -> Self::V {
        let one = self.splat(1.0);
        self.div(one, self.add(one, self.exp(self.sub(self.splat(0.0), x))))
    }

    /// `tanh x = 2 sigmoid(2x) - 1` (absolute error about 1e-7).
    #[inline(always)]
    fn tanh(self, x: Self::V) -> Self::V {
        let two = self.splat(2.0);
        self.mul_add(two, self.sigmoid(self.mul(two, x)), self.splat(-1.0))
    }
}

/// Plain Rust over 8-lane arrays.
#[derive(Debug, Clone, Copy, Default)]
pub struct Portable;

impl Portable {
    #[inline(always)]
    fn map2(a: [f32; LANES], b: [f32; LANES], f: impl Fn(f32, f32) -> f32) -> [f32; LANES] {
        std::array::from_fn(|i| f(a[i], b[i]))
    }
}

impl Simd for Portable {
    type V = [f32; LANES];
    const MR: usize = 2;
    const ROW_PANELS: usize = 4;

    #[inline(always)]
    fn splat(self, x: f32) -> Self::V {
        [x; LANES]
    }
    #[inline(always)]
    fn load(self, s: &[f32]) -> Self::V {
        let mut v = [0.0; LANES];
        v.copy_from_slice(&s[..LANES]);
        v
    }
    #[inline(always)]
    fn store(self, v: Self::V, s: &mut [f32]) {
        s[..LANES].copy_from_slice(&v);
    }
    #[inline(always)]
    fn add(self, a: Self::V, b: Self::V) -> Self::V {
        Self::map2(a, b, |x, y| x + y)
    }
    #[inline(always)]
    fn sub(self, a: Self::V, b: Self::V) -> Self::V {
        Self::map2(a, b, |x, y| x - y)
    }
    #[inline(always)]
    fn mul(self, a: Self::V, b: Self::V) -> Self::V {
        Self::map2(a, b, |x, y| x * y)
    }
    #[inline(always)]
    fn div(self, a: Self::V, b: Self::V) -> Self::V {
        Self::map2(a, b, |x, y| x / y)
    }
    #[inline(always)]
    fn mul_add(self, a: Self::V, b: Self::V, c: Self::V) -> Self::V {
        // Not `f32::mul_add`: not fused, as on every backend (see `Simd::mul_add`).
        std::array::from_fn(|i| a[i] * b[i] + c[i])
    }
    #[inline(always)]
    fn max(self, a: Self::V, b: Self::V) -> Self::V {
        Self::map2(a, b, f32::max)
    }
    #[inline(always)]
    fn min(self, a: Self::V, b: Self::V) -> Self::V {
        Self::map2(a, b, f32::min)
    }
    #[inline(always)]
    fn round(self, a: Self::V) -> Self::V {
        a.map(f32::round_ties_even)
    }
    #[inline(always)]
    fn pow2i(self, n: Self::V) -> Self::V {
        n.map(|n| f32::from_bits(((n as i32 + 127) as u32) << 23))
    }
}

#[cfg(target_arch = "x86_64")]
pub use x86::Avx2;

#[cfg(target_arch = "x86_64")]
mod x86 {
    use super::{Simd, LANES};
    use std::arch::x86_64::*;

    /// AVX2; only [`Avx2::detect`] makes one, on a CPU that has it.
    #[derive(Debug, Clone, Copy)]
    pub struct Avx2(());

    impl Avx2 {
        /// `Some` when this CPU has AVX2.
        pub fn detect() -> Option<Self> {
            is_x86_feature_detected!("avx2").then_some(Self(()))
        }
    }

    // SAFETY (every `unsafe` block below): an `Avx2` exists only on a CPU with AVX2
    // (see `detect`), and loads and stores go through slices of at least `LANES` values.
    impl Simd for Avx2 {
        type V = __m256;
        const MR: usize = 4;
        const ROW_PANELS: usize = 4;

        #[inline(always)]
        fn splat(self, x: f32) -> __m256 {
            unsafe { _mm256_set1_ps(x) }
        }
        #[inline(always)]
        fn load(self, s: &[f32]) -> __m256 {
            let s = &s[..LANES];
            unsafe { _mm256_loadu_ps(s.as_ptr()) }
        }
        #[inline(always)]
        fn store(self, v: __m256, s: &mut [f32]) {
            let s = &mut s[..LANES];
            unsafe { _mm256_storeu_ps(s.as_mut_ptr(), v) }
        }
        #[inline(always)]
        fn add(self, a: __m256, b: __m256) -> __m256 {
            unsafe { _mm256_add_ps(a, b) }
        }
        #[inline(always)]
        fn sub(self, a: __m256, b: __m256) -> __m256 {
            unsafe { _mm256_sub_ps(a, b) }
        }
        #[inline(always)]
        fn mul(self, a: __m256, b: __m256) -> __m256 {
            unsafe { _mm256_mul_ps(a, b) }
        }
        #[inline(always)]
        fn div(self, a: __m256, b: __m256) -> __m256 {
            unsafe { _mm256_div_ps(a, b) }
        }
        #[inline(always)]
        fn mul_add(self, a: __m256, b: __m256, c: __m256) -> __m256 {
            unsafe { _mm256_add_ps(_mm256_mul_ps(a, b), c) }
        }
        #[inline(always)]
        fn max(self, a: __m256, b: __m256) -> __m256 {
            unsafe { _mm256_max_ps(a, b) }
        }
        #[inline(always)]
        fn min(self, a: __m256, b: __m256) -> __m256 {
            unsafe { _mm256_min_ps(a, b) }
        }
        #[inline(always)]
        fn round(self, a: __m256) -> __m256 {
            unsafe { _mm256_round_ps::<{ _MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC }>(a) }
        }
        #[inline(always)]
        fn pow2i(self, n: __m256) -> __m256 {
            unsafe {
                let bits = _mm256_slli_epi32::<23>(_mm256_add_epi32(
                    _mm256_cvtps_epi32(n),
                    _mm256_set1_epi32(127),
                ));
                _mm256_castsi256_ps(bits)
            }
        }
    }
}

#[cfg(all(target_arch = "wasm32", target_feature = "simd128"))]
pub use wasm::Wasm128;

#[cfg(all(target_arch = "wasm32", target_feature = "simd128"))]
mod wasm {
    use super::{Simd, LANES};
    use core::arch::wasm32::*;

    /// wasm `simd128`, as two 4-lane vectors per [`Simd::V`].
    #[derive(Debug, Clone, Copy, Default)]
    pub struct Wasm128;

    #[inline(always)]
    fn both(a: [v128; 2], b: [v128; 2], f: impl Fn(v128, v128) -> v128) -> [v128; 2] {
        [f(a[0], b[0]), f(a[1], b[1])]
    }

    impl Simd for Wasm128 {
        type V = [v128; 2];
        const MR: usize = 2;
        const ROW_PANELS: usize = 2;

        #[inline(always)]
        fn splat(self, x: f32) -> Self::V {
            [f32x4_splat(x); 2]
        }
        #[inline(always)]
        fn load(self, s: &[f32]) -> Self::V {
            let s = &s[..LANES];
            // SAFETY: `s` holds 8 values, so both 16-byte reads are in bounds; v128_load
            // needs no alignment.
            unsafe {
                [
                    v128_load(s.as_ptr().cast()),
                    v128_load(s[4..].as_ptr().cast()),
                ]
            }
        }
        #[inline(always)]
        fn store(self, v: Self::V, s: &mut [f32]) {
            let s = &mut s[..LANES];
            // SAFETY: as in `load`, both 16-byte writes are in bounds.
            unsafe {
                v128_store(s.as_mut_ptr().cast(), v[0]);
                v128_store(s[4..].as_mut_ptr().cast(), v[1]);
            }
        }
        #[inline(always)]
        fn add(self, a: Self::V, b: Self::V) -> Self::V {
            both(a, b, |x, y| f32x4_add(x, y))
        }
        #[inline(always)]
        fn sub(self, a: Self::V, b: Self::V) -> Self::V {
            both(a, b, |x, y| f32x4_sub(x, y))
        }
        #[inline(always)]
        fn mul(self, a: Self::V, b: Self::V) -> Self::V {
            both(a, b, |x, y| f32x4_mul(x, y))
        }
        #[inline(always)]
        fn div(self, a: Self::V, b: Self::V) -> Self::V {
            both(a, b, |x, y| f32x4_div(x, y))
        }
        #[inline(always)]
        fn mul_add(self, a: Self::V, b: Self::V, c: Self::V) -> Self::V {
            // Not fused, as on every backend (see `Simd::mul_add`).
            self.add(self.mul(a, b), c)
        }
        #[inline(always)]
        fn max(self, a: Self::V, b: Self::V) -> Self::V {
            both(a, b, |x, y| f32x4_pmax(x, y))
        }
        #[inline(always)]
        fn min(self, a: Self::V, b: Self::V) -> Self::V {
            both(a, b, |x, y| f32x4_pmin(x, y))
        }
        #[inline(always)]
        fn round(self, a: Self::V) -> Self::V {
            [f32x4_nearest(a[0]), f32x4_nearest(a[1])]
        }
        #[inline(always)]
        fn pow2i(self, n: Self::V) -> Self::V {
            let one =
                |n: v128| i32x4_shl(i32x4_add(i32x4_trunc_sat_f32x4(n), i32x4_splat(127)), 23);
            [one(n[0]), one(n[1])]
        }
    }
}

/// The instruction set the fast generator runs with, chosen once.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Backend {
    /// Plain Rust, vectorised by the compiler.
    Portable,
    /// x86-64 AVX2.
    Avx2,
    /// wasm32 simd128.
    Wasm128,
}

impl Backend {
    /// The fastest backend this CPU and build support.
    pub fn best() -> Self {
        #[cfg(target_arch = "x86_64")]
        if Avx2::detect().is_some() {
            return Backend::Avx2;
        }
        #[cfg(all(target_arch = "wasm32", target_feature = "simd128"))]
        return Backend::Wasm128;
        #[allow(unreachable_code)]
        Backend::Portable
    }

    /// Every backend this CPU and build can run, the portable one first.
    pub fn available() -> Vec<Self> {
        [Backend::Portable, Backend::Avx2, Backend::Wasm128]
            .into_iter()
            .filter(|b| b.is_available())
            .collect()
    }

    /// Whether this CPU and build can run the backend.
    pub fn is_available(self) -> bool {
        match self {
            Backend::Portable => true,
            #[cfg(target_arch = "x86_64")]
            Backend::Avx2 => Avx2::detect().is_some(),
            #[cfg(all(target_arch = "wasm32", target_feature = "simd128"))]
            Backend::Wasm128 => true,
            #[allow(unreachable_patterns)]
            _ => false,
        }
    }

    /// A short name for reports ("avx2", "wasm simd128", "portable").
    pub fn name(self) -> &'static str {
        match self {
            Backend::Portable => "portable",
            Backend::Avx2 => "avx2",
            Backend::Wasm128 => "wasm simd128",
        }
    }
}

/// Something to run with a backend: a kernel entry generic over [`Simd`].
pub trait Kernel {
    type Output;
    fn run<S: Simd>(self, s: S) -> Self::Output;
}

/// Runs `kernel` with `backend` (the portable one when `backend` is not available here).
#[inline]
pub fn dispatch<K: Kernel>(backend: Backend, kernel: K) -> K::Output {
    match backend {
        #[cfg(target_arch = "x86_64")]
        Backend::Avx2 => {
            if let Some(s) = Avx2::detect() {
                // SAFETY: the CPU has AVX2 (just detected).
                return unsafe { run_avx2(s, kernel) };
            }
        }
        #[cfg(all(target_arch = "wasm32", target_feature = "simd128"))]
        Backend::Wasm128 => return kernel.run(Wasm128),
        _ => {}
    }
    kernel.run(Portable)
}

/// The kernel compiled with AVX2 enabled, so the inlined intrinsics and the compiler's
/// own vectorisation use them.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn run_avx2<K: Kernel>(s: Avx2, kernel: K) -> K::Output {
    kernel.run(s)
}

#[cfg(test)]
mod tests {
    use super::*;

    struct Exp<'a>(&'a [f32], &'a mut [f32]);
    impl Kernel for Exp<'_> {
        type Output = ();
        fn run<S: Simd>(self, s: S) {
            for (x, y) in self
                .0
                .chunks_exact(LANES)
                .zip(self.1.chunks_exact_mut(LANES))
            {
                s.store(s.exp(s.load(x)), y);
            }
        }
    }

    #[test]
    fn exp_matches_std_on_every_backend() {
        let xs: Vec<f32> = (0..800).map(|i| -40.0 + i as f32 * 0.1).collect();
        for backend in [Backend::Portable, Backend::Avx2, Backend::Wasm128] {
            if !backend.is_available() {
                continue;
            }
            let mut ys = vec![0.0; xs.len()];
            dispatch(backend, Exp(&xs, &mut ys));
            for (x, y) in xs.iter().zip(&ys) {
                let want = x.exp();
                let rel = ((y - want) / want).abs();
                assert!(
                    rel < 5e-7,
                    "{}: exp({x}) = {y}, want {want}",
                    backend.name()
                );
            }
        }
    }
}
