// The microphone path with Chromium's fake microphone playing real speech (it loops the file,
// which has pauses, from an arbitrary offset): within 5 s of starting, chunks are generated
// and the pose changes between samples; a new seed applies to the next chunk without
// restarting the microphone; speech onsets come on screen well inside a chunk's hop (p50 under
// 1 s on the audio clock, the smoother's delay included; the whole-chunk design took 1.9 s)
// on the page's default generator, and the worker keeps up with real time. The 0.5 s goal is
// a figure of the page bench: with both cores busy the page measured 0.55 s.
import test from 'node:test';
import assert from 'node:assert/strict';
import {
  hasDist, dataFile, serve, launch, openPage, status, waitForStatus, maxAbsDiff,
} from './harness.mjs';

/// Onset-to-motion p50 the live path must stay under on any machine (see the header).
const ONSET_P50_BOUND_S = 1.0;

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

    // Onset to motion: the page notes each onset frame (0.5 s unvoiced, then voiced) when it
    // comes on screen, on the audio clock. reading_short.wav has three onsets in 8.4 s.
    const backlog0 = (await status(page)).live.backlog_s;
    s = await waitForStatus(page, (st) => st.live.onsets.length >= 5, 30_000, 'five speech onsets on screen');
    const sorted = (key) => s.live.onsets.map((o) => o[key]).filter((v) => v !== null).sort((a, b) => a - b);
    const pct = (v, q) => v[Math.round((v.length - 1) * q)];
    const fmt = (v) => (v.length ? `p50 ${pct(v, 0.5).toFixed(3)} s, p90 ${pct(v, 0.9).toFixed(3)} s` : '-');
    const lat = sorted('latency_s');
    console.log(`# onset to motion over ${lat.length} onsets (${s.generator}, H=${s.live.every_frames}): ${fmt(lat)}; worker ready ${fmt(sorted('ready_latency_s'))}; drawn ${fmt(sorted('drawn_latency_s'))} at ${s.fps.toFixed(1)} fps; blend past half ${fmt(sorted('blend_latency_s'))}; target delay ${s.live.target_delay_s.toFixed(3)} s, ${s.live.late_frames} late, backlog ${backlog0.toFixed(3)} -> ${s.live.backlog_s.toFixed(3)} s`);
    // A generous bound that still fails the whole-chunk design; the figure itself is printed.
    assert.ok(pct(lat, 0.5) <= ONSET_P50_BOUND_S, `onset-to-motion p50 ${pct(lat, 0.5)} s`);
    assert.ok(lat[0] > 0.2, `latency counts the structural delay: ${lat[0]} s`);
    assert.ok(s.live.backlog_s < 0.5, `the worker keeps up: ${s.live.backlog_s} s of audio waiting`);
    assert.ok(s.live.features_at_play && s.live.play_audio_s <= s.live.ctx_time_s, 'features and audio time at the play position');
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
