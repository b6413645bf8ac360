// Boots the wasm app and exposes its automation API as window.gesticulate. Thin glue only:
// every call goes straight to the Rust side, which holds all the state. The module is compiled
// once and shared with the generation worker (js/gen-worker.js), which analyses the audio and
// runs the generator off this thread; the model's weights go to it through the Rust side.
import init, * as wasm from '../pkg/gesticulate.js';

const boot = document.getElementById('boot');

/// Fetches one of the large files that scripts/build-web.sh stores gzip-compressed as
/// `url + '.gz'` (the wasm module, the model weights, the mannequin) and inflates it here, so
/// the first load is small on any static host, whatever its compression settings. A server
/// that sends the file with `Content-Encoding: gzip` has had the browser inflate it already:
/// only bytes that start with gzip's magic number are inflated.
async function fetchInflated(url) {
  const res = await fetch(url + '.gz');
  if (!res.ok) throw new Error(`${url}.gz: HTTP ${res.status} ${res.statusText}`);
  const bytes = new Uint8Array(await res.arrayBuffer());
  if (bytes[0] !== 0x1f || bytes[1] !== 0x8b) return bytes;
  if (typeof DecompressionStream === 'undefined') {
    throw new Error('this browser cannot inflate gzip (DecompressionStream); please use a current browser');
  }
  const stream = new Blob([bytes]).stream().pipeThrough(new DecompressionStream('gzip'));
  return new Uint8Array(await new Response(stream).arrayBuffer());
}

/// A `blob:` address of the inflated file, for the wasm side to fetch like any other.
async function inflatedUrl(url) {
  return URL.createObjectURL(new Blob([await fetchInflated(url)]));
}

async function main() {
  const [wasmBytes, weights, avatarUrl] = await Promise.all([
    fetchInflated('pkg/gesticulate_bg.wasm'),
    fetchInflated('model/default.safetensors'),
    inflatedUrl('avatar/mannequin.glb'),
  ]);
  const module = await WebAssembly.compile(wasmBytes);
  const worker = new Worker(new URL('./gen-worker.js', import.meta.url), { type: 'module' });
  worker.postMessage({ type: 'module', module });
  await init({ module_or_path: module });
  const canvas = document.getElementById('gesticulate-canvas');
  // wgpu does not see the WebGPU adapter's description; the page shows it and uses it to spot
  // software renderers (SwiftShader), where the avatar is drawn at a lower resolution.
  let adapterInfo = '';
  try {
    const adapter = navigator.gpu ? await navigator.gpu.requestAdapter() : null;
    const info = (adapter && adapter.info) || {};
    adapterInfo = [info.vendor, info.architecture, info.description].filter(Boolean).join(' / ');
  } catch (e) {
    adapterInfo = '';
  }
  await wasm.start(canvas, 'model/default.json', weights, avatarUrl, adapterInfo, worker);
  URL.revokeObjectURL(avatarUrl);
  boot.remove();
  // Every function returns a promise that rejects with a readable Error on failure.
  window.gesticulate = {
    status: async () => JSON.parse(wasm.status()),
    setSeed: (n) => wasm.setSeed(n),
    setEnergy: (x) => wasm.setEnergy(x),
    loadAudio: (url) => wasm.loadAudio(url),
    loadAvatar: (url) => wasm.loadAvatar(url),
    resetAvatar: () => wasm.resetAvatar(),
    startMic: () => wasm.startMic(),
    stopMic: async () => wasm.stopMic(),
    poseAt: async (t) => Array.from(wasm.poseAt(t)),
    seek: async (t) => wasm.seek(t),
    exportBvh: async () => wasm.exportBvh(),
    exportGlb: async () => wasm.exportGlb(),
    startRecording: async () => wasm.startRecording(),
    stopRecording: () => wasm.stopRecording(),
    exportWav: async () => wasm.exportWav(),
  };
  window.dispatchEvent(new Event('gesticulate-ready'));
}

main().catch((e) => {
  console.error('Gesticulate failed to start:', e);
  boot.textContent = 'Gesticulate could not start: ' + (e && e.message ? e.message : e);
  boot.className = 'error';
  window.gesticulateStartError = String(e && e.message ? e.message : e);
});
