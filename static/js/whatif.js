// What-if, live: a change to the run's parameters (a dragged slider, an edited world) is the
// run's new query at once, written into the URL and the form. A run that plans from the model
// (meta.algorithm.plans) is solved again by the server and drawn as soon as its answer comes
// (a newer change cancels the request before it); the cells whose greedy action changed are
// outlined, and the "V change" toggle (#vdiff in the URL fragment) colours V's difference from
// before the drag. A run that draws samples restarts from the same seed, so only the change differs.
// It knows no parameter by name: the sliders are the form's numbers whose range is [0, 1] (a
// probability, a discount) and those the environment's editing declaration lists.
import { thousands } from "./curves.js";

const GESTURE_MS = 700;  // changes closer than this are one drag: "before" is the state at its start
const STALE_MS = 300;  // a request this old is cancelled when a newer change waits
const OUTLINE = "#E69F00", PROBLEM = "#D55E00";

function finite(xs) { return (xs || []).filter((v) => typeof v === "number" && Number.isFinite(v)); }
function greedy(row) {  // the actions a policy row takes (a tie: all of them), as text
  if (!row) return "";
  const best = Math.max(...row);
  return best > 0 ? row.map((p, a) => (p > best - 1e-9 ? a : -1)).filter((a) => a >= 0).join() : "";
}

const shortly = (v) => String(Number(Number(v).toPrecision(4)));  // 0.3333333333333333 -> 0.3333

class Live {
  constructor(el, lab) {
    this.el = el; this.lab = lab; this.run = lab.run;
    this.form = document.getElementById("run-form");
    this.params = new URLSearchParams(this.run.query);
    this.marks = {};  // named layers of cell marks (the editor's, the what-if's)
    this.blocked = false;  // the world has problems: nothing is solved or restarted
    this.before = null; this.lastSet = -Infinity; this.result = null;
    this.diffBox = el.querySelector("input[data-overlay=vdiff]");
    const flags = new Set(window.location.hash.slice(1).split("+"));
    if (this.diffBox) {
      this.diffBox.checked = flags.has("vdiff");
      this.diffBox.addEventListener("change", () => { this.fragment("vdiff", this.diffBox.checked); this.redraw(); });
    }
    // a move of the timeline by the student shows the run's own frames again
    let frame = null;
    el.addEventListener("lab:frame", (e) => {
      const d = e.detail || {};
      if (d.user && frame !== null && (d.frame !== frame || d.playing) && this.run.override) this.clear();
      frame = d.frame;
    });
  }
  get plans() { return Boolean(this.run.meta && this.run.meta.algorithm.plans); }
  query() { return this.params.toString(); }
  fragment(flag, on) {  // a toggle's state in the URL fragment, beside the others
    if (this.urlTimer) { clearTimeout(this.urlTimer); this.writeUrl(); }
    const flags = new Set(window.location.hash.slice(1).split("+").filter(Boolean));
    if (on) flags.add(flag); else flags.delete(flag);
    const hash = flags.size ? "#" + [...flags].join("+") : "";
    history.replaceState(history.state, "", window.location.pathname + window.location.search + hash);
  }
  // What a drag is compared with: the last what-if's answer, or a planning run's own answer
  // (its last frame, whichever frame or edited world's preview is shown), or the frame shown.
  answerNow() {
    if (this.result) return { env: this.result.env, st: this.result.st };
    const run = this.run;
    if (this.plans && run.done) return { env: run.env, st: run.stateAt(run.timeline.count) };
    return run.shown || null;
  }
  // changes: {name: value, or null to drop it}; t0: when the input that made them happened
  set(changes, t0) {
    const now = performance.now();
    if (now - this.lastSet > GESTURE_MS) this.before = this.answerNow();
    this.lastSet = now;
    for (const [k, v] of Object.entries(changes)) {
      if (v === null || v === undefined || v === "") this.params.delete(k); else this.params.set(k, String(v));
    }
    if (this.plans && !this.blocked) this.solve(t0);  // the request first, the page's own updates after it
    for (const [k, v] of Object.entries(changes)) {
      const field = this.form && this.form.elements.namedItem(k);
      if (field && field.tagName) field.value = v === null || v === undefined ? "" : String(v);
    }
    // the URL follows at most 100 ms later (history.replaceState waits on the browser's own process)
    if (!this.urlTimer) this.urlTimer = setTimeout(() => this.writeUrl(), 100);
    this.el.dispatchEvent(new CustomEvent("lab:params", { bubbles: true, detail: { query: this.query(), changes } }));
    clearTimeout(this.settleTimer);
    if (this.blocked) return;
    this.settleTimer = setTimeout(() => this.settle(), this.plans ? GESTURE_MS : 350);
  }
  writeUrl() {
    this.urlTimer = null;
    history.replaceState(history.state, "", "/lab?" + this.query() + window.location.hash);
  }
  // The drag is over: the page's run becomes the new one (a planning run's timeline ends on
  // the answer already drawn; a run drawing samples plays from its start, same seed).
  settle() {
    clearTimeout(this.settleTimer);
    if (this.blocked || this.query() === this.run.query) return;
    this.run.restart(this.query(), { end: this.plans, play: !this.plans });
    if (!this.plans) this.clear();
  }
  // One request in flight: the newest change waits for its answer (drawn, as a step of the
  // drag) and then goes; a request that has taken STALE_MS while a newer change waits is
  // cancelled (the server stops its work) and the newest sent instead.
  solve(t0) {
    this.want = { q: this.query(), t0 };
    const job = this.inflight;
    if (job) {
      if (performance.now() - job.at < STALE_MS) return;
      job.ctl.abort();
    }
    this.send();
  }
  send() {
    const want = this.want, ctl = new AbortController(), job = this.inflight = { ctl, at: performance.now() };
    this.want = null;
    fetch("/api/runs/result?" + want.q, { signal: ctl.signal })
      .then((r) => r.json().then((body) => ({ ok: r.ok, body })))
      .then(({ ok, body }) => {
        if (this.inflight !== job) return;
        this.inflight = null;
        if (!ok && !this.want) this.el.dispatchEvent(new CustomEvent("lab:refused", { bubbles: true, detail: body }));
        if (ok) {
          this.el.dispatchEvent(new CustomEvent("lab:solved", { bubbles: true, detail: body }));
          this.answer(body, want.q, want.t0);
        }
        if (this.want && !this.blocked) this.send();
      })
      .catch(() => { if (this.inflight === job) { this.inflight = null; if (this.want && !this.blocked) this.send(); } });
  }
  answer(body, q, t0) {
    const st = { id: null, V: body.V, pi: body.policy, Q: body.Q, whatif: q, t0, answered: performance.now() };
    const counter = Object.keys((this.run.meta && this.run.meta.algorithm.counters) || {})[0];
    const before = this.before && this.before.st, n = (body.V || []).length;
    const same = before && before.pi && before.pi.length === n && String(body.env.shape) === String(this.before.env.shape);
    const changed = [];
    if (same) for (let s = 0; s < n; s++) if (greedy(before.pi[s]) !== greedy(st.pi && st.pi[s])) changed.push(s);
    st.changed = changed;
    const how = [body.outcome, counter && body[counter] !== undefined ? `${thousands(body[counter])} ${counter}` : ""].filter(Boolean).join(" ");
    const cells = changed.length === 1 ? "1 cell changed its greedy action (outlined)" : `${changed.length} cells changed their greedy action (outlined)`;
    st.note = `What if: ${how}` + (same ? "; " + (changed.length ? cells : "no cell changed its greedy action") : "");
    this.result = { env: body.env, st, before: same ? before : null };
    this.marks.whatif = changed.length ? [{ cells: changed, color: OUTLINE, width: 3, size: 0.9, label: "greedy action changed" }] : [];
    this.redraw();
  }
  // Draw the what-if's answer (or V's change from before the drag) with every layer of marks.
  redraw(preview) {
    const r = preview || this.result;
    this.run.setMarks(this.allMarks());
    if (!r) { this.lab.drawNow(); return; }
    let st = r.st, V = finite(st.V);
    if (!preview && this.diffBox && this.diffBox.checked && r.before && r.before.V) {
      const d = st.V.map((v, s) => (v === null || r.before.V[s] === null || r.before.V[s] === undefined ? null : v - r.before.V[s]));
      const m = Math.max(1e-12, ...finite(d).map(Math.abs));
      st = Object.assign({}, st, { V: d, note: st.note + "; colour: V now minus V before the drag" });
      V = [-m, m];
    }
    const timeline = { lo: V.length ? Math.min(...V) : 0, hi: V.length ? Math.max(...V) : 1 };
    this.run.setOverride({ env: r.env, st, timeline });
    this.lab.drawNow();
  }
  allMarks() { return Object.values(this.marks).flat(); }
  clear() { this.result = null; this.marks.whatif = []; this.run.setOverride(null); this.run.setMarks(this.allMarks()); this.lab.drawNow(); }
}

// The sliders: each form number whose range is [0, 1], and the environment's declared ones.
function initWhatIf(el, lab) {
  const live = new Live(el, lab), box = el.querySelector("#what-if");
  let built = false;
  el.addEventListener("run:meta", (e) => {
    if (built || !box) return;
    built = true;
    const meta = e.detail, editing = (meta.env.view_options || {}).editor || {};
    const declared = new Map((editing.numbers || []).map((n) => [n.name, n]));
    const form = live.form;
    if (!form) return;
    const rows = [];
    for (const input of form.querySelectorAll("input[type=number][name]")) {
      const name = input.name, d = declared.get(name);
      const lo = d ? d.min : Number(input.min), hi = d ? d.max : Number(input.max);
      if (!d && !(input.min !== "" && input.max !== "" && lo === 0 && hi === 1)) continue;
      const now = d && typeof d.value === "number" ? d.value : (lo + hi) / 2;  // an empty field: the world's own
      const value = input.value !== "" ? Number(input.value) : now;
      rows.push({ name, lo, hi, step: d ? d.step : 0.01, value, help: input.closest("label") ? input.closest("label").title : "" });
    }
    if (!rows.length) return;
    box.innerHTML = `<p class="what-if-title">What if? Drag a value: ${live.plans ? "the run is solved again at once" : "the run starts again, same seed"}</p>` +
      rows.map((r, i) => `<label class="what-if-row" title="${r.help.replace(/"/g, "&quot;")}"><span class="name">${r.name}</span>` +
        `<input type="range" id="what-if-${i}" data-param="${r.name}" min="${r.lo}" max="${r.hi}" step="${r.step}" value="${r.value}">` +
        `<output for="what-if-${i}">${shortly(r.value)}</output></label>`).join("");
    box.hidden = false;
    for (const input of box.querySelectorAll("input[type=range]")) {
      const out = input.nextElementSibling;
      input.addEventListener("input", (ev) => { out.textContent = shortly(input.value); live.set({ [input.dataset.param]: input.value }, ev.timeStamp); });
      input.addEventListener("change", () => live.settle());
    }
  });
  return live;
}

export { initWhatIf, Live, OUTLINE, PROBLEM };
