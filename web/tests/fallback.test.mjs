// Without WebGPU (no WebGPU flags, WebGPU disabled): the page runs on WebGL2 with CPU skinning
// and the CPU generator, says so, and animates the avatar for a file. The CPU generator runs
// its chunks split over two workers (one per GRU direction; forced with ?cpu_workers=2, as a
// machine with few cores would not choose it) and gives the same poses as on one.
import test from 'node:test';
import assert from 'node:assert/strict';
import path from 'node:path';
import {
  ARTIFACTS, hasDist, dataFile, serve, launch, openPage, status, waitForStatus, maxAbsDiff, foregroundFraction, avatarRect,
} from './harness.mjs';

const SPEECH = 'speech/arctic_a0009.wav';
const TIMES_S = [0.4, 1.1, 1.9];

async function posesAt(page, times) {
  return page.evaluate(async (ts) => Promise.all(ts.map((t) => window.gesticulate.poseAt(t))), times);
}

test('no WebGPU: WebGL2 + CPU generator animate the avatar', { skip: (!hasDist() && 'web/dist missing: run scripts/build-web.sh') || (!dataFile(SPEECH) && `../shared/data/${SPEECH} missing`) }, async () => {
  const server = await serve();
  const browser = await launch({ webgpu: false });
  try {
    const { page, errors } = await openPage(browser.context, server.url, '?seed=3&cpu_workers=2');
    let s = await waitForStatus(page, (st) => st.frames_rendered >= 5, 60_000, '5 frames');
    console.log(`# fallback status: ${JSON.stringify({ ...s, pose: undefined })}`);
    assert.notEqual(s.backend, 'webgpu', 'WebGPU is really off');
    assert.equal(s.generator, 'cpu');
    assert.ok(s.notice && /No WebGPU/.test(s.notice), 'the page says which path is active');
    await page.evaluate((u) => window.gesticulate.loadAudio(u), `__data/${SPEECH}`);
    s = await status(page);
    assert.equal(s.error, null);
    assert.equal(s.take.motion_frames, s.take.frames);
    console.log(`# CPU generator: ${s.last_generator_ms.toFixed(1)} ms per chunk on ${s.cpu_workers} workers (start-up check: ${s.split_check_one_ms} ms on one, ${s.split_check_two_ms} on two)`);
    assert.equal(s.cpu_workers, 2, 'the CPU generator runs on two workers');
    const split = await posesAt(page, TIMES_S);
    await page.evaluate(() => window.gesticulate.seek(0.3));
    const p1 = (await status(page)).pose;
    await page.waitForTimeout(600);
    const p2 = (await status(page)).pose;
    assert.ok(maxAbsDiff(p1, p2) > 1e-4, 'the pose moves with the file');
    const png = await page.screenshot({ path: path.join(ARTIFACTS, 'fallback.png') });
    const fg = await foregroundFraction(page, png, avatarRect(await status(page)));
    assert.ok(fg > 0.08, `the avatar is drawn on WebGL2 (foreground ${fg})`);
    assert.deepEqual(errors.filter((e) => !/WebGPU|webgpu/.test(e)), [], 'no console errors');

    // The same take on one worker: the same poses, bit for bit.
    const one = await openPage(browser.context, server.url, '?seed=3&cpu_workers=1');
    await waitForStatus(one.page, (st) => st.frames_rendered >= 2, 60_000, '2 frames');
    await one.page.evaluate((u) => window.gesticulate.loadAudio(u), `__data/${SPEECH}`);
    assert.equal((await status(one.page)).cpu_workers, 1);
    const whole = await posesAt(one.page, TIMES_S);
    for (let i = 0; i < TIMES_S.length; i += 1) {
      assert.equal(maxAbsDiff(split[i], whole[i]), 0, `two workers and one give the same pose at ${TIMES_S[i]} s`);
    }
    assert.ok(maxAbsDiff(split[0], split[2]) > 1e-4, 'the poses compared are the take\'s motion');
  } finally {
    await browser.close();
    await server.close();
  }
});
