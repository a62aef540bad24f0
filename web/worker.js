// The browser app's Web Worker: the same core as the page (grainlab.js), stepping the scene the
// page sends, so that the page's thread only draws and answers the panel (src/app/stepper.rs).
// The page posts {gen, kind, state, length, width} to step from a state file (or {gen} alone to
// stop); the worker posts {ready} once its core is loaded, then {gen, state, steps, ms, error?}:
// the newest state, stepped from what generation `gen` sent, with the steps and the wall time
// since the last one. It hands a state back only when the page has taken the last one (the page
// posts {want} as it takes it), so that no state is copied that the page would not draw, and
// steps on in between.
import init, { WorkerStepper } from './grainlab.js';

// Wall time of one slice of stepping (ms): the page's messages wait at most this.
const SLICE_MS = 20;
// Copying a state out costs as much as several steps of its grains; the worker hands one back
// no more often than ten times the last copy's time, so that it spends at most a tenth of its
// time on them (and the page as little decoding them).
let handEvery = SLICE_MS, lastHand = 0;

let latest = null;           // the newest scene (or stop) not yet taken
let wanted = true;           // whether the page has taken the last state handed back
onmessage = (e) => {
  if (e.data.want) { if (e.data.gen === gen) wanted = true; }
  else latest = e.data;
};

let stepper = null, gen = -1, active = false, steps = 0, ms = 0;
function take() {
  if (latest === null) return;
  const m = latest;
  latest = null;
  gen = m.gen;
  active = false;
  wanted = true;
  steps = 0;
  ms = 0;
  if (m.state === undefined) return;
  try {
    stepper.load(m.kind, m.state, m.length, m.width);
    active = true;
  } catch (err) {
    postMessage({ gen, state: m.state, steps: 0, ms: 0, error: String(err) });
  }
}

function loop() {
  take();
  if (active) {
    const t0 = performance.now();
    let error;
    try { steps += stepper.run(SLICE_MS); } catch (err) { error = String(err); }
    ms += performance.now() - t0;
    // A run that failed (its last good state kept) or is over waits for the page's next change,
    // its last state handed back.
    const over = error !== undefined || stepper.done();
    const now = performance.now();
    if ((wanted && now - lastHand >= handEvery) || over) {
      const state = stepper.state();
      lastHand = performance.now();
      handEvery = Math.max(SLICE_MS, 10 * (lastHand - now));
      postMessage({ gen, state, steps, ms, error }, [state.buffer]);
      wanted = false;
      steps = 0;
      ms = 0;
    }
    if (over) active = false;
  }
  // Stepping goes on at once (a message to itself: setTimeout's nested calls wait 4 ms or more),
  // after the page's messages have come in; idle, it looks for them every 15 ms.
  if (active) next.port2.postMessage(null); else setTimeout(loop, 15);
}
const next = new MessageChannel();
next.port1.onmessage = loop;

init().then(() => {
  stepper = new WorkerStepper();
  postMessage({ ready: true });
  loop();
}).catch((err) => postMessage({ failed: `the worker could not load the core: ${err}` }));
