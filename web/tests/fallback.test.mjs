// Without WebGPU (no WebGPU flags, WebGPU disabled): the page runs on WebGL2 with CPU skinning
// and the CPU generator, says so, and animates the avatar for a file.
import test from 'node:test';
import assert from 'node:assert/strict';
import path from 'node:path';
import {
  ARTIFACTS, hasDist, dataFile, serve, launch, openPage, status, waitForStatus, maxAbsDiff, foregroundFraction, avatarRect,
} from './harness.mjs';

const SPEECH = 'speech/arctic_a0009.wav';

test('no WebGPU: WebGL2 + CPU generator animate the avatar', { skip: (!hasDist() && 'web/dist missing: run scripts/build-web.sh') || (!dataFile(SPEECH) && `../shared/data/${SPEECH} missing`) }, async () => {
  const server = await serve();
  const browser = await launch({ webgpu: false });
  try {
    const { page, errors } = await openPage(browser.context, server.url);
    let s = await waitForStatus(page, (st) => st.frames_rendered >= 5, 60_000, '5 frames');
    console.log(`# fallback status: ${JSON.stringify({ ...s, pose: undefined })}`);
    assert.notEqual(s.backend, 'webgpu', 'WebGPU is really off');
    assert.equal(s.generator, 'cpu');
    assert.ok(s.notice && /No WebGPU/.test(s.notice), 'the page says which path is active');
    await page.evaluate((u) => window.gesticulate.loadAudio(u), `__data/${SPEECH}`);
    s = await status(page);
    assert.equal(s.error, null);
    assert.equal(s.take.motion_frames, s.take.frames);
    console.log(`# CPU generator: ${s.last_generator_ms.toFixed(1)} ms per chunk`);
    await page.evaluate(() => window.gesticulate.seek(0.3));
    const p1 = (await status(page)).pose;
    await page.waitForTimeout(600);
    const p2 = (await status(page)).pose;
    assert.ok(maxAbsDiff(p1, p2) > 1e-4, 'the pose moves with the file');
    const png = await page.screenshot({ path: path.join(ARTIFACTS, 'fallback.png') });
    const fg = await foregroundFraction(page, png, avatarRect(await status(page)));
    assert.ok(fg > 0.08, `the avatar is drawn on WebGL2 (foreground ${fg})`);
    assert.deepEqual(errors.filter((e) => !/WebGPU|webgpu/.test(e)), [], 'no console errors');
  } finally {
    await browser.close();
    await server.close();
  }
});
