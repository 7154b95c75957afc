// Every frame of a run, kept in the browser (stepping back needs no request): frames are
// applied to the state before them the same way for every run, with a checkpoint every 64.
import { curvePoint } from "./curves.js";

const CHECKPOINT = 64;

function patch(rows, changes) {  // a copy of rows with [[index, value], ...] applied
  const out = rows ? rows.slice() : [];
  for (const [i, x] of changes) out[i] = x;
  return out;
}

// The tables a frame may carry, whole or as changed rows ("d" + name): the values, the
// policy, Q, and the overlays' tables.
const TABLES = ["V", "pi", "Q", "visits", "td_error", "greedy"];

function apply(prev, f) {
  const s = Object.assign({}, prev);
  s.id = f.id; s.kind = f.kind; s.note = f.note; s.iteration = f.iteration;
  s.step = f.step; s.tr = f.tr || null; s.updated = f.updated || [];
  s.before = {};  // each table this frame changed as it was before (an overlay draws the change)
  for (const name of TABLES) {
    if (f[name] || f["d" + name]) s.before[name] = prev[name];
    if (f[name]) s[name] = f[name];
    if (f["d" + name]) s[name] = patch(s[name], f["d" + name]);
  }
  if (f.m) s.m = f.m;
  if (f.arms) s.arms = f.arms;
  if (f.status) s.status = f.status;
  if (f.results) s.results = f.results;
  return s;
}

// Every frame of the run. A frame arrives as text and is parsed when it is first needed or
// in slices of a few milliseconds between the page's other work (digest): a stream's
// hundreds of frames, often delivered in one go, never hold the page for long.
class Timeline {
  constructor(curves) {
    this.raw = []; this.frames = []; this.checkpoints = [{ id: 0 }]; this.points = [];
    this.curves = curves || [];
    this.lo = Infinity; this.hi = -Infinity;  // the range of every V seen in the run
    // A curve declared live: frame i's partial point (or null), computed from the V rows of
    // the frames since the last point; V as the frames have left it so far.
    this.partials = []; this.liveV = null; this.sofar = null;
  }
  get count() { return this.raw.length; }  // frames received
  add(text) { this.raw.push(text); }
  newest() {  // the last frame received
    const n = this.raw.length;
    if (!n) return null;
    if (n <= this.frames.length) return this.frames[n - 1];
    if (!this._newest || this._newest.n !== n) this._newest = { n, f: JSON.parse(this.raw[n - 1]) };
    return this._newest.f;
  }
  // Parse the frames up to n (at most budget ms of it, when given); true when all are parsed.
  digest(n, budget) {
    const stop = Math.min(n, this.raw.length), t0 = performance.now();
    while (this.frames.length < stop) {
      const i = this.frames.length;
      this.push(JSON.parse(this.raw[i]));
      this.raw[i] = null;  // parsed: the text is no longer needed
      if (budget && performance.now() - t0 > budget) break;
    }
    return this.frames.length >= this.raw.length;
  }
  push(f) {
    this.frames.push(f);
    const n = this.frames.length;
    const widen = (v) => { if (v !== null && v !== undefined) { if (v < this.lo) this.lo = v; if (v > this.hi) this.hi = v; } };
    if (f.V) f.V.forEach(widen);
    if (f.dV) f.dV.forEach(([, v]) => widen(v));
    const p = curvePoint(this.curves, f);
    if (p) this.points.push(p);
    this.partials.push(this.partial(f));
    if (n % CHECKPOINT === 0) this.checkpoints.push(this.stateAt(n));
  }
  // The partial point of the declared live curves after frame f: the largest |change| in V of
  // the states updated since the last frame that carried a point; null on a frame with one.
  partial(f) {
    const live = this.curves.filter((c) => c.live === "max_abs_change");
    if (!live.length) return null;
    const rows = f.dV || (f.V && f.updated ? f.updated.map((i) => [i, f.V[i]]) : []);
    let big = this.sofar;
    if (!f.m && f.updated && f.updated.length && this.liveV) {
      for (const [i, v] of rows) {
        const old = this.liveV[i];
        if (v === null || old === null || old === undefined) continue;
        big = Math.max(big === null ? 0 : big, Math.abs(v - old));
      }
    }
    if (f.V) this.liveV = f.V.slice();
    else if (this.liveV) for (const [i, v] of rows) this.liveV[i] = v;
    if (f.m) { this.sofar = null; return null; }
    this.sofar = big;
    if (big === null) return null;
    const p = { frame: f.id, iteration: f.iteration, step: f.step, partial: true };
    for (const c of live) p[c.name] = big;
    return p;
  }
  partialAt(n) { this.digest(n); return this.partials[n - 1] || null; }  // after frame n (1-based)
  stateAt(n) {  // the state after frame n (1-based); frames before n are replayed
    if (n <= 0) return this.checkpoints[0];
    if (n > this.frames.length) this.digest(n);
    const last = this.last;  // playing forward: one frame on from the last state asked for
    if (last && last.n === n) return last.s;
    const k = Math.min(Math.floor(n / CHECKPOINT), this.checkpoints.length - 1);
    let i = k * CHECKPOINT, s = this.checkpoints[k];
    if (last && last.n <= n && last.n > i) { i = last.n; s = last.s; }
    for (; i < n; i++) s = apply(s, this.frames[i]);
    this.last = { n, s };
    return s;
  }
}

export { Timeline };
