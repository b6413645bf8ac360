// Times the wasm build of the prosody extractor under Node.js.
//
// Usage: node web/bench/prosody_bench.mjs PKG_DIR IN.wav REPEATS
// Prints one JSON line: {"duration_s": ..., "times_s": [...], "frames": ...}.
import { readFileSync } from 'node:fs';
import { createRequire } from 'node:module';
import path from 'node:path';

const [pkgDir, wavPath, repeatsArg] = process.argv.slice(2);
if (!pkgDir || !wavPath) {
  console.error('usage: node prosody_bench.mjs PKG_DIR IN.wav [REPEATS]');
  process.exit(2);
}
const require = createRequire(import.meta.url);
const wasm = require(path.resolve(pkgDir, 'bench_wasm.js'));
const bytes = readFileSync(wavPath);
const rate = wasm.wav_sample_rate_hz(bytes);
const samples = wasm.decode_wav_mono(bytes);
const repeats = Number(repeatsArg ?? 5);
const times = [];
let frames = 0;
for (let i = 0; i < repeats; i++) {
  const t0 = performance.now();
  frames = wasm.extract_model_frames(samples, rate);
  times.push((performance.now() - t0) / 1000);
}
console.log(JSON.stringify({ duration_s: samples.length / rate, times_s: times, frames }));
