// Boots the wasm app and exposes its automation API as window.gesticulate. Thin glue only:
// every call goes straight to the Rust side, which holds all the state.
import init, * as wasm from '../pkg/gesticulate.js';

const boot = document.getElementById('boot');

async function main() {
  await init();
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
  await wasm.start(canvas, 'model/default.json', 'model/default.safetensors', 'avatar/mannequin.glb', adapterInfo);
  boot.remove();
  // Every function returns a promise that rejects with a readable Error on failure.
  window.gesticulate = {
    status: async () => JSON.parse(wasm.status()),
    setSeed: (n) => wasm.setSeed(n),
    loadAudio: (url) => wasm.loadAudio(url),
    loadAvatar: (url) => wasm.loadAvatar(url),
    resetAvatar: () => wasm.resetAvatar(),
    startMic: () => wasm.startMic(),
    stopMic: async () => wasm.stopMic(),
    poseAt: async (t) => Array.from(wasm.poseAt(t)),
    seek: async (t) => wasm.seek(t),
    exportBvh: async () => wasm.exportBvh(),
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
