// Recording a take: 5 s of a file take into a WebM with a video and an audio track, whose
// frames change over time, offered as a download named after the audio and the seed.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import fs from 'node:fs';
import path from 'node:path';
import { ARTIFACTS, dataFile, hasDist, serve, launch, openPage, status, waitForStatus } from './harness.mjs';

const SPEECH = 'speech/reading_short.wav';
const RECORD_MS = 5000;

test('record: 5 s of a file take into a WebM', { skip: (!hasDist() && 'web/dist missing: run scripts/build-web.sh') || (!dataFile(SPEECH) && `../shared/data/${SPEECH} missing`) }, async () => {
  const server = await serve();
  const browser = await launch({ webgpu: true });
  try {
    const { page, errors } = await openPage(browser.context, server.url, '?seed=4');
    await waitForStatus(page, (s) => s.first_frame_ms !== null, 60_000, 'first frame');
    await page.evaluate((u) => window.gesticulate.loadAudio(u), `__data/${SPEECH}`);
    const before = await status(page);
    await page.evaluate(() => window.gesticulate.startRecording());
    const during0 = await status(page);
    await page.waitForTimeout(RECORD_MS);
    const during1 = await status(page);
    const [download, result] = await Promise.all([
      page.waitForEvent('download'),
      page.evaluate(() => window.gesticulate.stopRecording()),
    ]);
    const fps = ((during1.frames_rendered - during0.frames_rendered) * 1000) / RECORD_MS;
    console.log(`# recorded ${result.size} bytes, ${result.duration_s.toFixed(2)} s; ${fps.toFixed(1)} fps while recording (${before.fps.toFixed(1)} before)`);
    assert.equal(download.suggestedFilename(), 'reading_short-seed4.webm');
    const file = path.join(ARTIFACTS, 'take.webm');
    await download.saveAs(file);
    const webm = fs.readFileSync(file);
    assert.equal(webm.length, result.size);
    assert.equal(webm.readUInt32BE(0), 0x1a45dfa3, 'an EBML (WebM) file');
    // The track entries name their codecs.
    const text = webm.toString('latin1');
    assert.ok(/V_VP[89]/.test(text), 'a VP8 or VP9 video track');
    assert.ok(text.includes('A_OPUS'), 'an Opus audio track');
    assert.ok(Math.abs(result.duration_s - RECORD_MS / 1000) < 1.5, `about 5 s recorded: ${result.duration_s}`);

    // Played back in the page: its duration, and two moments that differ.
    const seen = await page.evaluate(async (url) => {
      const video = document.createElement('video');
      video.muted = true;
      video.src = url;
      await new Promise((ok, fail) => {
        video.onloadedmetadata = ok;
        video.onerror = () => fail(new Error('the WebM does not load'));
      });
      // MediaRecorder's WebM carries no duration: seeking past the end makes the browser find it.
      if (!Number.isFinite(video.duration)) {
        video.currentTime = 1e9;
        await new Promise((ok) => { video.ondurationchange = ok; setTimeout(ok, 5000); });
      }
      const duration = video.duration;
      const grab = async (t) => {
        video.currentTime = t;
        await new Promise((ok) => { video.onseeked = ok; });
        const c = document.createElement('canvas');
        c.width = 160;
        c.height = 90;
        const g = c.getContext('2d');
        g.drawImage(video, 0, 0, c.width, c.height);
        return Array.from(g.getImageData(0, 0, c.width, c.height).data);
      };
      // A frame with a picture in it (not blank): the spread of its brightness.
      const spread = (px) => {
        const lum = [];
        for (let i = 0; i < px.length; i += 4) lum.push(px[i] + px[i + 1] + px[i + 2]);
        const mean = lum.reduce((x, y) => x + y, 0) / lum.length;
        return Math.sqrt(lum.reduce((x, y) => x + (y - mean) ** 2, 0) / lum.length);
      };
      const frames = [];
      for (const t of [1, 2, 3, 4, duration - 0.3]) {
        const px = await grab(Math.min(t, duration - 0.3));
        frames.push({ t, px, spread: spread(px) });
      }
      // Under load the first captured frames can be blank; the pictures after them must move.
      const shown = frames.filter((f) => f.spread > 10);
      let differ = 0;
      if (shown.length >= 2) {
        const [a, b] = [shown[0].px, shown.at(-1).px];
        for (let i = 0; i < a.length; i += 4) if (Math.abs(a[i] - b[i]) + Math.abs(a[i + 1] - b[i + 1]) + Math.abs(a[i + 2] - b[i + 2]) > 30) differ += 1;
        differ /= a.length / 4;
      }
      return { duration, width: video.videoWidth, differ, spreads: frames.map((f) => f.spread), shown: shown.length };
    }, result.url);
    console.log(`# the WebM plays back: ${seen.duration.toFixed(2)} s, ${seen.width} px wide, ${(100 * seen.differ).toFixed(1)}% of pixels differ between the first and last frames with a picture; brightness spreads at 1, 2, 3, 4 s and the end ${seen.spreads.map((v) => v.toFixed(0))}`);
    assert.ok(Math.abs(seen.duration - result.duration_s) < 1.0, `WebM duration ${seen.duration} s`);
    assert.ok(seen.width > 0, 'it has video');
    assert.ok(seen.shown >= 3, `most sampled frames show a picture (brightness spreads ${seen.spreads.map((v) => v.toFixed(0))})`);
    assert.ok(seen.differ > 0.002, 'the frames change over time');

    // A second stop is a readable error, and the page goes on.
    const again = await page.evaluate(() => window.gesticulate.stopRecording().then(() => null, (e) => e.message));
    assert.match(again, /no recording/);
    assert.deepEqual(errors.filter((e) => !/Failed to load resource/.test(e)), []);
  } finally {
    await browser.close();
    await server.close();
  }
});
