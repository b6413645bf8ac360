// The microphone path with Chromium's fake microphone playing real speech: within 5 s of
// starting, chunks are generated and the pose changes between samples; a new seed applies to
// the next chunk without restarting the microphone.
import test from 'node:test';
import assert from 'node:assert/strict';
import {
  hasDist, dataFile, serve, launch, openPage, status, waitForStatus, maxAbsDiff,
} from './harness.mjs';

const SPEECH = 'speech/reading_short.wav';

test('mic: speech drives chunks and motion', { skip: (!hasDist() && 'web/dist missing: run scripts/build-web.sh') || (!dataFile(SPEECH) && `../shared/data/${SPEECH} missing`) }, async () => {
  const server = await serve();
  const browser = await launch({ webgpu: true, fakeMic: dataFile(SPEECH) });
  try {
    const { page, errors } = await openPage(browser.context, server.url);
    await waitForStatus(page, (s) => s.gpu_check_max_diff !== null || s.notice, 60_000, 'generator ready');
    const t0 = Date.now();
    await page.evaluate(() => window.gesticulate.startMic());
    let s = await status(page);
    assert.equal(s.mic, 'on');
    s = await waitForStatus(page, (st) => st.chunks_generated >= 1, 5_000, 'a chunk within 5 s');
    console.log(`# first live chunk ${Date.now() - t0} ms after startMic (${s.last_generator_ms.toFixed(1)} ms on ${s.generator})`);
    s = await waitForStatus(page, (st) => st.chunks_generated >= 2, 6_000, 'a second chunk');
    assert.ok(s.mic_level > 0, 'the level meter sees the speech');
    const poses = [];
    for (let i = 0; i < 4; i += 1) {
      poses.push((await status(page)).pose);
      await page.waitForTimeout(400);
    }
    const moved = Math.max(...poses.slice(1).map((p, i) => maxAbsDiff(p, poses[i])));
    assert.ok(moved > 1e-4, `the pose changes while speech plays (max ${moved})`);
    s = await status(page);
    console.log(`# ${s.chunks_generated} chunks after ${Date.now() - t0} ms, voice-to-motion latency ${s.latency_s && s.latency_s.toFixed(2)} s, fps ${s.fps.toFixed(1)}`);
    assert.ok(s.latency_s > 0 && s.latency_s < 6, `latency reported: ${s.latency_s}`);

    // A new seed applies from the next live chunk on; the microphone keeps running.
    assert.equal(s.live_chunk_seed, 1, 'live chunks so far use the page seed');
    await page.evaluate(() => window.gesticulate.setSeed(4242));
    const before = (await status(page)).chunks_generated;
    s = await waitForStatus(page, (st) => st.chunks_generated > before, 6_000, 'a chunk after the seed change');
    assert.equal(s.seed, 4242);
    assert.equal(s.mic, 'on', 'the microphone was not restarted');
    s = await waitForStatus(page, (st) => st.live_chunk_seed === 4242, 6_000, 'a live chunk with the new seed');
    console.log(`# seed change applied to live chunk ${s.chunks_generated} without restarting the mic`);
    await page.evaluate(() => window.gesticulate.stopMic());
    s = await status(page);
    assert.equal(s.mic, 'off');
    assert.deepEqual(errors, [], 'no console errors');
  } finally {
    await browser.close();
    await server.close();
  }
});

test('mic: no microphone gives a readable message and the page goes on', { skip: !hasDist() && 'web/dist missing: run scripts/build-web.sh' }, async () => {
  const server = await serve();
  const browser = await launch({ webgpu: false }); // no fake device: there is no microphone
  try {
    const { page, errors } = await openPage(browser.context, server.url);
    const message = await page.evaluate(() => window.gesticulate.startMic().then(() => null, (e) => e.message));
    assert.ok(message && /microphone/i.test(message), `startMic rejects with a reason: ${message}`);
    let s = await status(page);
    assert.equal(s.mic, 'denied');
    assert.ok(s.error && /microphone/i.test(s.error), 'the page shows it');
    const before = s.frames_rendered;
    await page.waitForTimeout(1500);
    s = await status(page);
    assert.ok(s.frames_rendered > before, 'still animating');
    assert.deepEqual(errors, [], 'no console errors');
  } finally {
    await browser.close();
    await server.close();
  }
});
