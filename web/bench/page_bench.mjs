// Figures for the closing note, printed (not asserted): first-load size of web/dist, time to
// the first animated frame, fps and p95 frame time at 960x540 in headless Chromium, generator
// ms per chunk in the page, mic-to-motion latency. Run after scripts/build-web.sh:
//   node web/bench/page_bench.mjs
import fs from 'node:fs';
import path from 'node:path';
import { DIST, dataFile, serve, launch, openPage, status, waitForStatus } from '../tests/harness.mjs';

function sizeOf(dir) {
  let total = 0;
  for (const entry of fs.readdirSync(dir, { withFileTypes: true })) {
    const p = path.join(dir, entry.name);
    total += entry.isDirectory() ? sizeOf(p) : fs.statSync(p).size;
  }
  return total;
}

async function fpsOver(page, ms) {
  const a = await status(page);
  const t0 = Date.now();
  await page.waitForTimeout(ms);
  const b = await status(page);
  return { fps: ((b.frames_rendered - a.frames_rendered) * 1000) / (Date.now() - t0), p95: b.frame_ms_p95 };
}

const mb = (n) => (n / 1e6).toFixed(2) + ' MB';
console.log(`web/dist total: ${mb(sizeOf(DIST))} (wasm ${mb(fs.statSync(path.join(DIST, 'pkg', 'gesticulate_bg.wasm')).size)})`);

const speech = dataFile('speech/reading_short.wav');
const server = await serve();
const browser = await launch({ webgpu: true, fakeMic: speech });
try {
  const { page, t0 } = await openPage(browser.context, server.url);
  const first = await waitForStatus(page, (s) => s.first_frame_ms !== null, 60_000, 'first frame');
  console.log(`time to first animated frame: ${first.first_frame_ms.toFixed(0)} ms after navigation (${Date.now() - t0} ms wall in the test)`);
  await waitForStatus(page, (s) => s.gpu_check_max_diff !== null || s.notice, 60_000, 'generator ready');
  await page.waitForTimeout(2000);
  const idle = await fpsOver(page, 5000);
  console.log(`idle: ${idle.fps.toFixed(1)} fps, p95 frame ${idle.p95?.toFixed(1)} ms (960x540 viewport)`);
  if (speech) {
    const t = Date.now();
    await page.evaluate((u) => window.gesticulate.loadAudio(u), '__data/speech/reading_short.wav');
    const s = await status(page);
    console.log(`file (8.3 s): decoded + analysed + generated in ${Date.now() - t} ms, ${s.take.frames} frames, last chunk ${s.last_generator_ms.toFixed(1)} ms on ${s.generator}`);
    const playing = await fpsOver(page, 4000);
    console.log(`file playing: ${playing.fps.toFixed(1)} fps, p95 frame ${playing.p95?.toFixed(1)} ms`);
    await page.evaluate(() => window.gesticulate.startMic());
    const m0 = Date.now();
    await waitForStatus(page, (st) => st.live_motion_frames > 0, 20_000, 'live motion');
    console.log(`mic: first live motion ${Date.now() - m0} ms after startMic`);
    await page.waitForTimeout(5000);
    const live = await status(page);
    console.log(`mic: generator ${live.last_generator_ms.toFixed(1)} ms per chunk, voice-to-motion latency ${live.latency_s?.toFixed(2)} s, ${live.fps.toFixed(1)} fps`);
  } else {
    console.log('../shared/data/speech missing: file and mic figures skipped');
  }
} finally {
  await browser.close();
  await server.close();
}
