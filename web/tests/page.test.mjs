// The page loads without console errors, finds a WebGPU adapter, draws the default avatar
// (screenshot saved to target/web-tests/page.png), and survives a bad file and a bad avatar.
import test from 'node:test';
import assert from 'node:assert/strict';
import fs from 'node:fs';
import path from 'node:path';
import {
  ROOT, ARTIFACTS, hasDist, dataFile, serve, launch, openPage, status, waitForStatus, foregroundFraction, avatarRect, maxAbsDiff,
} from './harness.mjs';

test('page, avatar, bad inputs (WebGPU)', { skip: !hasDist() && 'web/dist missing: run scripts/build-web.sh' }, async () => {
  const server = await serve();
  const browser = await launch({ webgpu: true });
  try {
    const { page, errors, t0 } = await openPage(browser.context, server.url, '?seed=42');
    const first = await waitForStatus(page, (s) => s.frames_rendered >= 10, 60_000, '10 frames');
    console.log(`# first frames after ${Date.now() - t0} ms; status: ${JSON.stringify({ ...first, pose: undefined })}`);
    assert.equal(first.backend, 'webgpu', 'a WebGPU adapter was found');
    assert.equal(first.seed, 42, 'the seed comes from ?seed=');
    assert.equal(first.avatar, 'default mannequin');
    assert.equal(first.error, null, `no error shown: ${first.error}`);
    assert.equal(first.pose.length, 36);

    // Silent, the avatar stands in the shared rest pose (arms hanging at the sides) with a
    // gentle sway, not in the skeleton's T-pose (all rotations zero).
    const restJoints = JSON.parse(fs.readFileSync(path.join(ROOT, 'crates', 'gesture-model', 'assets', 'rest_pose.json'), 'utf8')).joints;
    const rest = Object.values(restJoints).flat();
    const s1 = await status(page);
    const idle1 = s1.pose;
    // Software renderers draw a frame a second or slower: wait for frames, not for time.
    await page.waitForTimeout(500);
    const idle2 = (await waitForStatus(page, (st) => st.frames_rendered >= s1.frames_rendered + 2, 30_000, 'two more frames')).pose;
    assert.ok(maxAbsDiff(idle1, rest) < 0.1, `idle pose near the rest pose (max diff ${maxAbsDiff(idle1, rest)})`);
    assert.ok(maxAbsDiff(idle1, idle2) > 1e-4, 'and it sways');

    // The generator's GPU path agrees with the CPU reference (checked by the page at start).
    // Where the kernels disagree (a driver or a kernel bug), the page must notice, say so
    // and fall back to the CPU generator rather than animate garbage.
    const checked = await waitForStatus(page, (s) => s.gpu_check_max_diff !== null || s.notice, 60_000, 'GPU check');
    console.log(`# GPU generator vs CPU reference in the page: max diff ${checked.gpu_check_max_diff}, ${checked.check_gpu_ms?.toFixed(1)} ms vs ${checked.check_cpu_ms?.toFixed(1)} ms a chunk; using ${checked.generator}`);
    if (checked.gpu_check_max_diff !== null && checked.gpu_check_max_diff < 1e-3) {
      // Correct; the page runs it unless the CPU is much faster here (and then says so).
      if (checked.generator === 'cpu') assert.match(checked.notice, /slower here/);
    } else {
      // The page must not animate the wrong result...
      assert.equal(checked.generator, 'cpu');
      assert.match(checked.notice, /GPU generator/);
      // ...but on this browser's WebGPU (SwiftShader here) the kernels are meant to agree: a
      // disagreement is a kernel bug (one that went past WebGPU's 16 KiB of workgroup memory
      // gave max diff 3.2), not something to shrug off.
      assert.fail(`the WGSL generator disagrees with the CPU reference in the browser: ${checked.notice}`);
    }

    const png = await page.screenshot({ path: path.join(ARTIFACTS, 'page.png') });
    // The avatar view is the canvas left of the 330-px panel; the mannequin stands in its middle.
    const fg = await foregroundFraction(page, png, avatarRect(await status(page)));
    console.log(`# avatar covers ${(100 * fg).toFixed(1)}% of the centre of the view`);
    assert.ok(fg > 0.08, `the avatar is drawn (foreground ${fg})`);
    assert.deepEqual(errors, [], 'no console errors while loading');

    // A corrupt audio file: a readable rejection, an error in the page, and the app goes on.
    fs.writeFileSync(path.join(ARTIFACTS, 'corrupt.wav'), Buffer.from('RIFF....WAVEfmt this is not audio'));
    const audioError = await page.evaluate(() => window.gesticulate.loadAudio('__gen/corrupt.wav').then(() => null, (e) => e.message));
    assert.ok(audioError && /corrupt\.wav/.test(audioError), `bad audio rejected: ${audioError}`);
    let s = await status(page);
    assert.ok(s.error && s.error.includes('corrupt.wav'), 'the page shows the error');

    // A bad avatar: rejected with why, the default stays.
    fs.writeFileSync(path.join(ARTIFACTS, 'broken.glb'), Buffer.from('glTF not really a binary glTF'));
    const avatarError = await page.evaluate(() => window.gesticulate.loadAvatar('__gen/broken.glb').then(() => null, (e) => e.message));
    assert.ok(avatarError && /broken\.glb/.test(avatarError), `bad avatar rejected: ${avatarError}`);
    s = await status(page);
    assert.equal(s.avatar, 'default mannequin');

    // A real third-party avatar, dropped onto the page: retargeted and drawn; then back to
    // the default with one call.
    const other = dataFile('avatars/quaternius_male_suit.glb');
    if (other) {
      await page.evaluate(async (url) => {
        const bytes = await (await fetch(url)).arrayBuffer();
        const dt = new DataTransfer();
        dt.items.add(new File([bytes], 'quaternius_male_suit.glb', { type: 'model/gltf-binary' }));
        const canvas = document.getElementById('gesticulate-canvas');
        canvas.dispatchEvent(new DragEvent('dragover', { dataTransfer: dt, bubbles: true, cancelable: true }));
        canvas.dispatchEvent(new DragEvent('drop', { dataTransfer: dt, bubbles: true, cancelable: true }));
      }, '__data/avatars/quaternius_male_suit.glb');
      s = await waitForStatus(page, (st) => st.avatar === 'quaternius_male_suit.glb' || (st.error || '').includes('quaternius'), 60_000, 'the dropped avatar');
      assert.equal(s.error, null, `dropped avatar loads: ${s.error}`);
      const png3 = await page.screenshot({ path: path.join(ARTIFACTS, 'page-dropped-avatar.png') });
      const fg3 = await foregroundFraction(page, png3, avatarRect(s));
      assert.ok(fg3 > 0.05, `the dropped avatar is drawn (foreground ${fg3})`);
      await page.evaluate(() => window.gesticulate.resetAvatar());
      s = await status(page);
      assert.equal(s.avatar, 'default mannequin');
    } else {
      console.log('# ../shared/data/avatars/quaternius_male_suit.glb missing: avatar drop not tested');
    }

    // A VRM 0.x avatar whose bones are named "Left elbow" and so on: mapped through its
    // humanoid extension, and the page says so.
    if (dataFile('avatars/cryptovoxels.vrm')) {
      await page.evaluate(() => window.gesticulate.loadAvatar('__data/avatars/cryptovoxels.vrm'));
      s = await status(page);
      assert.equal(s.avatar, 'cryptovoxels.vrm');
      assert.match(s.avatar_mapping, /^VRM 0\.x humanoid; all 12 model joints mapped/);
      const png4 = await page.screenshot({ path: path.join(ARTIFACTS, 'page-vrm.png') });
      const fg4 = await foregroundFraction(page, png4, avatarRect(s));
      assert.ok(fg4 > 0.05, `the VRM avatar is drawn (foreground ${fg4})`);
      await page.evaluate(() => window.gesticulate.resetAvatar());
      s = await status(page);
      assert.match(s.avatar_mapping, /^bone names/);
    } else {
      console.log('# ../shared/data/avatars/cryptovoxels.vrm missing: VRM not tested');
    }

    // Still animating afterwards.
    const before = s.frames_rendered;
    await page.waitForTimeout(3000);
    s = await status(page);
    assert.ok(s.frames_rendered >= before + 2, 'frames keep coming after the errors');
    const png2 = await page.screenshot({ path: path.join(ARTIFACTS, 'page-after-errors.png') });
    assert.ok((await foregroundFraction(page, png2, avatarRect(await status(page)))) > 0.08, 'avatar still drawn');
    const unexpected = errors.filter((e) => !/corrupt|broken|decode|Failed to load resource/i.test(e));
    assert.deepEqual(unexpected, [], 'no console errors besides the expected ones');
  } finally {
    await browser.close();
    await server.close();
  }
});
