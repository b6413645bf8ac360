// Shared set-up of the browser tests: a static server for web/dist (plus the shared test
// assets under /__data/ and generated files under /__gen/), and headless Chromium (the system
// one, driven by playwright-core) with or without WebGPU.
import http from 'node:http';
import fs from 'node:fs';
import path from 'node:path';
import { fileURLToPath } from 'node:url';
import { chromium } from 'playwright-core';

const HERE = path.dirname(fileURLToPath(import.meta.url));
export const ROOT = path.resolve(HERE, '..', '..');
export const DIST = path.join(ROOT, 'web', 'dist');
/// Third-party test assets (speech, avatars) live beside the project, never inside it
/// (`GESTICULATE_DATA_DIR` moves them).
export const DATA = process.env.GESTICULATE_DATA_DIR
  ? path.resolve(process.env.GESTICULATE_DATA_DIR)
  : path.resolve(ROOT, '..', 'shared', 'data');
/// Screenshots, downloads and generated audio.
export const ARTIFACTS = path.join(ROOT, 'target', 'web-tests');
fs.mkdirSync(ARTIFACTS, { recursive: true });

export const CHROMIUM = process.env.CHROMIUM || '/usr/bin/chromium';

const MIME = {
  '.html': 'text/html; charset=utf-8',
  '.js': 'text/javascript',
  '.mjs': 'text/javascript',
  '.wasm': 'application/wasm',
  '.json': 'application/json',
  '.glb': 'model/gltf-binary',
  '.safetensors': 'application/octet-stream',
  '.wav': 'audio/wav',
  '.ogg': 'audio/ogg',
  '.flac': 'audio/flac',
  '.mp3': 'audio/mpeg',
  '.png': 'image/png',
};

export function hasDist() {
  return fs.existsSync(path.join(DIST, 'index.html')) && fs.existsSync(path.join(DIST, 'pkg'));
}

/// A shared asset's path, or null (the test skips) where it is absent; under
/// GESTICULATE_REQUIRE_DATA=1 (scripts/test.sh) an absent asset is an error instead.
export function dataFile(rel) {
  const p = path.join(DATA, rel);
  if (fs.existsSync(p)) return p;
  if (process.env.GESTICULATE_REQUIRE_DATA === '1') {
    throw new Error(`GESTICULATE_REQUIRE_DATA=1 but the shared test asset ${rel} is absent (looked in ${DATA})`);
  }
  return null;
}

/// Serves web/dist at /, ../shared/data at /__data/, target/web-tests at /__gen/.
export async function serve() {
  const roots = [
    ['/__data/', DATA],
    ['/__gen/', ARTIFACTS],
    ['/', DIST],
  ];
  const server = http.createServer((req, res) => {
    const url = new URL(req.url, 'http://localhost');
    const pathname = decodeURIComponent(url.pathname);
    for (const [prefix, dir] of roots) {
      if (!pathname.startsWith(prefix)) continue;
      let file = path.join(dir, pathname.slice(prefix.length));
      if (!file.startsWith(dir)) break;
      if (fs.existsSync(file) && fs.statSync(file).isDirectory()) file = path.join(file, 'index.html');
      if (!fs.existsSync(file)) break;
      res.writeHead(200, { 'content-type': MIME[path.extname(file)] || 'application/octet-stream' });
      fs.createReadStream(file).pipe(res);
      return;
    }
    res.writeHead(404, { 'content-type': 'text/plain' });
    res.end('not found');
  });
  await new Promise((resolve) => server.listen(0, '127.0.0.1', resolve));
  const { port } = server.address();
  return { url: `http://127.0.0.1:${port}/`, close: () => new Promise((r) => server.close(r)) };
}

const COMMON_FLAGS = [
  '--no-sandbox',
  '--disable-background-networking',
  '--disable-component-update',
  '--disable-sync',
  '--no-first-run',
  '--disable-quic',
  '--autoplay-policy=no-user-gesture-required',
];
/// WebGPU on SwiftShader in headless Chromium needs all of these.
const WEBGPU_FLAGS = [
  '--enable-unsafe-webgpu',
  '--enable-features=Vulkan',
  '--use-vulkan=swiftshader',
  '--use-angle=swiftshader',
];

/// Launches Chromium with a fresh profile. `webgpu: false` leaves WebGPU off (WebGL2 only);
/// `fakeMic` is a WAV played as the microphone.
export async function launch({ webgpu = true, fakeMic = null } = {}) {
  const args = [...COMMON_FLAGS];
  if (webgpu) args.push(...WEBGPU_FLAGS);
  else args.push('--use-angle=swiftshader');
  if (fakeMic) {
    args.push(
      '--use-fake-ui-for-media-stream',
      '--use-fake-device-for-media-stream',
      `--use-file-for-fake-audio-capture=${fakeMic}`,
    );
  }
  const userDataDir = fs.mkdtempSync(path.join(ARTIFACTS, 'profile-'));
  const context = await chromium.launchPersistentContext(userDataDir, {
    executablePath: CHROMIUM,
    headless: true,
    args,
    viewport: { width: 960, height: 540 },
    acceptDownloads: true,
  });
  const close = async () => {
    await context.close();
    fs.rmSync(userDataDir, { recursive: true, force: true });
  };
  return { context, close };
}

/// Opens the page and waits for window.gesticulate; collects console errors and page errors.
export async function openPage(context, baseUrl, query = '') {
  const page = context.pages()[0] || (await context.newPage());
  const errors = [];
  page.on('console', (msg) => {
    if (msg.type() === 'error') errors.push(msg.text());
  });
  page.on('pageerror', (err) => errors.push(String(err)));
  const t0 = Date.now();
  await page.goto(baseUrl + query);
  await page.waitForFunction(() => (window.gesticulate && window.gesticulate.status) || window.gesticulateStartError, null, {
    timeout: 60_000,
  });
  const startError = await page.evaluate(() => window.gesticulateStartError || null);
  if (startError) throw new Error(`the page did not start: ${startError}`);
  return { page, errors, t0 };
}

export async function status(page) {
  return page.evaluate(() => window.gesticulate.status());
}

/// Polls `predicate(status)` until it holds or `timeoutMs` passes; returns the last status.
export async function waitForStatus(page, predicate, timeoutMs, what) {
  const until = Date.now() + timeoutMs;
  let s;
  while (Date.now() < until) {
    s = await status(page);
    if (predicate(s)) return s;
    await new Promise((r) => setTimeout(r, 100));
  }
  throw new Error(`timed out waiting for ${what}; last status: ${JSON.stringify({ ...s, pose: undefined })}`);
}

/// Fraction of pixels in `rect` of a PNG screenshot that differ from the background, where
/// the background of a row is taken at that row's left edge (the backdrop is a vertical
/// gradient, constant along a row). Decoded in the page with a 2D canvas.
export async function foregroundFraction(page, png, rect) {
  return page.evaluate(
    async ({ b64, rect }) => {
      const img = new Image();
      img.src = 'data:image/png;base64,' + b64;
      await img.decode();
      const c = document.createElement('canvas');
      c.width = img.width;
      c.height = img.height;
      const g = c.getContext('2d');
      g.drawImage(img, 0, 0);
      const { data } = g.getImageData(0, 0, img.width, img.height);
      let differ = 0;
      let total = 0;
      for (let y = rect.y; y < rect.y + rect.h; y += 2) {
        const bg = (y * img.width + rect.x) * 4;
        for (let x = rect.x; x < rect.x + rect.w; x += 2) {
          const i = (y * img.width + x) * 4;
          const d =
            Math.abs(data[i] - data[bg]) + Math.abs(data[i + 1] - data[bg + 1]) + Math.abs(data[i + 2] - data[bg + 2]);
          if (d > 45) differ += 1;
          total += 1;
        }
      }
      return differ / total;
    },
    { b64: png.toString('base64'), rect },
  );
}

/// The middle of the avatar view (status().view_rect), where the figure stands.
export function avatarRect(st) {
  const [x, y, w, h] = st.view_rect;
  return { x: Math.round(x + w * 0.2), y: Math.round(y + h * 0.08), w: Math.round(w * 0.6), h: Math.round(h * 0.84) };
}

export function maxAbsDiff(a, b) {
  let m = 0;
  for (let i = 0; i < Math.min(a.length, b.length); i += 1) m = Math.max(m, Math.abs(a[i] - b[i]));
  return m;
}
