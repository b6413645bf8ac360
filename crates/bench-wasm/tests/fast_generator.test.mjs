// The fast CPU generator in wasm (simd128) computes what the reference computes: the same
// cases as crates/gesture-model/tests/fast_matches_reference.rs, run in the wasm module the
// browser's code is built like.
//
// Usage: node --test crates/bench-wasm/tests/ (after binding bench_wasm.wasm with
// `wasm-bindgen --target nodejs --out-dir target/bench-wasm-pkg`; BENCH_WASM_PKG names
// another directory).
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { createRequire } from 'node:module';
import path from 'node:path';
import { fileURLToPath } from 'node:url';

/// Largest allowed difference from the reference, in normalised units, per element. Natively
/// the bound is 2e-5 (REFERENCE_TOLERANCE in crates/gesture-model/tests/fast_matches_reference.rs:
/// how far a chunk carries the two implementations' rounding depends on the model); in wasm the
/// reference's `exp` and `tanh` come from Rust's own maths library, and the bundled model's
/// worst of the 16 random chunks is 2.2e-5 from the fast path (natively 1.67e-5).
const REFERENCE_TOLERANCE = 3e-5;
/// The same per chunk along a 70-chunk chain, each chunk against the reference on the same
/// seed (the fast chain's previous output): on the model's own poses the recurrence is less
/// damped than on random seeds (see CHAIN_CHUNK_TOLERANCE in
/// crates/gesture-model/tests/fast_matches_reference.rs, the same bound natively).
const CHAIN_CHUNK_TOLERANCE = 5e-5;

const ROOT = path.resolve(path.dirname(fileURLToPath(import.meta.url)), '..', '..', '..');
const PKG = process.env.BENCH_WASM_PKG || path.join(ROOT, 'target', 'bench-wasm-pkg');

test('fast_matches_reference in wasm with simd128', () => {
  const wasm = createRequire(import.meta.url)(path.join(PKG, 'bench_wasm.js'));
  const report = JSON.parse(wasm.fast_generator_check());
  console.log(report);
  assert.equal(report.backend, 'wasm simd128', 'the wasm build should run the simd128 kernels');
  for (const key of ['golden', 'batch_1', 'batch_3', 'batch_16', 'sequence_70']) {
    assert.ok(Number.isFinite(report[key]), `${key} missing`);
    const bound = key === 'sequence_70' ? CHAIN_CHUNK_TOLERANCE : REFERENCE_TOLERANCE;
    assert.ok(report[key] <= bound, `${key}: ${report[key]} from the reference`);
  }
  assert.equal(report.split_same_bits, true, 'split runs (the page\'s two workers) give the whole runs\' bits');
  const ms = wasm.time_fast_generator(false, 1, 3, 5, () => performance.now());
  console.log(`fast generator in wasm: ${ms.toFixed(2)} ms per chunk (B=1)`);
  assert.ok(ms > 0);
});
