// One run on a page: its stream read into a timeline, its view (the module its env's view
// kind names) drawn at a frame, its note and legend; for /lab and /compare alike.
import { thousands } from "./curves.js";
import { show, sizeOf } from "./figure.js";
import { readEvents } from "./stream.js";
import { Timeline } from "./timeline.js";

// The module that draws each view kind (static/js/views/<kind>.js), from the map the page's
// meta rlc-views holds (the server lists the folder), loaded the first time a run needs it.
// A module's default export is a function (env, state, opts, timeline) -> {data, layout,
// height?}; it may also export legend(env, state, timeline, view) -> the legend's HTML (view: the
// toggles, {values, q, overlays}).
const VIEWS = JSON.parse((document.querySelector("meta[name=rlc-views]") || { content: "{}" }).content);
const loading = new Map();
function viewModule(kind) {
  if (!loading.has(kind)) loading.set(kind, VIEWS[kind] ? import(VIEWS[kind]) : Promise.reject(new Error(`no view ${kind}`)));
  return loading.get(kind);
}

class RunView {
  constructor(el, opts) {
    this.el = el; this.opts = opts || {};
    this.query = el.dataset.query;
    // a view that shows only a run's last frame and its curves asks for fewer frames (one in
    // opts.every); the curves then come whole from the run's result, recorded by the server
    const thin = this.opts.every && !/(^|&)every=/.test(this.query);
    this.streamQuery = thin ? `${this.query}&every=${this.opts.every}` : this.query;
    this.timeline = new Timeline(); this.env = null; this.done = false;
    this.gridEl = el.querySelector("#grid-plot, [data-role=grid]");
    this.noteEl = el.querySelector("#frame-note, [data-role=note]");
    this.legendEl = el.querySelector("[data-role=legend]");
    this.connect();
  }
  // The run's stream (stream.js): a stream cut before its done event resumes after the last
  // frame received; a busy server (503) is asked again.
  connect() {
    const resume = () => { if (!this.done && !this.failure) this.retry(); };
    // a restarted run's old stream is cut and heard no more
    const gen = this.generation = (this.generation || 0) + 1, mine = (f) => (...a) => { if (gen === this.generation) f(...a); };
    this.abort = new AbortController();
    readEvents("/api/runs/stream?" + this.streamQuery, this.timeline.count, {
      events: mine((list) => this.events(list)), refused: mine((message) => this.fail(message)),
      busy: mine(() => this.retry()), cut: mine(resume), signal: this.abort.signal,
    });
  }
  // The same view on another run (an edited world, a dragged parameter): opts.end shows its
  // last frame when it has come, opts.play plays it from its start (lab.js: run:restarted).
  restart(query, opts) {
    if (this.abort) this.abort.abort();
    const thin = this.streamQuery.slice(this.query.length);  // "&every=N" of a view that asked for it
    this.query = query; this.streamQuery = query + thin; this.el.dataset.query = query;
    this.timeline = new Timeline(this.timeline.curves);
    Object.assign(this, { done: false, failure: null, summary: null, fullPoints: null, runCurves: null, retries: 0 });
    this.connect();
    this.el.dispatchEvent(new CustomEvent("run:restarted", { bubbles: true, detail: Object.assign({ query }, opts) }));
  }
  // A state drawn instead of the timeline's ({env, st, timeline}: a what-if's answer,
  // an edited world), until set to null.
  setOverride(o) { this.override = o; this.overrides = (this.overrides || 0) + 1; }
  // Cells the page marks on every frame drawn ([{cells, color, width, size, text?}], views/grid.js).
  setMarks(marks) { this.marks = marks; this.overrides = (this.overrides || 0) + 1; }
  events(list) {  // complete events: meta, frames, done or error
    let frames = false;
    for (const { event, data, id } of list) {
      if (event === "frame") {
        // a resumed stream repeats nothing, but be safe (the event's id is the frame's)
        if (id && Number(id) <= this.timeline.count) continue;
        this.timeline.add(data); frames = true;
      } else if (event === "meta") this.onMeta(JSON.parse(data));
      else if (event === "done") this.onDone(JSON.parse(data));
      else if (event === "error") this.fail(JSON.parse(data).message);
    }
    if (frames) this.digestSoon();  // which says "changed" once for all the frames of a delivery
  }
  fail(message) { this.failure = message; this.changed(); }
  retry() {  // a few times, 5 s apart; frames already here are not asked for again
    this.retries = (this.retries || 0) + 1;
    if (this.retries <= 6) {
      this.busy = `The server is busy; trying again in 5 s (${this.retries}/6)…`;
      setTimeout(() => { this.busy = null; this.connect(); }, 5000);
    } else { this.busy = null; this.failure = "the stream could not be opened"; }
    this.changed();
  }
  onMeta(meta) {
    this.env = meta.env; this.meta = meta;
    this.timeline.curves = meta.algorithm.curves;
    // nothing is drawn until the view's module is here (null: none), so all appears at once
    viewModule(meta.env.view).then((m) => m, () => null).then((m) => { this.view = m; this.changed(); });
    this.el.querySelectorAll("[data-view-option]").forEach((x) => {
      const want = x.dataset.viewOption;
      const show = want === meta.env.view || (want === "states" && meta.env.states);
      // the toolbar keeps the room of what it does not show, so nothing below it moves
      if (x.classList.contains("reserve")) x.style.visibility = show ? "visible" : "hidden";
      else x.hidden = !show;
    });
    this.fitGrid();
    this.el.dispatchEvent(new CustomEvent("run:meta", { bubbles: true, detail: meta }));
  }
  onDone(summary) {
    this.done = true; this.summary = summary; this.changed();
    // With every > 1 the frames skip sweeps or episodes; the curves then come whole from
    // the result of the same run (same query, so the same numbers).
    // A curve with per-run lines (Curve.runs) gets them from the result too.
    const perRun = this.meta && this.meta.algorithm.curves.some((c) => c.runs);
    if (this.meta && (this.meta.spec.every > 1 || perRun)) this.fetchCurves(!(this.meta.spec.every > 1));
  }
  // A wide view (as the environment's layout says: panels side by side, a grid much wider
  // than tall) gets the full width; a grid, a height that fits.
  fitGrid() {
    const layout = (this.env && this.env.layout) || {};
    const plots = this.el.querySelector(".plots");
    if (layout.wide && plots) plots.classList.add("wide-env");
    if (!layout.shape || !this.gridEl) return;
    if (this.gridEl.classList.contains("shaped")) return;  // the page came with its height (app.css)
    const [rows, cols] = layout.shape;
    const w = this.gridEl.clientWidth - (this.opts.small ? 10 : 70);
    const h = Math.round(Math.min(this.opts.small ? 300 : 560, w * rows / cols + (this.opts.small ? 24 : 60)));
    const oneColumn = plots && getComputedStyle(plots).gridTemplateColumns.split(" ").length === 1;
    if (layout.fit || oneColumn) {
      this.gridEl.style.minHeight = "0";  // the box's usual minimum would leave it half empty
      this.gridEl.style.height = Math.max(160, h) + "px";
    }
  }
  fetchCurves(runsOnly) {
    this.fetching = true;
    const settle = () => { this.fetching = false; };
    fetch("/api/runs/result?" + this.streamQuery).then((r) => (r.ok ? r.json() : null)).then((body) => {
      settle();
      if (!body) { this.changed(); return; }
      const curves = this.meta.algorithm.curves;
      this.runCurves = {};
      for (const c of curves) if (c.runs && body[c.name + "_runs"]) this.runCurves[c.name] = body[c.name + "_runs"];
      if (runsOnly) { this.changed(); return; }
      const n = Math.max(0, ...Object.values(body.curves).map((c) => c.length));
      const counts = {};  // a curve's points are its sweeps, episodes or steps, from 1
      this.fullPoints = Array.from({ length: n }, (_, i) => {
        const p = { iteration: i + 1, step: i + 1 };
        for (const c of curves) {
          if (body.curves[c.name]) { p[c.name] = body.curves[c.name][i]; p[c.name + "_se"] = (body.curves[c.name + "_se"] || [])[i]; counts[c.name] = 1; }
        }
        return p;
      });
      this.changed();
    }).catch(() => { settle(); this.changed(); });
  }
  changed() { this.el.dispatchEvent(new CustomEvent("run:changed", { bubbles: true })); }
  digestSoon() {  // parse the frames received, 6 ms at a time, then say so
    if (this.digesting) return;
    this.digesting = true;
    const step = () => {
      const all = this.timeline.digest(Infinity, 6);
      if (all) this.digesting = false;
      // a still page hears of new frames at once; one that plays, as often as it draws
      if (all || performance.now() - (this.toldAt || 0) > 100) { this.toldAt = performance.now(); this.changed(); }
      if (!all) setTimeout(step, 0);
    };
    setTimeout(step, 0);
  }
  get ready() { return Boolean(this.env) && this.view !== undefined; }  // its meta and its view module
  stateAt(n) { return this.timeline.stateAt(n); }
  pointsUpTo(n) {
    if (this.fullPoints) {  // whole curves, cut where frame n is: a frame with metrics closes its point
      const st = this.stateAt(n);
      const step = this.meta.algorithm.curves.some((c) => c.x === "step");
      const at = step ? st.step : st.m && this.timeline.frames[n - 1] && this.timeline.frames[n - 1].m ? st.iteration : (st.iteration || 1) - 1;
      return this.withPartial(this.fullPoints.filter((p) => (step ? p.step : p.iteration) <= (at || 0)), n);
    }
    this.timeline.digest(n);
    return this.withPartial(this.timeline.points.filter((p) => p.frame <= n), n);
  }
  withPartial(points, n) {  // a sweep in progress: its partial point (a live curve's) after the others
    const p = n > 0 ? this.timeline.partialAt(n) : null;
    return p ? points.concat([p]) : points;
  }
  render(n, view) {
    if (!this.ready) {  // nothing to draw yet: say why
      if (this.noteEl) this.noteEl.textContent = this.failure ? "Error: " + this.failure : this.busy || "Connecting…";
      return;
    }
    const o = this.override, env = o ? o.env : this.env, st = o ? o.st : this.stateAt(n);
    const draw = this.view && this.view.default;
    this.shown = { env, st };
    if (this.gridEl && draw) {
      const box = Object.assign({}, sizeOf(this.gridEl));
      const opts = { values: view.values, q: view.q, overlays: view.overlays, small: this.opts.small, box, marks: this.marks };
      const fig = draw(env, st, opts, o ? o.timeline : this.timeline);
      // a view may ask for the height it needs (panels that wrap onto more rows)
      if (fig.height && Math.abs(fig.height - box.height) > 2) this.gridEl.style.height = fig.height + "px";
      show(this.gridEl, fig);
      this.gridEl.dispatchEvent(new CustomEvent("drawn", { detail: st }));  // scripts and audits wait for it
      if (!this.clickBound && this.env.states) {
        this.clickBound = true;
        this.gridEl.addEventListener("plot:click", (ev) => {
          const pt = ev.detail.points && ev.detail.points[0]; if (!pt) return;
          // a view names a point's state as its customdata; on a grid it is the cell's
          const s = typeof pt.customdata === "number" ? pt.customdata
            : this.env.shape ? Math.round(pt.y) * this.env.shape[1] + Math.round(pt.x) : null;
          if (s === null) return;
          this.el.dispatchEvent(new CustomEvent("run:cell", { bubbles: true, detail: { state: s } }));
        });
      }
    }
    const html = this.legendEl && this.view && this.view.legend && this.view.legend(env, st, o ? o.timeline : this.timeline, view);
    if (html) {
      if (html !== this.legendHtml) { this.legendHtml = html; this.legendEl.innerHTML = html; this.legendEl.hidden = false; }
    }
    if (this.noteEl) {
      let note = st.note || (this.failure ? "" : "Waiting for the first frame…");
      if (this.failure) note = "Error: " + this.failure;
      else if (this.done && n === this.timeline.count && this.summary.outcome) {
        if (!note.includes(this.summary.outcome)) note += ` — ${this.summary.outcome}`;
      }
      if (this.noteEl.textContent !== note) this.noteEl.textContent = note;
    }
  }
  progress(n) {  // "episode 1,240 of 2,000" while computing, from the declared counters
    const st = this.stateAt(n), meta = this.meta;
    if (!meta) return `frame ${n}`;
    const [name, attr] = Object.entries(meta.algorithm.counters)[0] || [];
    const value = st[attr];
    if (value === undefined || value === null) return `frame ${n} of ${this.timeline.count}`;
    const unit = name.replace(/s$/, "");
    // a counter named as a parameter of the run has it as its budget (episodes of 2,000)
    const budget = meta.spec[name] || meta.env[name];
    // the view may say first what the lesson counts (the policy panels' improvements)
    const told = this.view && this.view.counter ? this.view.counter(this.env, st, this.timeline) : null;
    return (told ? `${told} · ` : "") + `${unit} ${thousands(value)}` + (budget ? ` of ${thousands(budget)}` : "");
  }
  computed() {  // how far the run has got: the newest frame's counter (a frame carries it whole)
    const [, attr] = Object.entries((this.meta && this.meta.algorithm.counters) || {})[0] || [];
    const f = this.timeline.newest();
    const value = f && attr ? f[attr] : null;
    return value === undefined || value === null ? `${thousands(this.timeline.count)} frames` : thousands(value);
  }
}

export { RunView };
