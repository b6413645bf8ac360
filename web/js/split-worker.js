// The split helper (a module worker, started by gen-worker.js): the second worker of the CPU
// generator's single chunks, which runs the reverse direction of each GRU layer while the
// generation worker runs the forward one (crates/web-app/src/split.rs). The same wasm module,
// instantiated from the compiled WebAssembly.Module the generation worker posts first; every
// later message goes to the Rust side and gets one reply (wasm-worker.js queues what arrives
// before the module is ready).
import init, { splitWorkerMessage } from '../pkg/gesticulate.js';
import { reason, serveWasmWorker } from './wasm-worker.js';

serveWasmWorker(init, {
  deliver(data) {
    try {
      splitWorkerMessage(data);
    } catch (e) {
      self.postMessage({ type: 'split_failed', run: String(data && data.run ? data.run : 0), message: `the split helper failed: ${reason(e)}` });
    }
  },
  failed: (why) => self.postMessage({ type: 'split_failed', run: '0', message: `the split helper cannot start the wasm module: ${why}` }),
});
