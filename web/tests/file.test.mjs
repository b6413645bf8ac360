// The file path: real speech loaded by URL (WAV, plus OGG / FLAC made from it when sox is
// installed) and dropped onto the page (WAV and an MP3 that lame encodes from it), motion
// generated for the whole file, the same seed gives the same poses and another seed different
// ones, and the BVH export downloads a file the trainer's BVH reader loads.
import test from 'node:test';
import assert from 'node:assert/strict';
import fs from 'node:fs';
import os from 'node:os';
import path from 'node:path';
import { execFileSync, spawnSync } from 'node:child_process';
import {
  ROOT, ARTIFACTS, hasDist, dataFile, serve, launch, openPage, status, waitForStatus, maxAbsDiff,
} from './harness.mjs';

const SPEECH = 'speech/arctic_a0007.wav';
const TIMES_S = [0.3, 1.0, 1.9, 2.8, 3.6];

function have(cmd) {
  return spawnSync('sh', ['-c', `command -v ${cmd}`]).status === 0;
}

/// Encodes the WAV into the formats sox can write (OGG, FLAC) when sox is installed.
function soxEncodings(wav) {
  if (!have('sox')) return [];
  return ['ogg', 'flac'].map((ext) => {
    execFileSync('sox', [wav, path.join(ARTIFACTS, `speech.${ext}`)]);
    return ext;
  });
}

/// Drops `bytes` as a file called `name` onto the page's canvas, as a visitor would.
async function dropFile(page, name, bytes, type) {
  await page.evaluate(
    ({ name, b64, type }) => {
      const raw = Uint8Array.from(atob(b64), (c) => c.charCodeAt(0));
      const dt = new DataTransfer();
      dt.items.add(new File([raw], name, { type }));
      const canvas = document.getElementById('gesticulate-canvas');
      canvas.dispatchEvent(new DragEvent('dragover', { dataTransfer: dt, bubbles: true, cancelable: true }));
      canvas.dispatchEvent(new DragEvent('drop', { dataTransfer: dt, bubbles: true, cancelable: true }));
    },
    { name, b64: Buffer.from(bytes).toString('base64'), type },
  );
}

/// Page init script: records every long task (>= 50 ms on the main thread) in
/// `window.__longTasks`, including those from before the observer was registered.
function observeLongTasks() {
  window.__longTasks = [];
  new PerformanceObserver((list) => {
    for (const e of list.getEntries()) window.__longTasks.push({ start: e.startTime, duration: e.duration });
  }).observe({ type: 'longtask', buffered: true });
}

/// Plays a file take and compares the main thread's long tasks while it is analysed and
/// generated with those of the same page idle for 3 s just before, and checks the page's own
/// measure of its longest handler of generation work during the take. Both are wall-clock
/// times, which a busy 2-core machine stretches whenever it parks the page's thread, so the
/// take is played up to three times and the quietest one counts (a cost the page's code
/// really has shows in every take; on the main thread, a chunk of the CPU generator alone
/// takes 30 ms or more here). Prints every take.
async function checkMainThreadDuringTake(page, url) {
  const idle = await page.evaluate(async () => {
    const t0 = performance.now();
    await new Promise((r) => setTimeout(r, 3000));
    return [t0, performance.now()];
  });
  const longTasks = async ([a, b]) =>
    (await page.evaluate(() => window.__longTasks)).filter((t) => t.start < b && t.start + t.duration > a);
  const fmt = (list) => list.map((t) => t.duration.toFixed(0)).join(', ') || 'none';
  const longest = (list) => Math.max(0, ...list.map((t) => t.duration));
  const idleTasks = await longTasks(idle);
  console.log(`# main thread, idle ${(idle[1] - idle[0]).toFixed(0)} ms: long tasks [${fmt(idleTasks)}] ms`);
  // Drawing on a software renderer may itself make long tasks; what the take adds on top
  // must not show.
  const allowed = Math.max(longest(idleTasks) * 1.5, 60);
  const takes = [];
  for (let i = 0; i < 3; i += 1) {
    const window_ = await page.evaluate(async (u) => {
      const t0 = performance.now();
      await window.gesticulate.loadAudio(u);
      return [t0, performance.now()];
    }, url);
    const st = await status(page);
    assert.equal(st.generator, 'cpu');
    const tasks = await longTasks(window_);
    const take = { handlerMs: st.main_thread_gen_max_ms, tasks };
    takes.push(take);
    console.log(`# main thread, file take ${i + 1} on the ${st.generator} generator (${(window_[1] - window_[0]).toFixed(0)} ms, ${st.take.frames} frames): long tasks [${fmt(tasks)}] ms; longest generation handler ${st.main_thread_gen_max_ms?.toFixed(1)} ms (${st.main_thread_gen_max_what})`);
    if (take.handlerMs <= 5 && longest(tasks) <= allowed) break;
  }
  const handlerMs = Math.min(...takes.map((t) => t.handlerMs ?? Infinity));
  assert.ok(handlerMs <= 5, `the main thread spends at most 5 ms at a time on generation (quietest take: ${handlerMs} ms)`);
  const taskMs = Math.min(...takes.map((t) => longest(t.tasks)));
  assert.ok(taskMs <= allowed, `no long task during a take beyond what drawing makes (quietest take: ${taskMs.toFixed(0)} ms, idle: ${longest(idleTasks).toFixed(0)} ms)`);
}

async function posesAt(page, times) {
  return page.evaluate(async (ts) => Promise.all(ts.map((t) => window.gesticulate.poseAt(t))), times);
}

test('file: load, seeds, formats, BVH export', { skip: (!hasDist() && 'web/dist missing: run scripts/build-web.sh') || (!dataFile(SPEECH) && `../shared/data/${SPEECH} missing`) }, async () => {
  const server = await serve();
  const browser = await launch({ webgpu: true });
  try {
    const { page, errors } = await openPage(browser.context, server.url, '?seed=5');
    const t0 = Date.now();
    await page.evaluate((u) => window.gesticulate.loadAudio(u), `__data/${SPEECH}`);
    let s = await status(page);
    console.log(`# loaded + generated ${SPEECH} in ${Date.now() - t0} ms: ${s.take.frames} frames, ${s.chunks_generated} chunks, last ${s.last_generator_ms.toFixed(1)} ms/chunk on ${s.generator}`);
    assert.equal(s.error, null);
    assert.equal(s.take.motion_seed, 5);
    assert.ok(Math.abs(s.take.frames - 80) <= 2, `4.0 s at 20 fps: ${s.take.frames} frames`);
    assert.equal(s.take.motion_frames, s.take.frames);
    assert.ok(s.playback.playing, 'the file plays');

    const a = await posesAt(page, TIMES_S);
    // Right after asking for a new seed the file still plays (the old motion until the new
    // one is complete).
    const during = await page.evaluate(async () => {
      const done = window.gesticulate.setSeed(6);
      const st = await window.gesticulate.status();
      await done;
      return st;
    });
    assert.ok(during.playback.playing, 'changing the seed does not stop playback');
    s = await status(page);
    assert.equal(s.take.motion_seed, 6);
    const b = await posesAt(page, TIMES_S);
    await page.evaluate(() => window.gesticulate.setSeed(5));
    const c = await posesAt(page, TIMES_S);
    for (let i = 0; i < TIMES_S.length; i += 1) {
      assert.equal(maxAbsDiff(a[i], c[i]), 0, `same seed, same pose at ${TIMES_S[i]} s`);
    }
    const seedDiff = Math.max(...TIMES_S.map((_, i) => maxAbsDiff(a[i], b[i])));
    assert.ok(seedDiff > 1e-3, `different seeds differ (max ${seedDiff})`);
    assert.match(page.url(), /[?&]seed=5\b/, 'the seed is in the address');

    // Energy scales the motion's range; 1 is the model's motion; it is kept in the address.
    const spread = (poses) => poses[0].reduce((sum, _, d) => sum + Math.max(...poses.map((p) => p[d])) - Math.min(...poses.map((p) => p[d])), 0);
    await page.evaluate(() => window.gesticulate.setEnergy(0.25));
    const low = await posesAt(page, TIMES_S);
    await page.evaluate(() => window.gesticulate.setEnergy(1.5));
    const high = await posesAt(page, TIMES_S);
    assert.equal((await status(page)).energy, 1.5);
    assert.match(page.url(), /[?&]energy=1\.5\b/, 'the energy is in the address');
    console.log(`# pose spread over the take: energy 0.25 ${spread(low).toFixed(3)}, 1 ${spread(c).toFixed(3)}, 1.5 ${spread(high).toFixed(3)}`);
    assert.ok(spread(low) < 0.5 * spread(c) && spread(high) > spread(c), 'energy scales the motion');
    await page.evaluate(() => window.gesticulate.setEnergy(1));
    const back = await posesAt(page, TIMES_S);
    assert.equal(Math.max(...TIMES_S.map((_, i) => maxAbsDiff(back[i], c[i]))), 0, 'energy 1 is the model motion');

    // The pose follows playback: samples a moment apart differ.
    await page.evaluate(() => window.gesticulate.seek(0.5));
    const p1 = (await status(page)).pose;
    await page.waitForTimeout(700);
    const p2 = (await status(page)).pose;
    assert.ok(maxAbsDiff(p1, p2) > 1e-4, 'the avatar moves while the file plays');

    // BVH export: a download the trainer's reader accepts.
    const [download] = await Promise.all([
      page.waitForEvent('download'),
      page.evaluate(() => window.gesticulate.exportBvh()),
    ]);
    const bvhPath = path.join(ARTIFACTS, 'take.bvh');
    await download.saveAs(bvhPath);
    const bvh = fs.readFileSync(bvhPath, 'utf8');
    assert.match(bvh, /^HIERARCHY/);
    const python = path.join(ROOT, 'trainer', '.venv', 'bin', 'python');
    if (fs.existsSync(python)) {
      const out = execFileSync(python, ['-c',
        'import sys; from pathlib import Path; from gesticulate_trainer.bvh import read_bvh, model_rotvecs; b = read_bvh(Path(sys.argv[1])); r = model_rotvecs(b); print(b.frame_count, b.frame_time_s, r.shape)',
        bvhPath], { cwd: path.join(ROOT, 'trainer') }).toString().trim();
      console.log(`# the trainer's BVH reader loaded the export: ${out}`);
      const [frames, frameTime] = out.split(' ');
      assert.equal(Number(frames), s.take.frames, 'every motion frame exported');
      assert.ok(Math.abs(Number(frameTime) - 0.05) < 1e-6, '20 fps');
    } else {
      console.log('# trainer/.venv missing: BVH export checked for its header only');
    }

    // glTF export: the avatar with the take as a clip, a key per motion frame.
    const [glbDownload, glbSize] = await Promise.all([
      page.waitForEvent('download'),
      page.evaluate(() => window.gesticulate.exportGlb()),
    ]);
    assert.match(glbDownload.suggestedFilename(), /-seed5\.glb$/);
    const glbPath = path.join(ARTIFACTS, 'take.glb');
    await glbDownload.saveAs(glbPath);
    const glb = fs.readFileSync(glbPath);
    assert.equal(glb.length, glbSize);
    assert.equal(glb.readUInt32LE(0), 0x46546c67, 'a glTF binary');
    const gltfJson = JSON.parse(glb.subarray(20, 20 + glb.readUInt32LE(12)).toString('utf8'));
    const clip = gltfJson.animations.at(-1);
    assert.match(clip.name, /seed 5$/);
    assert.ok(clip.channels.length >= 12, `${clip.channels.length} animated bones`);
    const keys = gltfJson.accessors[clip.samplers[0].input];
    assert.equal(keys.count, s.take.frames, 'a key per motion frame');

    // Other formats through decodeAudioData.
    for (const ext of soxEncodings(dataFile(SPEECH))) {
      await page.evaluate((u) => window.gesticulate.loadAudio(u), `__gen/speech.${ext}`);
      s = await status(page);
      assert.equal(s.error, null, `${ext}: ${s.error}`);
      assert.ok(Math.abs(s.take.frames - 80) <= 3, `${ext}: ${s.take.frames} frames`);
      assert.equal(s.take.motion_frames, s.take.frames, `${ext}: motion generated`);
      console.log(`# ${ext} decoded and animated`);
    }
    assert.deepEqual(errors, [], 'no console errors');

    // The same take with the generator forced onto the GPU (WGSL kernels through gesture-gpu)
    // and forced onto the CPU: the same motion, frame for frame.
    // The CPU page also checks that generation stays off the page's main thread: long tasks
    // (>= 50 ms, PerformanceObserver) during the take against those of the idle page just
    // before it (software rendering may make drawing itself a long task), and the page's own
    // measure of its longest handler of generation work (status().main_thread_gen_max_ms).
    const byBackend = {};
    for (const generator of ['gpu', 'cpu']) {
      const other = await browser.context.newPage();
      if (generator === 'cpu') await other.addInitScript(observeLongTasks);
      await other.goto(`${server.url}?seed=5&generator=${generator}`);
      await other.waitForFunction(() => window.gesticulate && window.gesticulate.status, null, { timeout: 60_000 });
      const st = await waitForStatus(other, (x) => x.gpu_check_max_diff !== null || x.notice, 60_000, 'generator check');
      if (generator === 'cpu') {
        await checkMainThreadDuringTake(other, `__data/${SPEECH}`);
      } else {
        await other.evaluate((u) => window.gesticulate.loadAudio(u), `__data/${SPEECH}`);
      }
      byBackend[generator] = { poses: await posesAt(other, TIMES_S), used: (await status(other)).generator, st };
      await other.close();
    }
    if (byBackend.gpu.used === 'gpu') {
      const d = Math.max(...TIMES_S.map((_, i) => maxAbsDiff(byBackend.gpu.poses[i], byBackend.cpu.poses[i])));
      console.log(`# GPU vs CPU generator, same seed, whole take: max pose difference ${d}`);
      assert.ok(d < 1e-4, `GPU and CPU motion agree (${d})`);
      assert.ok(maxAbsDiff(byBackend.cpu.poses[0], a[0]) < 1e-4, 'and match the first page');
    } else {
      console.log(`# GPU generator not usable here (${byBackend.gpu.st.notice}): GPU/CPU take comparison skipped`);
    }
  } finally {
    await browser.close();
    await server.close();
  }
});

const NO_LAME = !have('lame') && 'lame (the MP3 encoder) is not installed: apt-get install lame, or run scripts/setup.sh';

test('file: a dropped WAV and MP3 animate, and a seed reproduces its poses', { skip: (!hasDist() && 'web/dist missing: run scripts/build-web.sh') || (!dataFile(SPEECH) && `../shared/data/${SPEECH} missing`) || NO_LAME }, async () => {
  const tmp = fs.mkdtempSync(path.join(os.tmpdir(), 'gesticulate-mp3-'));
  const mp3 = path.join(tmp, 'arctic_a0007.mp3');
  execFileSync('lame', ['--quiet', dataFile(SPEECH), mp3]);
  const server = await serve();
  const browser = await launch({ webgpu: true });
  try {
    const { page, errors } = await openPage(browser.context, server.url, '?seed=5');
    const files = [
      ['arctic_a0007.wav', fs.readFileSync(dataFile(SPEECH)), 'audio/wav'],
      ['arctic_a0007.mp3', fs.readFileSync(mp3), 'audio/mpeg'],
    ];
    for (const [name, bytes, type] of files) {
      const t0 = Date.now();
      await dropFile(page, name, bytes, type);
      const ready = (st) => st.take && st.take.name === name && st.take.motion_seed === 5 && st.take.motion_frames === st.take.frames && !st.progress;
      let s = await waitForStatus(page, (st) => ready(st) || st.error, 60_000, `${name} decoded and animated`);
      assert.equal(s.error, null, `${name}: ${s.error}`);
      // 4.0 s at 20 fps; the MP3 carries the encoder's delay and padding (a few frames).
      assert.ok(Math.abs(s.take.frames - 80) <= 3, `${name}: ${s.take.frames} frames`);
      console.log(`# dropped ${name} (${bytes.length} bytes): ${s.take.frames} frames animated in ${Date.now() - t0} ms`);
      const a = await posesAt(page, TIMES_S);
      await page.evaluate(() => window.gesticulate.setSeed(9));
      const b = await posesAt(page, TIMES_S);
      await page.evaluate(() => window.gesticulate.setSeed(5));
      s = await status(page);
      assert.equal(s.take.motion_seed, 5, `${name}: regenerated for seed 5`);
      const c = await posesAt(page, TIMES_S);
      for (let i = 0; i < TIMES_S.length; i += 1) {
        assert.equal(maxAbsDiff(a[i], c[i]), 0, `${name}: same seed, same pose at ${TIMES_S[i]} s`);
      }
      const seedDiff = Math.max(...TIMES_S.map((_, i) => maxAbsDiff(a[i], b[i])));
      assert.ok(seedDiff > 1e-3, `${name}: different seeds differ (max ${seedDiff})`);
    }
    assert.deepEqual(errors, [], 'no console errors');
  } finally {
    await browser.close();
    await server.close();
    fs.rmSync(tmp, { recursive: true, force: true });
  }
});
