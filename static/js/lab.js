// /lab: one live run (run.js) with a timeline: play, pause, step, scrub, speed; its curves;
// a clicked cell explained (an htmx partial that follows the frame shown).
// It knows no environment and no algorithm: the run's meta event says what to draw. It talks
// to the page only through data-* attributes and DOM events (no inline scripts: CSP 'self').
import { OKABE_ITO } from "./colour.js";
import { curveFigure, thousands } from "./curves.js";
import { show, sized, sizeOf } from "./figure.js";
import { initEditor } from "./editor.js";
import { initOverlays } from "./overlays.js";
import { RunView } from "./run.js";
import { initWhatIf } from "./whatif.js";

function initLab(el) {
  const run = new RunView(el);
  const scrub = el.querySelector("#scrub"), counter = el.querySelector("#frame-number");
  const playBtn = el.querySelector("[data-action=play]"), speedSel = el.querySelector("#speed");
  const valuesBox = el.querySelector("#show-values"), qBox = el.querySelector("#show-q");
  const curvesEl = el.querySelector("#curves-plot");
  // URL fragment flags: #play plays the run from its start as it loads, #live follows the
  // newest frame, #q shows Q triangles (#live+q both). Without #play or #live the page opens
  // on the first frame and waits for Play (space): a slow laptop or phone is not kept busy
  // drawing 20 frames a second while it loads (nor one that asks for reduced motion).
  const flags = new Set(window.location.hash.slice(1).split("+"));
  const still = window.matchMedia && window.matchMedia("(prefers-reduced-motion: reduce)").matches;
  let playing = (flags.has("play") || flags.has("live")) && !still;
  let pos = 0, moved = false, last = performance.now(), carry = 0, dirty = true, drawnPoints = -1, drawnGrid = null;
  // Frames the eye cannot see are skipped: the grid is drawn at most 20 times a second, the
  // curves (a point more on hundreds) twice while the timeline moves; a still timeline
  // draws at once, and a frame already drawn is not drawn again.
  let gridAt = -Infinity, curvesAt = -Infinity, scaleAt = -Infinity;
  if (flags.has("live")) speedSel.value = "0";
  if (flags.has("q") && qBox) qBox.checked = true;
  const view = () => ({ values: valuesBox ? valuesBox.checked : false, q: qBox ? qBox.checked : false,
                        overlays: overlays() });
  const total = () => run.timeline.count;
  function setPos(n) { pos = Math.max(0, Math.min(total(), n)); dirty = true; moved = true; }
  // Classroom mode (class.js) moves this timeline with a lab:seek event ({frame, playing,
  // speed, overlays}; a frame not computed yet is gone to when it arrives) and hears it through
  // lab:frame ({frame, playing, speed, overlays, user}: user is true for a move made here).
  let wanted = null, told = "";
  // The overlays a class shares: each toggle's data-overlay name, listed when it is on.
  const toggles = [...el.querySelectorAll("input[data-overlay]")];
  const overlays = () => toggles.filter((t) => t.checked).map((t) => t.dataset.overlay);
  initOverlays(el, run);  // their URL fragment, which appear, the timeline's marks
  function tell(user) {
    const detail = { frame: pos, playing, speed: Number(speedSel.value), overlays: overlays(), user };
    const key = [pos, playing, speedSel.value, detail.overlays].join();
    if (!user && key === told) return;
    told = key;
    el.dispatchEvent(new CustomEvent("lab:frame", { bubbles: true, detail }));
  }
  el.addEventListener("lab:seek", (e) => {
    const d = e.detail || {};
    if (typeof d.speed === "number") {  // the nearest speed this page offers
      const options = [...speedSel.options].map((o) => Number(o.value));
      const near = options.reduce((a, b) => (Math.abs(b - d.speed) < Math.abs(a - d.speed) ? b : a), options[0]);
      speedSel.value = String(near);
    }
    if (typeof d.playing === "boolean") playing = d.playing;
    if (Number.isInteger(d.frame)) { wanted = d.frame; setPos(d.frame); }
    if (Array.isArray(d.overlays)) for (const t of toggles) t.checked = d.overlays.includes(t.dataset.overlay);
    told = [pos, playing, speedSel.value, overlays()].join();
    dirty = true;
  });
  // The grid and the curves are drawn in different ticks when both changed: two short
  // tasks rather than one long one keep the page answering clicks and keys.
  function draw(now) {  // false: something was left for a later tick
    const moving = (playing && !(run.done && pos >= total())) || !run.done;
    let left = false, drew = false;
    if (moving && now - gridAt < 45) left = true;
    else {
      gridAt = now;
      const text = (el, value) => { if (el.textContent !== value) el.textContent = value; };
      if (scrub.max !== String(total())) scrub.max = String(total());
      if (scrub.value !== String(pos)) scrub.value = String(pos);
      // while the run computes, the counter also says how far it has got
      text(counter, run.progress(pos) + (run.done ? "" : pos < total() ? ` · ${run.computed()} computed…` : " …"));
      const label = playing ? "Pause" : "Play";
      if (playBtn.textContent !== label) {
        playBtn.textContent = label;
        // a note that changes 20 times a second is not read out while playing; paused, it is
        const note = el.querySelector("#frame-note");
        if (note) note.setAttribute("aria-live", playing ? "off" : "polite");
      }
      const v = view(), box = run.gridEl ? sizeOf(run.gridEl) : {};
      const shown = [pos, v.values, v.q, v.overlays.join(" "), box.width, box.height, run.done, run.failure, run.busy, run.ready, run.overrides].join();
      const key = shown + [run.timeline.lo, run.timeline.hi].join();
      if (key !== drawnGrid) {
        // the same frame in a colour scale widened by frames still arriving: twice a second
        if (drawnGrid && drawnGrid.startsWith(shown) && !run.done && now - scaleAt < 500) left = true;
        else { drawnGrid = key; scaleAt = now; run.render(pos, v); drew = true; }
      }
      followExplain();
    }
    if (curvesEl && run.meta) {
      const points = run.pointsUpTo(pos);
      const box = sizeOf(curvesEl);
      const end = points.length ? points[points.length - 1] : null;  // a partial point changes in place
      const key = points.length + (end && end.partial ? ":" + end.frame : "") + ":" + box.width + "x" + box.height + (run.runCurves ? ":r" : "");
      if (key !== drawnPoints) {  // the curves change only when a point is added or removed
        if (drew || (moving && now - curvesAt < 500)) return false;
        drawnPoints = key; curvesAt = now;
        const fig = curveFigure([{ name: run.meta.algorithm.title, color: OKABE_ITO[0], points, meta: run.meta,
                                   runCurves: run.runCurves }]);
        show(curvesEl, { data: fig.data, layout: sized(fig.layout, curvesEl) });
      }
    }
    return !left;
  }
  function tick(now) {
    const dt = (now - last) / 1000; last = now;
    const speed = Number(speedSel.value);
    if (!playing && !moved && pos === 0 && total() > 0) { pos = 1; dirty = true; }  // the first frame
    if (wanted !== null && (total() >= wanted || run.done)) { setPos(wanted); wanted = null; }
    if (playing) {
      if (speed === 0) { if (pos !== total()) setPos(total()); }
      else {
        carry += dt * speed;
        const steps = Math.floor(carry);
        if (steps > 0) { carry -= steps; if (pos < total()) setPos(pos + steps); }
      }
      if (run.done && pos >= total()) playing = false, dirty = true;  // the end: Play replays
      tell(false);
    }
    if (dirty) {
      if (!run.ready) { dirty = false; run.render(0, view()); }
      else dirty = !draw(now);
    }
    requestAnimationFrame(tick);
  }
  el.addEventListener("run:changed", () => { dirty = true; });
  el.addEventListener("plot:resized", () => { dirty = true; });
  window.addEventListener("resize", () => { dirty = true; });
  // The explain panel follows the frame shown: a moved timeline marks it as explaining an
  // earlier frame and asks again once the timeline has stood still for 0.4 s.
  const explainEl = el.querySelector("#explain-panel"), staleEl = el.querySelector("#explain-stale");
  let explainState = null, explainFrame = null, explainTimer = null;
  function requestExplain() {
    explainFrame = pos;
    const q = run.query + `&frame=${Math.max(1, pos)}&state=${explainState}`;
    window.htmx.ajax("GET", "/lab/explain?" + q, { target: "#explain-panel", swap: "innerHTML" });
  }
  function followExplain() {
    if (explainState === null || pos === explainFrame) return;
    if (staleEl && explainFrame !== null) {
      staleEl.hidden = false;
      staleEl.textContent = `This explains frame ${thousands(Math.max(1, explainFrame))}; ` +
        `it follows frame ${thousands(Math.max(1, pos))} when the timeline stops.`;
      if (explainEl) explainEl.classList.add("stale");
    }
    clearTimeout(explainTimer);
    explainTimer = setTimeout(requestExplain, 400);
  }
  let clicked = false;  // a click's answer is brought into view; one that follows the frame is not
  if (explainEl) explainEl.addEventListener("htmx:afterSwap", () => {
    explainEl.classList.remove("stale");
    if (staleEl) staleEl.hidden = true;
    if (clicked) explainEl.scrollIntoView({ block: "nearest", behavior: still ? "auto" : "smooth" });
    clicked = false;
  });
  el.addEventListener("run:cell", (e) => {
    explainState = e.detail.state; clearTimeout(explainTimer); clicked = true;
    const plots = el.querySelector(".plots"); if (plots) plots.classList.add("explaining");
    requestExplain();
  });
  el.querySelector("[data-action=back]").addEventListener("click", () => { playing = false; wanted = null; setPos(pos - 1); tell(true); });
  el.querySelector("[data-action=forward]").addEventListener("click", () => { playing = false; wanted = null; setPos(pos + 1); tell(true); });
  playBtn.addEventListener("click", () => {
    playing = !playing;
    if (playing && pos >= total() && run.done) {  // replay from the start, at a speed one can follow
      setPos(0);
      if (speedSel.value === "0") speedSel.value = "20";
    }
    wanted = null;
    dirty = true;
    tell(true);
  });
  scrub.addEventListener("input", () => { playing = false; wanted = null; setPos(Number(scrub.value)); tell(true); });
  speedSel.addEventListener("change", () => tell(true));
  [speedSel, ...toggles].forEach((x) => x && x.addEventListener("change", () => { dirty = true; }));
  toggles.forEach((t) => t.addEventListener("change", () => tell(true)));
  document.addEventListener("keydown", (e) => {
    if (e.target.closest("input, select, textarea")) return;
    if (e.key === " ") { e.preventDefault(); playBtn.click(); }
    else if (e.key === "ArrowLeft") { e.preventDefault(); playing = false; wanted = null; setPos(pos - 1); tell(true); }
    else if (e.key === "ArrowRight") { e.preventDefault(); playing = false; wanted = null; setPos(pos + 1); tell(true); }
  });
  // What-if and the world editor (whatif.js, editor.js) draw at once through drawNow; a run
  // they restart starts this timeline again (at its end: a re-solved plan; playing: a run that samples).
  el.addEventListener("run:restarted", (e) => {
    const d = e.detail || {};
    pos = 0; moved = false; drawnGrid = null; drawnPoints = -1; playing = Boolean(d.play) && !still;
    wanted = d.end ? Number.MAX_SAFE_INTEGER : null; dirty = true;
  });
  const lab = { run, view, drawNow: () => { gridAt = -Infinity; dirty = !draw(performance.now()); } };
  initEditor(el, lab, initWhatIf(el, lab));
  requestAnimationFrame(tick);
}
function boot(root) {
  root.querySelectorAll("#run-view[data-run-view]").forEach((el) => { if (!el.dataset.started) { el.dataset.started = "1"; initLab(el); } });
}
// htmx (loaded before this module) calls boot for the page and for what it swaps in
if (window.htmx) window.htmx.onLoad(boot);
else boot(document);
