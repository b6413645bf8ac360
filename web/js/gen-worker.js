// The generation worker (a module worker, started by main.js): the page's own wasm module,
// instantiated here from the compiled WebAssembly.Module the page posts first (so it is
// fetched and inflated once), then every message goes to the Rust side
// (crates/web-app/src/gen_worker.rs), which analyses audio and runs the generators. Thin glue
// only: messages that arrive while the module is being instantiated wait in a queue.
import init, { genWorkerMessage } from '../pkg/gesticulate.js';

let ready = false;
const waiting = [];

function deliver(data) {
  try {
    genWorkerMessage(data);
  } catch (e) {
    // The page waits for the model at start: a failure then is a failed load.
    const type = data && data.type === 'init' ? 'load_failed' : 'error';
    self.postMessage({ type, message: `the generation worker failed: ${e && e.message ? e.message : e}` });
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
      (e) => self.postMessage({ type: 'load_failed', message: `the generation worker cannot start the wasm module: ${e && e.message ? e.message : e}` }),
    );
  } else if (ready) {
    deliver(data);
  } else {
    waiting.push(data);
  }
};
