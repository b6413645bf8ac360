// Where a frame goes: for a few seconds of the page, idle or while a file plays, prints the
// CPU time of every Chromium thread (from /proc on Linux: SwiftShader's rasteriser threads in
// the GPU process do not show in traces), then records a Chromium trace (DevTools protocol,
// `Tracing` domain) and prints per thread the busy time and the events that take it.
// Figures, not assertions. Run after scripts/build-web.sh:
//   node web/bench/frame_trace.mjs [webgpu|webgl2] [idle|file] [QUERY]
// QUERY turns parts of the page off or changes them, e.g. '?off=panel', '?off=avatar',
// '?off=plot', '?msaa=4', '?render_scale=0.25', '?skinning=cpu', '?generator=cpu'. The raw
// trace is kept in target/web-tests/trace.json (chrome://tracing or Perfetto open it).
import fs from 'node:fs';
import path from 'node:path';
import { ARTIFACTS, dataFile, serve, launch, openPage, status, waitForStatus } from '../tests/harness.mjs';

const [which = 'webgpu', mode = 'idle', query = ''] = process.argv.slice(2);
if (!['webgpu', 'webgl2'].includes(which) || !['idle', 'file'].includes(mode)) {
  console.error('usage: node web/bench/frame_trace.mjs [webgpu|webgl2] [idle|file] [QUERY]');
  process.exit(2);
}
const SECONDS = 5;

/// CPU ticks (1/100 s) per Chromium thread, keyed `pid/tid`, labelled `process type: thread`.
function threadTicks() {
  const out = new Map();
  if (!fs.existsSync('/proc/self/task')) return out;
  for (const pid of fs.readdirSync('/proc').filter((p) => /^\d+$/.test(p))) {
    try {
      const cmd = fs.readFileSync(`/proc/${pid}/cmdline`, 'utf8');
      if (!cmd.includes('chrom')) continue;
      const type = (cmd.match(/--type=([a-z-]+)/) || [null, 'browser'])[1];
      for (const tid of fs.readdirSync(`/proc/${pid}/task`)) {
        const stat = fs.readFileSync(`/proc/${pid}/task/${tid}/stat`, 'utf8');
        const name = stat.slice(stat.indexOf('(') + 1, stat.lastIndexOf(')'));
        const fields = stat.slice(stat.lastIndexOf(')') + 2).split(' ');
        out.set(`${pid}/${tid}`, { label: `${type}: ${name}`, ticks: Number(fields[11]) + Number(fields[12]) });
      }
    } catch {
      // The process or thread ended meanwhile.
    }
  }
  return out;
}

/// Prints the share of one core each thread used between two `threadTicks()` snapshots.
function printCpu(before, after, ms) {
  const perLabel = new Map();
  for (const [key, { label, ticks }] of after) {
    perLabel.set(label, (perLabel.get(label) ?? 0) + ticks - (before.get(key)?.ticks ?? 0));
  }
  const rows = [...perLabel].filter(([, t]) => t > 0).sort((a, b) => b[1] - a[1]);
  const total = rows.reduce((sum, [, t]) => sum + t, 0);
  console.log(`CPU over ${ms} ms: ${((total * 1000) / ms).toFixed(0)}% of one core in all`);
  for (const [label, t] of rows.slice(0, 8)) console.log(`  ${((t * 1000) / ms).toFixed(0).padStart(4)}%  ${label}`);
}
const CATEGORIES = [
  'toplevel',
  'devtools.timeline',
  'disabled-by-default-devtools.timeline',
  'disabled-by-default-devtools.timeline.frame',
  'blink',
  'gpu',
  'v8',
  'viz',
  'cc',
  '__metadata',
].join(',');

async function record(page, ms) {
  const cdp = await page.context().newCDPSession(page);
  const events = [];
  cdp.on('Tracing.dataCollected', (m) => events.push(...m.value));
  const done = new Promise((resolve) => cdp.once('Tracing.tracingComplete', resolve));
  await cdp.send('Tracing.start', { categories: CATEGORIES, transferMode: 'ReportEvents' });
  await page.waitForTimeout(ms);
  await cdp.send('Tracing.end');
  await done;
  return events;
}

/// Busy time per thread (top-level events only: nested ones are inside them) and, per thread,
/// the event names with the most self time.
function summarise(events, ms) {
  const names = new Map();
  for (const e of events) {
    if (e.ph === 'M' && e.name === 'thread_name') names.set(`${e.pid}:${e.tid}`, e.args.name);
    if (e.ph === 'M' && e.name === 'process_name') names.set(`${e.pid}`, e.args.name);
  }
  const byThread = new Map();
  for (const e of events) {
    if (e.ph !== 'X' || typeof e.dur !== 'number') continue;
    const key = `${e.pid}:${e.tid}`;
    if (!byThread.has(key)) byThread.set(key, []);
    byThread.get(key).push(e);
  }
  const rows = [];
  for (const [key, list] of byThread) {
    list.sort((a, b) => a.ts - b.ts || b.dur - a.dur);
    // Self time: each event's duration less its direct children's.
    const self = new Map();
    const stack = [];
    let busy = 0;
    for (const e of list) {
      while (stack.length && stack.at(-1).ts + stack.at(-1).dur <= e.ts) stack.pop();
      if (stack.length) {
        const parent = stack.at(-1);
        self.set(parent, (self.get(parent) ?? parent.dur) - e.dur);
      } else {
        busy += e.dur;
      }
      self.set(e, self.get(e) ?? e.dur);
      stack.push(e);
    }
    const perName = new Map();
    for (const [e, us] of self) perName.set(e.name, (perName.get(e.name) ?? 0) + us);
    const pid = key.split(':')[0];
    rows.push({ thread: `${names.get(pid) ?? pid} / ${names.get(key) ?? key}`, busy, perName });
  }
  rows.sort((a, b) => b.busy - a.busy);
  for (const r of rows.slice(0, 10)) {
    console.log(`${r.thread}: busy ${(r.busy / 1000).toFixed(0)} ms of ${ms} (${((100 * r.busy) / 1000 / ms).toFixed(0)}%)`);
    const top = [...r.perName].sort((a, b) => b[1] - a[1]).slice(0, 8);
    for (const [name, us] of top) console.log(`    ${(us / 1000).toFixed(0).padStart(6)} ms  ${name}`);
  }
}

const server = await serve();
const browser = await launch({ webgpu: which === 'webgpu' });
try {
  const { page } = await openPage(browser.context, server.url, query);
  const first = await waitForStatus(page, (s) => s.first_frame_ms !== null, 60_000, 'first frame');
  console.log(`[${which} ${mode} ${query}] generator ${first.generator}, render scale ${first.render_scale}, skinning ${first.gpu_skinning ? 'gpu' : 'cpu'}, ${first.msaa_samples} samples per pixel`);
  await page.waitForTimeout(3000);
  if (mode === 'file') {
    const speech = dataFile('speech/reading_short.wav');
    if (!speech) throw new Error('../shared/data/speech/reading_short.wav is missing');
    await page.evaluate((u) => window.gesticulate.loadAudio(u), '__data/speech/reading_short.wav');
  }
  const c0 = threadTicks();
  const s0 = await status(page);
  const u0 = Date.now();
  await page.waitForTimeout(SECONDS * 1000);
  const s1 = await status(page);
  const cpuMs = Date.now() - u0;
  console.log(`${(((s1.frames_rendered - s0.frames_rendered) * 1000) / cpuMs).toFixed(1)} fps untraced`);
  printCpu(c0, threadTicks(), cpuMs);
  const a = await status(page);
  const t0 = Date.now();
  const events = await record(page, SECONDS * 1000);
  const b = await status(page);
  const ms = Date.now() - t0;
  console.log(`${(((b.frames_rendered - a.frames_rendered) * 1000) / ms).toFixed(1)} fps while tracing (${events.length} events)`);
  fs.writeFileSync(path.join(ARTIFACTS, 'trace.json'), JSON.stringify({ traceEvents: events }));
  summarise(events, ms);
} finally {
  await browser.close();
  await server.close();
}
