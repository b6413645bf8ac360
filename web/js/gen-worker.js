// The generation worker (a module worker, started by main.js): the page's own wasm module,
// instantiated here from the compiled WebAssembly.Module the page posts first (so it is
// fetched and inflated once), then every message goes to the Rust side
// (crates/web-app/src/gen_worker.rs), which analyses audio and runs the generators. Thin glue
// only (wasm-worker.js queues what arrives before the module is ready).
//
// It starts the split helper (split-worker.js), a nested worker with the same module, which
// the CPU generator's single chunks can share their GRU directions with; where nested workers
// are not available the CPU generator runs here alone.
import init, { genWorkerMessage, genWorkerSplitHelper } from '../pkg/gesticulate.js';
import { reason, serveWasmWorker } from './wasm-worker.js';

function startSplitHelper(module) {
  if (typeof Worker === 'undefined') return;
  try {
    const helper = new Worker(new URL('./split-worker.js', import.meta.url), { type: 'module' });
    helper.postMessage({ type: 'module', module });
    genWorkerSplitHelper(helper);
  } catch (e) {
    console.warn(`gesticulate worker: no split helper (${reason(e)}); the CPU generator runs on one worker`);
  }
}

serveWasmWorker(init, {
  deliver(data) {
    try {
      genWorkerMessage(data);
    } catch (e) {
      // The page waits for the model at start: a failure then is a failed load.
      const type = data && data.type === 'init' ? 'load_failed' : 'error';
      self.postMessage({ type, message: `the generation worker failed: ${reason(e)}` });
    }
  },
  started: startSplitHelper,
  failed: (why) => self.postMessage({ type: 'load_failed', message: `the generation worker cannot start the wasm module: ${why}` }),
});
