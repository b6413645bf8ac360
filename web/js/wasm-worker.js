// What both of the page's workers (gen-worker.js, split-worker.js) do with their messages: the
// first one carries the compiled WebAssembly.Module (compiled once, by the page), which they
// instantiate; every later one goes to `deliver`. Messages that arrive while the module is
// being instantiated wait in a queue. `started(module)` runs once the module is ready, before
// the queue is delivered; `failed(reason)` where it cannot be instantiated.

/// The readable part of a thrown value.
export const reason = (e) => (e && e.message ? e.message : String(e));

export function serveWasmWorker(init, { deliver, started = () => {}, failed }) {
  let ready = false;
  const waiting = [];
  self.onmessage = (event) => {
    const data = event.data;
    if (data && data.type === 'module') {
      init({ module_or_path: data.module }).then(
        () => {
          ready = true;
          started(data.module);
          for (const queued of waiting.splice(0)) deliver(queued);
        },
        (e) => failed(reason(e)),
      );
    } else if (ready) {
      deliver(data);
    } else {
      waiting.push(data);
    }
  };
}
