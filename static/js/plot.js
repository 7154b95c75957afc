// A small SVG plotter for the figures this app draws most: the grid's heatmap with its marks,
// the curves (lines, bands of one standard error, panels, log axes, a legend) and the arms
// of k arms (bars, boxes, markers). It reads the same {data, layout} figures as Plotly, so a view
// builds one figure whichever draws it. A page draws with it at once; Plotly (several MB to
// parse on a slow laptop or phone) is loaded only for a figure this cannot draw
// (supports says which). Each trace is one SVG group whose markup is replaced only
// when it changed, so a frame that changes the values and the arrows costs two groups.
// Hover shows a tooltip; a click on a cell or point sends "plot:click" with Plotly's event
// shape ({points: [{x, y, customdata}]}); the PNG button downloads the figure.
import { FONT, merge, Painter, same } from "./paint.js";
import { cellFormat } from "./colour.js";
import { at, esc, f1, fmt, painter } from "./plot-basics.js";
import { axes, axesSVG, axisKey, colorbarSVG, legendSVG } from "./plot-axes.js";
import { barSVG, boxSVG, heatmapShapes, scatterShapes, shapeSVG } from "./plot-shapes.js";
import { zoomBar, zoomed } from "./plot-zoom.js";

const TRACE_KEYS = {
  heatmap: ["type", "z", "coloraxis", "xgap", "ygap", "hovertemplate", "customdata", "hoverinfo", "name", "showlegend"],
  scatter: ["type", "x", "y", "mode", "text", "textposition", "textfont", "marker", "line", "fill", "fillcolor",
            "opacity", "name", "showlegend", "legendgroup", "yaxis", "hoverinfo", "hovertemplate", "customdata"],
  bar: ["type", "x", "y", "marker", "name", "error_y", "showlegend", "hoverinfo"],
  box: ["type", "x", "q1", "median", "q3", "lowerfence", "upperfence", "name", "fillcolor", "line", "hoverinfo", "showlegend"],
};
const LAYOUT_KEYS = new Set(["width", "height", "margin", "font", "hovermode", "paper_bgcolor", "plot_bgcolor",
                             "legend", "showlegend", "dragmode", "coloraxis", "barmode", "xaxis", "yaxis", "yaxis2", "yaxis3"]);

// Can this module draw fig? (Otherwise the page draws it with Plotly.)
function supports(fig) {
  for (const k of Object.keys(fig.layout || {})) if (!LAYOUT_KEYS.has(k)) return false;
  return fig.data.every((t) => {
    const keys = TRACE_KEYS[t.type || "scatter"];
    if (!keys || Object.keys(t).some((k) => !keys.includes(k))) return false;
    if (t.type === "heatmap" && !t.coloraxis) return false;
    if (t.line && t.line.shape && t.line.shape !== "linear") return false;
    if (t.fill && t.fill !== "toself") return false;
    return true;
  });
}
// --- drawing ---------------------------------------------------------------------------
let uid = 0;
function ensureShell(el) {
  let s = el._rlcPlot;
  if (s) return s;
  s = el._rlcPlot = { id: "rlcp" + (++uid), groups: [], html: [], items: [] };
  const holder = document.createElement("div");  // the HTML parser gives it SVG's namespace
  holder.innerHTML = `<svg class="rlc-plot" role="img" font-family='${FONT}'></svg>`;
  s.svg = holder.firstChild;
  const run = el.closest("[data-title]");  // a screen reader hears what the plot shows
  s.svg.setAttribute("aria-label", el.getAttribute("aria-label") || (run ? run.dataset.title : "plot"));
  el.appendChild(s.svg);
  s.tip = document.createElement("div"); s.tip.className = "rlc-tip"; s.tip.hidden = true;
  el.appendChild(s.tip);
  const button = document.createElement("button");
  button.type = "button"; button.className = "rlc-png"; button.textContent = "PNG";
  button.title = "download the plot as a PNG"; button.setAttribute("aria-label", "download the plot as a PNG");
  button.addEventListener("click", () => png(el));
  el.appendChild(button);
  s.zoomBar = zoomBar(el, s, () => { if (s.orig) draw(el, s.orig); });
  s.svg.addEventListener("mousemove", (e) => hover(el, e));
  s.svg.addEventListener("mouseleave", () => { s.tip.hidden = true; if (s.cursor) s.cursor.setAttribute("d", ""); });
  s.svg.addEventListener("click", (e) => click(el, e));
  return s;
}
// Draw fig in el, replacing only the groups whose markup changed. A grid (equal units on
// both axes) draws its cells and marks on a canvas under the SVG, which keeps the axes,
// the colour bar and the pointer: a playing run then costs no layout or style work.
const CANVAS = typeof Path2D === "function" && Boolean(document.createElement("canvas").getContext);
function draw(el, fig) {
  const s = ensureShell(el);
  s.orig = fig;
  const curves = !fig.data.some((t) => t.type === "heatmap") && fig.data.some((t) => (t.type || "scatter") === "scatter") &&
                 !(fig.layout.xaxis && (fig.layout.xaxis.tickvals || fig.layout.xaxis.type === "log"));
  // (touched only when they change: a same-value write still invalidates the box's style)
  if (s.zoomBar.hidden !== !curves) s.zoomBar.hidden = !curves;
  if (!curves) s.zoom = null;
  if (s.zoom) fig = zoomed(fig, s.zoom);
  if (s.resetButton.disabled !== !s.zoom) s.resetButton.disabled = !s.zoom;
  const W = fig.layout.width || el.clientWidth || 600, H = fig.layout.height || el.clientHeight || 400;
  const A = axes(fig, W, H);
  const ca = fig.layout.coloraxis, paint = painter(ca);
  s.fig = fig; s.A = A;
  const onCanvas = A.anchored && CANVAS, shapes = [];
  const parts = [];
  parts.push(axesSVG(A, fig));
  // each panel its own clip: a curve stays inside its panel, never drops through the next
  const clips = Object.keys(A.ys).map((k, i) => {
    const y = A.ys[k], top = Math.min(y.p0, y.p1), h = Math.abs(y.p0 - y.p1);
    return [k, `${s.id}c${i}`, `<clipPath id="${s.id}c${i}"><rect x="${f1(A.x.p0 - 1)}" y="${f1(top - 1)}" width="${f1(A.x.p1 - A.x.p0 + 2)}" height="${f1(h + 2)}"/></clipPath>`];
  });
  const clipOf = Object.fromEntries(clips.map(([k, id]) => [k, id]));
  parts.push(`<defs>${clips.map((c) => c[2]).join("")}</defs>`);
  for (const t of fig.data) {
    const key = A.ys[axisKey(t.yaxis)] ? axisKey(t.yaxis) : "yaxis", clip = clipOf[key];
    const ax = { x: A.x, y: A.ys[key] };
    const type = t.type || "scatter";
    if (type === "bar") { parts.push(barSVG(t, ax, paint)); continue; }
    if (type === "box") { parts.push(boxSVG(t, ax)); continue; }
    const list = type === "heatmap" ? heatmapShapes(t, ax, paint) : scatterShapes(t, ax, paint);
    if (onCanvas) { shapes.push(list); continue; }
    const body = merge(list).map(shapeSVG);
    // lines and bands stay inside their panel; marks on a grid may reach over its edge
    parts.push(type === "scatter" && !A.anchored ? `<g clip-path="url(#${clip})">${body.join("")}</g>` : body);
  }
  parts.push(A.colorbar ? colorbarSVG(A, ca, s.id + "g") : "");
  parts.push(legendSVG(fig, A));
  parts.push('<path class="rlc-cursor" d="" stroke="#888" stroke-width="1"/>');
  if (s.W !== W || s.H !== H) {
    s.W = W; s.H = H;
    s.svg.setAttribute("width", W); s.svg.setAttribute("height", H);
    s.svg.setAttribute("viewBox", `0 0 ${W} ${H}`);
  }
  while (s.groups.length < parts.length) {
    const g = document.createElementNS(s.svg.namespaceURI, "g");
    s.svg.appendChild(g); s.groups.push(g); s.html.push(null); s.items.push(null);
  }
  for (let i = 0; i < s.groups.length; i++) {
    const items = Array.isArray(parts[i]) ? parts[i] : null, html = items ? items.join("") : parts[i] || "";
    if (html === s.html[i]) continue;
    const old = s.items[i], g = s.groups[i];
    let changed = 0;
    if (items && old && old.length === items.length && g.childNodes.length === items.length) {
      for (let k = 0; k < items.length; k++) if (items[k] !== old[k]) changed++;
    }
    if (changed && changed <= items.length / 2) {  // the few that changed, in place
      for (let k = 0; k < items.length; k++) if (items[k] !== old[k]) g.childNodes[k].outerHTML = items[k];
    } else g.innerHTML = html;
    s.html[i] = html; s.items[i] = items;
  }
  s.cursor = s.svg.querySelector(".rlc-cursor");
  if (onCanvas) paintCanvas(s, shapes, A);
  else dropCanvas(s);
  tableSoon(el, s);
}
// A grid's canvas, painted by paint.js's Painter: in a worker when the browser can hand a
// canvas over (one worker for the page's grids), else here.
let worker = null, workerFailed = false;
const waiting = new Map();  // PNG requests to the worker: number -> resolve
let asked = 0;
function painterWorker() {
  if (worker || workerFailed) return worker;
  try {
    if (typeof HTMLCanvasElement.prototype.transferControlToOffscreen !== "function") throw new Error("no OffscreenCanvas");
    worker = new Worker(new URL("./paint-worker.js", import.meta.url), { type: "module" });
    worker.onmessage = (e) => { const done = waiting.get(e.data.png); waiting.delete(e.data.png); if (done) done(e.data.blob); };
  } catch (err) { workerFailed = true; worker = null; }
  return worker;
}
function paintCanvas(s, traces, A) {
  if (!s.canvas) {
    const c = s.canvas = document.createElement("canvas");
    c.className = "rlc-canvas"; c.setAttribute("aria-hidden", "true");
    s.svg.parentNode.insertBefore(c, s.svg);
    const w = painterWorker();
    if (w) { const off = c.transferControlToOffscreen(); w.postMessage({ id: s.id, canvas: off }, [off]); s.remote = w; }
    else s.painter = new Painter(c);
  }
  const { W, H } = A, ya = Object.values(A.ys).find((y) => y.scaleanchor === "x") || A.ys.yaxis;
  if (s.canvas.style.width !== W + "px" || s.canvas.style.height !== H + "px") {
    s.canvas.style.width = W + "px"; s.canvas.style.height = H + "px";
  }
  // sharp on a phone's or a projector's pixels
  const geom = { W, H, dpr: window.devicePixelRatio || 1, x: [A.x.p0, A.x.p1, ...A.x.r], y: [ya.p0, ya.p1, ...ya.r] };
  if (s.remote) {
    // to the worker only the shapes that changed since the last frame posted (a trace of
    // another length goes whole): structured cloning hundreds of shapes costs both threads
    const last = s.posted;
    const sent = traces.map((list, k) => {
      const old = last && last[k];
      if (!old || old.length !== list.length) return list;
      const patch = [];
      for (let i = 0; i < list.length; i++) if (!same(old[i], list[i])) patch.push([i, list[i]]);
      return { patch };
    });
    s.posted = traces;
    s.remote.postMessage({ id: s.id, traces: sent, geom });
  } else s.painter.paint(traces, geom);
}
function dropCanvas(s) {
  if (!s.canvas) return;
  if (s.remote) s.remote.postMessage({ id: s.id, drop: true });
  s.posted = null;
  s.canvas.remove(); s.canvas = s.remote = s.painter = null;
}
// The grid's pixels as something drawImage takes (null when the plot has no canvas).
function canvasImage(s) {
  if (!s.canvas) return Promise.resolve(null);
  if (!s.remote) return Promise.resolve(s.canvas);
  const n = ++asked;
  return new Promise((resolve) => { waiting.set(n, resolve); s.remote.postMessage({ id: s.id, png: n }); })
    .then((blob) => createImageBitmap(blob));
}
// What a screen reader gets of a grid: its cells' values as a table (visually hidden),
// written at most every 1.5 s while frames change and once after the last.
function tableSoon(el, s) {
  if (s.tableTimer) return;
  const wait = Math.max(0, 1500 - (performance.now() - (s.tableAt || -Infinity)));
  s.tableTimer = setTimeout(() => { s.tableTimer = null; s.tableAt = performance.now(); writeTable(el, s); }, wait);
}
function writeTable(el, s) {
  const t = s.fig && s.fig.data.find((x) => x.type === "heatmap");
  const cells = t ? t.z.length * (t.z[0] || []).length : 0;
  if (!t || cells > 400) { if (s.table) { s.table.remove(); s.table = null; s.tableKey = null; } return; }
  const cols = t.z[0].length, label = s.svg.getAttribute("aria-label");
  // as the cells' numbers read (toLocaleString, whose first call loads a locale, is not needed)
  const ca = s.fig.layout.coloraxis || {}, num = cellFormat({ cmin: ca.cmin || 0, cmax: ca.cmax || 0 });
  const text = t.z.map((row) => row.map(num));
  const key = label + JSON.stringify(text);
  if (key === s.tableKey) return;
  s.tableKey = key;
  const table = document.createElement("table");
  table.className = "visually-hidden";
  table.createCaption().textContent = `${label}: the value of each cell, row by row`;
  const head = table.createTHead().insertRow();
  head.insertCell();
  for (let c = 0; c < cols; c++) {
    const th = document.createElement("th"); th.scope = "col"; th.textContent = `column ${c + 1}`; head.appendChild(th);
  }
  const body = table.createTBody();
  text.forEach((row, r) => {
    const tr = body.insertRow(), th = document.createElement("th");
    th.scope = "row"; th.textContent = `row ${r + 1}`; tr.appendChild(th);
    for (const v of row) tr.insertCell().textContent = v;
  });
  if (s.table) s.table.replaceWith(table); else el.appendChild(table);
  s.table = table;
}


// --- hover and click ---------------------------------------------------------------------
function nearest(xs, v) {  // index of the x nearest v
  let best = -1, d = Infinity;
  for (let i = 0; i < xs.length; i++) { if (xs[i] === null) continue; const e = Math.abs(xs[i] - v); if (e < d) { d = e; best = i; } }
  return best;
}
function pointAt(el, e) {
  const s = el._rlcPlot, A = s.A, r = s.svg.getBoundingClientRect();
  const px = e.clientX - r.left, py = e.clientY - r.top;
  for (const t of s.fig.data) {  // a marker that names its state or says its value, within 10 px
    if (!(t.customdata || t.hovertemplate) || t.type !== "scatter" || !t.x) continue;
    const ya = A.ys[axisKey(t.yaxis)] || A.ys.yaxis;
    for (let i = 0; i < t.x.length; i++) {
      if (t.x[i] === null || t.y[i] === null) continue;
      if (Math.hypot(A.x.px(t.x[i]) - px, ya.px(t.y[i]) - py) < 10) {
        return { px, py, t, point: { x: t.x[i], y: t.y[i], customdata: t.customdata ? t.customdata[i] : undefined,
                                     "marker.color": t.marker ? at(t.marker.color, i) : undefined } };
      }
    }
  }
  for (const t of s.fig.data) {
    if (t.type === "heatmap") {
      const c = Math.round(A.x.inv(px)), row = Math.round(A.ys.yaxis.inv(py));
      if (row >= 0 && row < t.z.length && c >= 0 && c < t.z[0].length && t.z[row][c] !== null && t.z[row][c] !== undefined) {
        return { px, py, t, point: { x: c, y: row, z: t.z[row][c], customdata: t.customdata ? t.customdata[row][c] : undefined } };
      }
    }
  }
  return { px, py };
}
function hover(el, e) {
  const s = el._rlcPlot, A = s.A, hit = pointAt(el, e), L = s.fig.layout;
  let html = "";
  if (hit.t && hit.t.hovertemplate) {
    const p = hit.point, tpl = hit.t.hovertemplate;
    html = tpl.replace(/<extra>.*?<\/extra>/, "").replace(/%\{([\w.]+)(?::\.(\d)f)?\}/g, (_, k, d) => {
      const v = p[k]; return typeof v === "number" && d ? v.toFixed(Number(d)) : esc(v);
    });
    if (s.cursor) s.cursor.setAttribute("d", "");
  } else if (L.hovermode === "x unified" && hit.px >= A.x.p0 && hit.px <= A.x.p1) {
    const xv = A.x.inv(hit.px), rows = [];
    let xs = null;
    for (const t of s.fig.data) {
      if (t.hoverinfo === "skip" || t.type !== "scatter" || !t.x || !t.x.length || t.fill) continue;
      const i = nearest(t.x, xv); if (i < 0 || t.y[i] === null || t.y[i] === undefined) continue;
      xs = xs === null ? t.x[i] : xs;
      const ya = A.ys[axisKey(t.yaxis)] || A.ys.yaxis;
      const digits = /\.(\d)~r/.exec(ya.hoverformat || "");
      rows.push(`<span style="color:${esc((t.line && t.line.color) || "#000")}">&#9632;</span> ${esc(t.name || "")}: ${esc(fmt(t.y[i], digits ? Number(digits[1]) : 4))}`);
    }
    if (rows.length) {
      html = `<b>${esc(fmt(xs))}</b><br>` + rows.slice(0, 12).join("<br>");
      if (s.cursor) s.cursor.setAttribute("d", `M${f1(A.x.px(xs))},${f1(A.box.y0)}V${f1(A.box.y1)}`);
    }
  }
  if (!html) { s.tip.hidden = true; return; }
  s.tip.innerHTML = html; s.tip.hidden = false;
  const left = hit.px + 14 + s.tip.offsetWidth > A.W ? hit.px - 14 - s.tip.offsetWidth : hit.px + 14;
  s.tip.style.left = Math.max(0, left) + "px"; s.tip.style.top = Math.max(0, hit.py - 10) + "px";
}
function click(el, e) {
  if (el._rlcPlot.dragged && performance.now() - el._rlcPlot.dragged < 300) return;
  const hit = pointAt(el, e);
  if (hit.point) el.dispatchEvent(new CustomEvent("plot:click", { bubbles: true, detail: { points: [hit.point] } }));
}

// The figure as a PNG at twice its size (for a slide or a report).
function png(el) {
  const s = el._rlcPlot; if (!s) return;
  const clone = s.svg.cloneNode(true);
  clone.querySelector(".rlc-cursor") && clone.querySelector(".rlc-cursor").remove();
  const W = Number(s.svg.getAttribute("width")), H = Number(s.svg.getAttribute("height"));
  const url = URL.createObjectURL(new Blob([new XMLSerializer().serializeToString(clone)], { type: "image/svg+xml" }));
  const img = new Image();
  img.onload = () => canvasImage(s).then((cells) => {
    const canvas = document.createElement("canvas"); canvas.width = W * 2; canvas.height = H * 2;
    const ctx = canvas.getContext("2d"); ctx.fillStyle = "#fff"; ctx.fillRect(0, 0, canvas.width, canvas.height);
    ctx.scale(2, 2);
    if (cells) ctx.drawImage(cells, 0, 0, W, H);  // a grid's cells, under the axes
    ctx.drawImage(img, 0, 0, W, H); URL.revokeObjectURL(url);
    canvas.toBlob((blob) => {
      const a = document.createElement("a"); a.href = URL.createObjectURL(blob); a.download = "plot.png"; a.click();
    });
  });
  img.src = url;
}

// Plotly, loaded once when a figure needs it (its URL is the page's meta rlc-plotly).
let plotlyLoading = null;
function plotly() {
  if (window.Plotly) return Promise.resolve(window.Plotly);
  if (!plotlyLoading) {
    plotlyLoading = new Promise((resolve, reject) => {
      const meta = document.querySelector("meta[name=rlc-plotly]");
      if (!meta) { reject(new Error("no Plotly on this page")); return; }
      const script = document.createElement("script");
      script.src = meta.content; script.onload = () => resolve(window.Plotly); script.onerror = reject;
      document.head.appendChild(script);
    });
  }
  return plotlyLoading;
}
// Forget this module's drawing in el (before Plotly draws there).
function clear(el) {
  if (!el._rlcPlot) return;
  clearTimeout(el._rlcPlot.tableTimer);
  dropCanvas(el._rlcPlot);
  for (const x of el.querySelectorAll(".rlc-plot, .rlc-tip, .rlc-png, .rlc-zoom, .rlc-canvas, table.visually-hidden")) x.remove();
  el._rlcPlot = null;
}

export { draw, supports, plotly, clear };
