// AudioWorklet processor that only forwards the microphone's samples (the wasm app does all
// the analysis). Render quanta of 128 frames are gathered into 256-sample messages (5.3 ms at
// 48 kHz), so batching adds next to nothing to the live latency, and they go straight to the
// generation worker on the MessagePort the page hands over at start (`{ port }`), not
// through the page's main thread, which may be busy drawing. Each says where its first sample
// is on the audio clock (`frame`: the AudioContext's `currentFrame` of that sample), so the
// worker and the page place the live motion on that clock. The page hears, every 8 blocks,
// the level for its meter, the samples sent and the clock position of the first one.
const BLOCK = 256;
const REPORT_EVERY = 8;

class ForwardSamples extends AudioWorkletProcessor {
  constructor() {
    super();
    this.block = new Float32Array(BLOCK);
    this.filled = 0;
    this.frame = 0;
    this.worker = null;
    this.waiting = []; // blocks recorded before the worker's port arrived
    this.start = null;
    this.sent = 0;
    this.blocks = 0;
    this.energy = 0;
    this.port.onmessage = (event) => {
      if (event.data && event.data.port) {
        this.worker = event.data.port;
        for (const m of this.waiting.splice(0)) this.worker.postMessage(m, [m.samples.buffer]);
      }
    };
  }

  send(samples, frame) {
    const message = { samples, frame };
    if (this.worker) this.worker.postMessage(message, [samples.buffer]);
    else this.waiting.push(message);
  }

  process(inputs) {
    const channel = inputs[0] && inputs[0][0];
    if (channel) {
      let offset = 0;
      while (offset < channel.length) {
        if (this.filled === 0) this.frame = currentFrame + offset;
        const n = Math.min(channel.length - offset, this.block.length - this.filled);
        this.block.set(channel.subarray(offset, offset + n), this.filled);
        this.filled += n;
        offset += n;
        if (this.filled === this.block.length) {
          for (const v of this.block) this.energy += v * v;
          if (this.start === null) this.start = this.frame;
          this.sent += BLOCK;
          this.send(this.block, this.frame);
          this.block = new Float32Array(BLOCK);
          this.filled = 0;
          this.blocks += 1;
          if (this.blocks % REPORT_EVERY === 1) {
            const level = Math.sqrt(this.energy / (BLOCK * Math.min(this.blocks, REPORT_EVERY)));
            this.port.postMessage({ level, start: this.start, sent: this.sent });
            this.energy = 0;
          }
        }
      }
    }
    return true;
  }
}

registerProcessor('gesticulate-forward-samples', ForwardSamples);
