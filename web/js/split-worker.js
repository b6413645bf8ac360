// The split helper (a module worker, started by gen-worker.js): the second worker of the CPU
// generator's single chunks, which runs the reverse direction of each GRU layer while the
// generation worker runs the forward one (crates/web-app/src/split.rs). The same wasm module,
// instantiated from the compiled WebAssembly.Module the generation worker posts first; every
// later message goes to the Rust side and gets one reply. Messages that arrive while the module
// is being instantiated wait in a queue.
import init, { splitWorkerMessage } from '../pkg/gesticulate.js';

let ready = false;
const waiting = [];

function deliver(data) {
  try {
    splitWorkerMessage(data);
  } catch (e) {
    self.postMessage({ type: 'split_failed', run: String(data && data.run ? data.run : 0), message: `the split helper failed: ${e && e.message ? e.message : e}` });
  }
}

self.onmessage = (event) => {
  const data = event.data;
  if (data && data.type === 'module') {
    init({ module_or_path: data.module }).then(
      () => {
        ready = true;
        for (const queued of waiting.splice(0)) deliver(queued);
      },
      (e) => self.postMessage({ type: 'split_failed', run: '0', message: `the split helper cannot start the wasm module: ${e && e.message ? e.message : e}` }),
    );
  } else if (ready) {
    deliver(data);
  } else {
    waiting.push(data);
  }
};
