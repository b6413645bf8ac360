// Figures for the closing note, printed (not asserted): first-load size of web/dist (raw and
// gzip), then for the WebGPU path and the WebGL2 + CPU-generator path: time to the first
// animated frame, fps and p95 frame time at 960x540 in headless Chromium (idle, a file playing,
// and a file playing while it is recorded), generator ms per chunk in the page, mic-to-motion
// latency. Run after scripts/build-web.sh:
//   node web/bench/page_bench.mjs [webgpu|webgl2|cpu|both|workers]
// `cpu` (also part of `both`): the page's CPU generator against the native fast path on the
// same machine: timed before and after the page's takes and while the page draws, then with
// the page's takes and the native bench at once; on one worker, on two and as the page
// chooses. `workers`: the generation worker alone (no app, nothing drawing), on one worker
// and on two, against the native fast path. LIVE_TAKE_S=60 adds a 60 s microphone take that
// shows whether the page keeps up (the audio backlog and the shown frames' lag over time).
import { execFile } from 'node:child_process';
import fs from 'node:fs';
import path from 'node:path';
import zlib from 'node:zlib';
import { DIST, ROOT, dataFile, serve, launch, openPage, status, waitForStatus } from '../tests/harness.mjs';

const SPEECH = 'speech/reading_short.wav';

function filesOf(dir) {
  return fs.readdirSync(dir, { withFileTypes: true }).flatMap((entry) => {
    const p = path.join(dir, entry.name);
    return entry.isDirectory() ? filesOf(p) : [p];
  });
}

async function fpsOver(page, ms) {
  const a = await status(page);
  const t0 = Date.now();
  await page.waitForTimeout(ms);
  const b = await status(page);
  return { fps: ((b.frames_rendered - a.frames_rendered) * 1000) / (Date.now() - t0), p95: b.frame_ms_p95 };
}

const mb = (n) => (n / 1e6).toFixed(2) + ' MB';

/// Sizes as stored (the first load: build-web.sh keeps the large files gzipped) and, for the
/// .gz files, inflated in the browser; plus what a server's own gzip would make of the rest.
function reportSize() {
  let stored = 0;
  let gz = 0;
  let inflated = 0;
  for (const file of filesOf(DIST).sort()) {
    const bytes = fs.readFileSync(file);
    const packed = file.endsWith('.gz');
    const g = packed ? bytes.length : zlib.gzipSync(bytes, { level: 9 }).length;
    const full = packed ? zlib.gunzipSync(bytes).length : bytes.length;
    stored += bytes.length;
    gz += g;
    inflated += full;
    const note = packed ? `(inflates to ${mb(full)})` : `(${mb(g)} with server gzip)`;
    console.log(`  ${path.relative(DIST, file).padEnd(32)} ${mb(bytes.length).padStart(9)} ${note}`);
  }
  console.log(`web/dist first load: ${mb(stored)} as stored, ${mb(gz)} with server gzip on the rest; ${mb(inflated)} inflated in the browser`);
}

async function benchPath(name, webgpu) {
  const speech = dataFile(SPEECH);
  const server = await serve();
  const browser = await launch({ webgpu, fakeMic: speech });
  try {
    const { page, t0 } = await openPage(browser.context, server.url);
    const first = await waitForStatus(page, (s) => s.first_frame_ms !== null, 60_000, 'first frame');
    const ready = await waitForStatus(page, (s) => s.gpu_check_max_diff !== null || s.notice, 60_000, 'generator ready');
    console.log(`[${name}] backend ${ready.backend}, adapter ${ready.adapter}, generator ${ready.generator}, render scale ${ready.render_scale}`);
    console.log(`[${name}] time to first animated frame: ${first.first_frame_ms.toFixed(0)} ms after navigation (${Date.now() - t0} ms wall in the bench)`);
    await page.waitForTimeout(2000);
    const idle = await fpsOver(page, 5000);
    console.log(`[${name}] idle: ${idle.fps.toFixed(1)} fps, p95 frame ${idle.p95?.toFixed(1)} ms (960x540 viewport)`);
    if (!speech) {
      console.log(`[${name}] ../shared/data/${SPEECH} missing: file and mic figures skipped`);
      return;
    }
    const t = Date.now();
    await page.evaluate((u) => window.gesticulate.loadAudio(u), `__data/${SPEECH}`);
    const s = await status(page);
    console.log(`[${name}] file (${(s.take.frames / 20).toFixed(1)} s): decoded + analysed + generated in ${Date.now() - t} ms, ${s.chunks_generated} chunks, last chunk ${s.last_generator_ms.toFixed(1)} ms on ${s.generator}`);
    const playing = await fpsOver(page, 4000);
    console.log(`[${name}] file playing: ${playing.fps.toFixed(1)} fps, p95 frame ${playing.p95?.toFixed(1)} ms`);
    await page.evaluate(() => window.gesticulate.seek(0));
    await page.evaluate(() => window.gesticulate.startRecording());
    const recording = await fpsOver(page, 4000);
    const recorded = await page.evaluate(() => window.gesticulate.stopRecording());
    console.log(`[${name}] file playing and recording: ${recording.fps.toFixed(1)} fps (${((100 * recording.fps) / playing.fps).toFixed(0)}% of playing alone), p95 frame ${recording.p95?.toFixed(1)} ms; ${recorded.size} bytes in ${recorded.duration_s.toFixed(1)} s`);
    await page.evaluate(() => window.gesticulate.startMic());
    const m0 = Date.now();
    await waitForStatus(page, (st) => st.live_motion_frames > 0, 20_000, 'live motion');
    console.log(`[${name}] mic: first live motion ${Date.now() - m0} ms after startMic`);
    await page.waitForTimeout(6000);
    const latencies = [];
    for (let i = 0; i < 10; i += 1) {
      const st = await status(page);
      if (st.latency_s !== null) latencies.push(st.latency_s);
      await page.waitForTimeout(300);
    }
    const live = await status(page);
    const mean = latencies.reduce((a, b) => a + b, 0) / Math.max(1, latencies.length);
    console.log(`[${name}] mic: generator ${live.last_generator_ms.toFixed(1)} ms per chunk, voice-to-motion latency ${mean.toFixed(2)} s (mean of ${latencies.length} samples, ${Math.min(...latencies).toFixed(2)}..${Math.max(...latencies).toFixed(2)}), ${live.fps.toFixed(1)} fps, p95 ${live.frame_ms_p95?.toFixed(1)} ms`);
    // Speech onsets (0.5 s unvoiced, then voiced) as the page showed them, on the audio clock
    // with the smoother's delay: the fake mic loops the file, three onsets per 8.4 s pass.
    const on = await waitForStatus(page, (st) => st.live && st.live.onsets.length >= 6, 40_000, 'six speech onsets').catch(() => status(page));
    const onsets = on.live ? on.live.onsets.map((o) => o.latency_s).sort((a, b) => a - b) : [];
    const q = (v, p) => (v.length ? v[Math.round((v.length - 1) * p)].toFixed(3) : '-');
    const field = (key) => (on.live ? on.live.onsets.map((o) => o[key]).filter((v) => v !== null).sort((a, b) => a - b) : []);
    const [readyOn, drawn, blends] = ['ready_latency_s', 'drawn_latency_s', 'blend_latency_s'].map(field);
    console.log(`[${name}] mic onset to motion (${on.generator} generator, H=${on.live?.every_frames}): p50 ${q(onsets, 0.5)} s, p90 ${q(onsets, 0.9)} s over ${onsets.length} onsets (worker ready p50 ${q(readyOn, 0.5)} s, drawn p50 ${q(drawn, 0.5)} s at ${on.fps.toFixed(1)} fps); blend past half p50 ${q(blends, 0.5)} s; target delay ${on.live?.target_delay_s?.toFixed(3)} s, ${on.live?.late_frames} late frames, backlog ${on.live?.backlog_s?.toFixed(3)} s`);
    if (process.env.LIVE_TAKE_S) {
      // A long take: the worker must keep up (the backlog of audio not analysed yet stays
      // flat and the shown motion keeps pace with the audio clock).
      const takeS = Number(process.env.LIVE_TAKE_S);
      const rows = [];
      const t0 = Date.now();
      while (Date.now() - t0 < takeS * 1000) {
        await page.waitForTimeout(5000);
        const st = await status(page);
        rows.push({ t: (Date.now() - t0) / 1000, backlog: st.live.backlog_s, lag: st.live.heard_frames / 20 - st.live.play_frame / 20, late: st.live.late_frames, delay: st.live.target_delay_s });
      }
      const fmt = (r) => `${r.t.toFixed(0)} s: backlog ${r.backlog.toFixed(3)} s, heard - shown ${r.lag.toFixed(2)} s, ${r.late} late frames, delay ${r.delay.toFixed(3)} s`;
      console.log(`[${name}] ${takeS} s live take: ${fmt(rows[0])} ... ${fmt(rows.at(-1))}; backlog max ${Math.max(...rows.map((r) => r.backlog)).toFixed(3)} s`);
    }
  } finally {
    await browser.close();
    await server.close();
  }
}

const NATIVE_BENCH = ['bench', 'generator', '--no-gpu', '--no-torch', '--json', '--repeats', '30', '--file-s', '1'];
/// The native fast CPU generator's B=1 ms per chunk on this machine (the release
/// `gesticulate` program): a promise of the figure, null when it is not built, rejected when
/// the program fails. Not awaited at once, it runs beside whatever the caller does next.
function nativeFastMs() {
  const bin = path.join(ROOT, 'target', 'release', 'gesticulate');
  if (!fs.existsSync(bin)) return Promise.resolve(null);
  return new Promise((resolve, reject) => {
    execFile(bin, NATIVE_BENCH, { cwd: ROOT }, (err, stdout) => (err ? reject(err) : resolve(JSON.parse(stdout).cpu_fast_b1_ms)));
  });
}

/// Regenerates the loaded file once per seed in `seeds` and returns the last chunk's
/// generator ms of each take, sorted.
async function takeTimes(page, seeds) {
  const samples = [];
  for (const seed of seeds) {
    await page.evaluate((n) => window.gesticulate.setSeed(n), seed);
    samples.push((await status(page)).last_generator_ms);
  }
  return samples.sort((a, b) => a - b);
}

const median = (sorted) => sorted[Math.floor(sorted.length / 2)];
const spread = (sorted) => `median ${median(sorted).toFixed(2)} ms per chunk over ${sorted.length} takes (${sorted[0].toFixed(2)}..${sorted.at(-1).toFixed(2)})`;
const range = (start, count) => Array.from({ length: count }, (_, i) => start + i);

/// The page's CPU generator (in the worker, wasm simd128) against the native fast path on
/// the same machine, each seed regenerating the whole file take chunk by chunk (B=1), on one
/// worker (`?cpu_workers=1`), on two (`?cpu_workers=2`: one per GRU direction) and as the page
/// chooses (two where the machine has 4+ cores and its start-up check finds them faster):
/// 1. the page's takes alone, with the native fast path (one thread) timed before and after
///    them and while the page only draws (the same load on the cores as during its takes);
/// 2. the page's takes while the native bench runs beside them (both compete for the cores,
///    so on a small machine each slows the other: a figure of the machine, not of the code).
async function benchCpuGenerator() {
  const speech = dataFile(SPEECH);
  if (!speech) return;
  const rows = [];
  for (const [label, query] of [['one worker', '&cpu_workers=1'], ['two workers', '&cpu_workers=2'], ['as chosen', '']]) {
    const before = await nativeFastMs();
    const server = await serve();
    const browser = await launch({ webgpu: true });
    const row = { label, before };
    try {
      const { page } = await openPage(browser.context, server.url, '?generator=cpu' + query + (process.env.PAGE_QUERY || ''));
      await waitForStatus(page, (s) => s.first_frame_ms !== null && (s.gpu_check_max_diff !== null || s.notice), 60_000, 'generator ready');
      await page.evaluate((u) => window.gesticulate.loadAudio(u), `__data/${SPEECH}`);
      row.alone = await takeTimes(page, range(2, 15));
      const s = await status(page);
      row.workers = s.cpu_workers;
      row.check = s.split_check_two_ms === null ? 'no second worker' : `start-up check ${s.split_check_one_ms?.toFixed(2)} ms on one worker, ${s.split_check_two_ms?.toFixed(2)} on two`;
      row.drawing = await nativeFastMs();
      const concurrent = nativeFastMs();
      row.together = await takeTimes(page, range(20, 10));
      row.nativeTogether = await concurrent;
    } finally {
      await browser.close();
      await server.close();
    }
    row.after = await nativeFastMs();
    rows.push(row);
  }
  const ratio = (a, b) => (b ? `${(a / b).toFixed(2)}x` : '-');
  for (const r of rows) {
    console.log(`[CPU generator, ${r.label}] page on ${r.workers} worker(s) (${r.check}), takes alone: ${spread(r.alone)}`);
    if (r.before === null) {
      console.log('[CPU generator] native figure: build target/release/gesticulate');
      continue;
    }
    const idle = (r.before + r.after) / 2;
    console.log(`[CPU generator, ${r.label}] native fast path (one thread): ${r.before.toFixed(2)} ms before, ${r.after.toFixed(2)} ms after (page/native ${ratio(median(r.alone), idle)}), ${r.drawing?.toFixed(2)} ms while the page drew (${ratio(median(r.alone), r.drawing)})`);
    console.log(`[CPU generator, ${r.label}] page takes and the native bench at once: page ${spread(r.together)}, native ${r.nativeTogether?.toFixed(2)} ms (${ratio(median(r.together), r.nativeTogether)})`);
  }
}

/// One take after another of 30 s of speech-like features in a bare generation worker:
/// runs in the page's origin with no app, so nothing draws beside it. Returns the chunks' ms
/// (the first take's left out: the engine is still compiling) and the workers they ran on.
async function workerTakes(cpuWorkers) {
  const gunzip = async (url) => new Uint8Array(await new Response((await fetch(url)).body.pipeThrough(new DecompressionStream('gzip'))).arrayBuffer());
  const module = await WebAssembly.compile(await gunzip('/pkg/gesticulate_bg.wasm.gz'));
  const weights = await gunzip('/model/default.safetensors.gz');
  const manifest = new Uint8Array(await (await fetch('/model/default.json')).arrayBuffer());
  const worker = new Worker('/js/gen-worker.js', { type: 'module' });
  const replies = [];
  let wake = null;
  worker.onmessage = (e) => {
    replies.push(e.data);
    if (wake) wake();
  };
  const next = async (types) => {
    for (;;) {
      const i = replies.findIndex((r) => types.includes(r.type) || /failed|error/.test(r.type));
      if (i >= 0) {
        const r = replies.splice(i, 1)[0];
        if (!types.includes(r.type)) throw new Error(`${r.type}: ${r.message}`);
        return r;
      }
      await new Promise((resolve) => { wake = resolve; });
    }
  };
  worker.postMessage({ type: 'module', module });
  worker.postMessage({ type: 'init', manifest, weights }, [weights.buffer]);
  await next(['loaded']);
  worker.postMessage({ type: 'start', try_gpu: false, forced: 'cpu', cpu_workers: cpuWorkers });
  const probe = await next(['probe']);
  const frames = 20 * 30;
  const features = new Float32Array(frames * 3);
  for (let i = 0; i < frames; i += 1) {
    features.set([-30 + 10 * Math.sin(i * 0.3), 50 + 5 * Math.sin(i * 0.05), i % 40 < 28 ? 1 : 0], 3 * i);
  }
  const ms = [];
  const used = new Set();
  for (let take = 1; take <= 6; take += 1) {
    worker.postMessage({ type: 'file', generation: String(take), seed: String(take), energy: 1, features: features.slice() });
    for (;;) {
      const r = await next(['chunk', 'motion']);
      if (r.type === 'motion') break;
      if (take > 1) {
        ms.push(r.ms);
        used.add(r.workers);
      }
    }
  }
  worker.terminate();
  return { ms: ms.sort((a, b) => a - b), workers: [...used].join('+'), check: [probe.split_one_ms, probe.split_two_ms] };
}

/// The generation worker with nothing drawing beside it (`workers`): one worker and two,
/// twice each, alternated, against the native fast path (one thread) timed before and after.
/// Where the page draws on a software adapter, its threads take the cores a second worker
/// would use; here they are free, as on a machine with more cores than the page needs.
async function benchWorkersIdle() {
  const before = await nativeFastMs();
  const server = await serve();
  const browser = await launch({ webgpu: false });
  const runs = [];
  try {
    const page = await browser.context.newPage();
    await page.goto(server.url + 'model/default.json');
    for (const n of [1, 2, 1, 2]) runs.push({ n, ...(await page.evaluate(workerTakes, n)) });
  } finally {
    await browser.close();
    await server.close();
  }
  const after = await nativeFastMs();
  const q = (sorted, f) => sorted[Math.floor(f * (sorted.length - 1))].toFixed(2);
  for (const r of runs) {
    console.log(`[bare worker, cpu_workers=${r.n}] ran on ${r.workers} worker(s): median ${q(r.ms, 0.5)} ms per chunk (p10 ${q(r.ms, 0.1)}, p90 ${q(r.ms, 0.9)}) over ${r.ms.length} chunks; start-up check ${r.check.map((c) => c?.toFixed(2)).join(' / ')} ms on one / two`);
  }
  if (before !== null) {
    const native = (before + after) / 2;
    console.log(`[bare worker] native fast path (one thread): ${before.toFixed(2)} ms before, ${after.toFixed(2)} ms after`);
    for (const r of runs) console.log(`[bare worker, cpu_workers=${r.n}] page/native ${(Number(q(r.ms, 0.5)) / native).toFixed(2)}x`);
  }
}

const which = process.argv[2] || 'both';
if (!['webgpu', 'webgl2', 'both', 'cpu', 'workers'].includes(which)) {
  console.error(`usage: node web/bench/page_bench.mjs [webgpu|webgl2|both|cpu|workers], not ${which}`);
  process.exit(2);
}
reportSize();
if (which === 'cpu' || which === 'both') await benchCpuGenerator();
if (which === 'workers') await benchWorkersIdle();
if (which === 'webgpu' || which === 'both') await benchPath('WebGPU', true);
if (which === 'webgl2' || which === 'both') await benchPath('WebGL2', false);
