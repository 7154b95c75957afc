// Zoom and pan on a plot.js figure of curves (not a grid): + and − buttons (keyboard and
// screen reader too), a drag pans, ctrl+wheel zooms; the y axes fit what is in view; reset
// shows the whole figure. The plot's state s keeps the zoom (s.zoom: the x range, or null).
function zoomBar(el, s, redraw) {
  const bar = document.createElement("span");
  bar.className = "rlc-zoom"; bar.hidden = true;
  bar.setAttribute("role", "group"); bar.setAttribute("aria-label", "zoom");
  const add = (text, label, fn) => {
    const b = document.createElement("button");
    b.type = "button"; b.textContent = text; b.title = label; b.setAttribute("aria-label", label);
    b.addEventListener("click", fn); bar.appendChild(b); return b;
  };
  add("+", "zoom in on the x axis", () => zoomBy(s, 0.5, undefined, redraw));
  add("\u2212", "zoom out on the x axis", () => zoomBy(s, 2, undefined, redraw));
  s.resetButton = add("reset", "reset the zoom: the whole figure", () => { s.zoom = null; redraw(); });
  el.appendChild(bar);
  let drag = null;
  s.svg.addEventListener("pointerdown", (e) => {
    if (!s.A || s.A.anchored || e.button !== 0) return;
    drag = { x: e.clientX, range: currentRange(s), moved: false };
  });
  window.addEventListener("pointermove", (e) => {
    if (!drag) return;
    const dx = e.clientX - drag.x;
    if (Math.abs(dx) < 4 && !drag.moved) return;
    drag.moved = true;
    const per = (drag.range[1] - drag.range[0]) / Math.max(1, s.A.x.p1 - s.A.x.p0);
    s.zoom = [drag.range[0] - dx * per, drag.range[1] - dx * per];
    redraw();
  });
  window.addEventListener("pointerup", () => { if (drag && drag.moved) s.dragged = performance.now(); drag = null; });
  s.svg.addEventListener("wheel", (e) => {
    if (!s.A || s.A.anchored || !e.ctrlKey && !e.altKey) return;  // the page scrolls unless asked
    e.preventDefault();
    const r = s.svg.getBoundingClientRect();
    zoomBy(s, e.deltaY < 0 ? 0.8 : 1.25, s.A.x.inv(e.clientX - r.left), redraw);
  }, { passive: false });
  return bar;
}
function fullRange(s) {
  const xs = s.orig.data.flatMap((t) => (t.type === "heatmap" ? [] : t.x || [])).filter((v) => typeof v === "number");
  let lo = Infinity, hi = -Infinity;
  for (const v of xs) { if (v < lo) lo = v; if (v > hi) hi = v; }
  return lo < hi ? [lo, hi] : null;
}
function currentRange(s) { return s.zoom || (s.A && !s.A.x.log ? s.A.x.r.slice() : fullRange(s)); }
function zoomBy(s, factor, at, redraw) {
  const r = currentRange(s); if (!r) return;
  const c = at === undefined ? (r[0] + r[1]) / 2 : at, full = fullRange(s);
  let lo = c - (c - r[0]) * factor, hi = c + (r[1] - c) * factor;
  if (full && hi - lo >= full[1] - full[0]) { s.zoom = null; redraw(); return; }
  if (hi - lo < 1e-9) return;
  s.zoom = [lo, hi]; redraw();
}
// fig as zoomed: the x range given, each trace kept to what is in view, so the y axes fit it
function zoomed(fig, range) {
  const [lo, hi] = range, pad = (hi - lo) * 0.02;
  const data = fig.data.map((t) => {
    if (!t.x || t.type === "heatmap" || !Array.isArray(t.y)) return t;
    const keep = t.x.map((x, i) => (x >= lo - pad && x <= hi + pad) || (t.x[i + 1] >= lo && t.x[i - 1] <= hi));
    const pick = (a) => (Array.isArray(a) ? a.filter((_, i) => keep[i]) : a);
    return Object.assign({}, t, { x: pick(t.x), y: pick(t.y), customdata: pick(t.customdata) });
  });
  const layout = Object.assign({}, fig.layout, { xaxis: Object.assign({}, fig.layout.xaxis, { range: [lo, hi] }) });
  for (const k of Object.keys(layout)) {
    if (/^yaxis\d*$/.test(k) && layout[k] && layout[k].range && layout[k].type !== "log" && !(layout[k].range[0] === 0 && layout[k].range[1] === 100)) {
      layout[k] = Object.assign({}, layout[k]); delete layout[k].range;  // fit the points in view
    }
  }
  return { data, layout };
}

export { zoomBar, zoomed };
