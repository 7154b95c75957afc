// A figure's axes (ranges, ticks, margins grown to fit, equal units for a grid), its colour
// bar and its legend.
import { at, esc, f1, fmt, linearTicks, lines, logTicks, powerLabel, svgText, textWidth, wrap } from "./plot-basics.js";
import { DASH, SYMBOLS } from "./plot-shapes.js";

// --- axes ----------------------------------------------------------------------------------
const axisKey = (ref) => (!ref || ref === "y" ? "yaxis" : "yaxis" + ref.slice(1));
function dataRange(values, log) {
  let lo = Infinity, hi = -Infinity;
  for (const v of values) {
    if (v === null || v === undefined || !Number.isFinite(v) || (log && v <= 0)) continue;
    const u = log ? Math.log10(v) : v;
    if (u < lo) lo = u; if (u > hi) hi = u;
  }
  if (lo === Infinity) return log ? [0, 1] : [0, 1];
  if (lo === hi) return [lo - 1, hi + 1];
  return [lo, hi];
}
// whole numbers only (episodes, sweeps, an integer return): no tick at 2.5 of them
const whole = (values) => values.length > 0 && values.every((v) => v === null || v === undefined || Number.isInteger(v));
// an axis's ticks: powers of ten on a log axis, whole numbers where the data are
function ticksOf(a, n, integer) {
  if (a.log) return logTicks(a.r[0], a.r[1], n).map((v) => [v, powerLabel(v)]);
  return linearTicks(a.r[0], a.r[1], n, integer).map((v) => [v, fmt(v)]);
}
function traceX(t) { return t.type === "heatmap" ? t.z[0].map((_, i) => i) : t.x || []; }
function traceY(t) {
  if (t.type === "heatmap") return t.z.map((_, i) => i);
  if (t.type === "box") return [].concat(t.lowerfence || [], t.upperfence || []);
  if (t.type === "bar") {
    const e = t.error_y && t.error_y.array;
    return (t.y || []).concat([0], e ? t.y.map((v, i) => v + (e[i] || 0)) : []);
  }
  return t.y || [];
}
// Each axis: its range (log10 units on a log axis, as in Plotly) and pixel span.
function axes(fig, W, H) {
  const L = fig.layout, m = Object.assign({ l: 80, r: 80, t: 100, b: 80 }, L.margin || {});
  const font = (L.font && L.font.size) || 12;
  const x = Object.assign({}, L.xaxis || {});
  const ykeys = [...new Set(["yaxis"].concat(fig.data.map((t) => axisKey(t.yaxis))))].filter((k) => L[k] || k === "yaxis");
  const ca = L.coloraxis, colorbar = ca && ca.showscale !== false && fig.data.some((t) => t.coloraxis);
  const ys = {};
  for (const k of ykeys) ys[k] = Object.assign({ domain: [0, 1] }, L[k] || {});
  // ranges
  const xs = fig.data.flatMap(traceX);
  x.log = x.type === "log";
  x.r = x.range ? x.range.slice() : dataRange(xs, x.log);
  for (const [k, y] of Object.entries(ys)) {
    y.log = y.type === "log";
    if (y.range) { y.r = y.range.slice(); continue; }
    const vals = fig.data.filter((t) => axisKey(t.yaxis) === k).flatMap(traceY);
    y.whole = whole(vals);
    const r = dataRange(vals, y.log), pad = 0.05 * (r[1] - r[0]);
    y.r = [r[0] - pad, r[1] + pad];
    if (y.autorange === "reversed") y.r.reverse();
  }
  // margins grown to fit the tick labels and titles (Plotly's automargin)
  let left = m.l, bottom = m.b;
  for (const y of Object.values(ys)) {
    if (y.visible === false) continue;
    y.ticks = y.tickvals ? y.tickvals.map((v, i) => [v, y.ticktext ? y.ticktext[i] : fmt(v)]) : null;
    y.font = (y.tickfont && y.tickfont.size) || font;
    y.titleSize = (y.title && y.title.font && y.title.font.size) || font;
  }
  const right = m.r + (colorbar ? 62 : 0);
  const box = { x0: left, x1: Math.max(left + 20, W - right), y0: m.t, y1: Math.max(m.t + 20, H - bottom) };
  // y ticks need the pixel span; x ticks need the final left margin: two passes
  for (const y of Object.values(ys)) {
    if (y.visible === false) continue;
    const span = (box.y1 - box.y0) * (y.domain[1] - y.domain[0]);
    y.titleText = y.title && y.title.text ? wrap(y.title.text, y.titleSize, Math.max(span, 120)) : "";
    y.titleLines = y.titleText ? lines(y.titleText).length : 0;
    // two ticks at least, however short the panel
    if (!y.ticks) y.ticks = ticksOf(y, Math.max(2, span / 40), y.whole);
    const w = Math.max(0, ...y.ticks.map(([, t]) => textWidth(t, y.font))) + 10 + (y.titleLines ? y.titleLines * y.titleSize * 1.25 + 10 : 0);
    if (w > left) left = w;
  }
  box.x0 = left;
  if (x.visible !== false) {
    x.font = (x.tickfont && x.tickfont.size) || font;
    const need = x.font * 1.2 * Math.max(1, ...(x.ticktext || ["0"]).map((t) => lines(t).length)) + 8 +
                 (x.title && x.title.text ? x.title.font && x.title.font.size ? x.title.font.size * 1.3 : font * 1.3 : 0);
    if (need > bottom - legendHeight(fig, W)) { bottom = need + legendHeight(fig, W); box.y1 = Math.max(m.t + 20, H - bottom); }
  }
  // equal units (a grid's cells are square), the spare room split on both sides
  const px = { x0: box.x0, x1: box.x1 };
  for (const y of Object.values(ys)) {
    y.p0 = box.y1 - y.domain[0] * (box.y1 - box.y0); y.p1 = box.y1 - y.domain[1] * (box.y1 - box.y0);
  }
  const anchored = Object.values(ys).find((y) => y.scaleanchor === "x");
  if (anchored) {
    const ux = Math.abs(x.r[1] - x.r[0]), uy = Math.abs(anchored.r[1] - anchored.r[0]);
    // a cell a whole number of device pixels wide, its corners on pixels: crisp gaps, and a
    // canvas can repaint one cell without touching its neighbours' pixels
    const dpr = window.devicePixelRatio || 1, on = (v) => Math.round(v * dpr) / dpr;
    let k = Math.min((px.x1 - px.x0) / ux, (anchored.p0 - anchored.p1) / uy);
    if (k * dpr >= 2) k = Math.floor(k * dpr) / dpr;
    const cx = (px.x0 + px.x1) / 2, cy = (anchored.p0 + anchored.p1) / 2;
    px.x0 = on(cx - k * ux / 2); px.x1 = px.x0 + k * ux;
    anchored.p1 = on(cy - k * uy / 2); anchored.p0 = anchored.p1 + k * uy;
  }
  x.p0 = px.x0; x.p1 = px.x1;
  if (x.visible !== false && !x.tickvals) {
    x.ticks = ticksOf(x, (x.p1 - x.p0) / 90, whole(xs));
  } else if (x.tickvals) x.ticks = x.tickvals.map((v, i) => [v, x.ticktext ? x.ticktext[i] : fmt(v)]);
  const map = (a) => {
    const f = a.log ? (v) => (v > 0 ? Math.log10(v) : NaN) : (v) => v, k = (a.p1 - a.p0) / (a.r[1] - a.r[0] || 1);
    a.px = (v) => a.p0 + (f(v) - a.r[0]) * k;
    a.inv = (p) => { const u = a.r[0] + (p - a.p0) / k; return a.log ? 10 ** u : u; };
  };
  map(x); Object.values(ys).forEach(map);
  return { x, ys, box, colorbar, font, W, H, m, anchored: Boolean(anchored) };
}
function legendItems(fig) {
  if (fig.layout.showlegend === false) return [];
  const many = fig.data.filter((t) => t.name && t.showlegend !== false && t.type !== "heatmap");
  if (many.length < 2 && fig.layout.showlegend !== true) return [];
  return many;
}
function legendHeight(fig, W) {
  const items = legendItems(fig);
  if (!items.length) return 0;
  return legendRows(items, W).length * 22 + 4;
}
function legendRows(items, W) {
  const rows = [[]]; let x = 4;
  for (const t of items) {
    const w = 36 + textWidth(t.name, 13);
    if (x + w > W - 4 && rows[rows.length - 1].length) { rows.push([]); x = 4; }
    rows[rows.length - 1].push({ t, x }); x += w + 10;
  }
  return rows;
}
function axesSVG(A, fig) {
  const out = [], { x, ys, box } = A;
  const ylist = Object.values(ys);
  const lowest = ylist.reduce((a, b) => (b.p0 > a.p0 ? b : a), ylist[0]);
  if (x.visible !== false) {
    const yb = lowest.p0;
    for (const [v, label] of x.ticks || []) {
      const px = x.px(v);
      if (!(px >= x.p0 - 0.5 && px <= x.p1 + 0.5)) continue;
      if (x.showgrid !== false && !x.tickvals) for (const y of ylist) if (y.visible !== false) out.push(`<path d="M${f1(px)},${f1(y.p0)}V${f1(y.p1)}" stroke="#e6e6e6"/>`);
      // a label at the edge of the figure is kept inside it
      const half = Math.max(...lines(label).map((l) => textWidth(l.text, l.size || x.font))) / 2;
      const [tx, anchor] = px + half > A.W - 2 ? [A.W - 2, "end"] : px - half < 2 ? [2, "start"] : [px, "middle"];
      out.push(svgText(tx, yb + x.font + 4, label, x.font, `text-anchor="${anchor}" fill="#333"`));
    }
    if (x.title && x.title.text) {
      const size = (x.title.font && x.title.font.size) || A.font;
      const nl = Math.max(1, ...(x.ticks || []).map(([, l]) => lines(l).length));
      out.push(svgText((x.p0 + x.p1) / 2, yb + x.font * 1.2 * nl + size + 8, x.title.text, size, 'text-anchor="middle" fill="#333"'));
    }
  }
  for (const y of ylist) {
    if (y.visible === false) continue;
    for (const [v, label] of y.ticks || []) {
      const py = y.px(v);
      if (!(py <= y.p0 + 0.5 && py >= y.p1 - 0.5)) continue;
      if (y.showgrid !== false) out.push(`<path d="M${f1(x.p0)},${f1(py)}H${f1(x.p1)}" stroke="${v === 0 && !y.log ? "#999" : "#e6e6e6"}"/>`);
      out.push(`<text x="${f1(x.p0 - 6)}" y="${f1(py)}" font-size="${y.font}" text-anchor="end" dominant-baseline="central" fill="#333">${esc(label)}</text>`);
    }
    if (y.titleLines) {
      const tw = Math.max(0, ...(y.ticks || []).map(([, t]) => textWidth(t, y.font)));
      const cx = x.p0 - tw - 16 - (y.titleLines - 1) * y.titleSize * 1.2, cy = (y.p0 + y.p1) / 2;
      out.push(`<g transform="translate(${f1(cx)},${f1(cy)}) rotate(-90)">${svgText(0, 0, y.titleText, y.titleSize, 'text-anchor="middle" fill="#333"')}</g>`);
    }
  }
  return out.join("") + (box ? "" : "");
}
function colorbarSVG(A, ca, id) {
  const cb = ca.colorbar || {}, th = cb.thickness || 12, len = cb.len || 0.9;
  const x0 = A.W - A.m.r - 56, h = (A.box.y1 - A.box.y0) * len, y0 = A.box.y0 + (A.box.y1 - A.box.y0 - h) / 2;
  const stops = ca.colorscale.map(([t, c]) => `<stop offset="${t}" stop-color="${c}"/>`).join("");
  const size = (cb.tickfont && cb.tickfont.size) || 12;
  const digits = /\.(\d)~r/.exec(cb.tickformat || "");
  let out = `<defs><linearGradient id="${id}" x1="0" y1="1" x2="0" y2="0">${stops}</linearGradient></defs>` +
            `<rect x="${f1(x0)}" y="${f1(y0)}" width="${th}" height="${f1(h)}" fill="url(#${id})" stroke="#999" stroke-width=".5"/>`;
  for (const v of linearTicks(ca.cmin, ca.cmax, Math.max(2, h / 45))) {
    const py = y0 + h - (v - ca.cmin) / (ca.cmax - ca.cmin || 1) * h;
    out += `<path d="M${f1(x0 + th)},${f1(py)}h3" stroke="#333"/><text x="${f1(x0 + th + 5)}" y="${f1(py)}" font-size="${size}" dominant-baseline="central" fill="#333">${esc(fmt(v, digits ? Number(digits[1]) : 4))}</text>`;
  }
  return out;
}
function legendSVG(fig, A) {
  const items = legendItems(fig);
  if (!items.length) return "";
  const rows = legendRows(items, A.W), out = [];
  rows.forEach((row, k) => {
    const y = A.H - (rows.length - k) * 22 + 9;
    for (const { t, x } of row) {
      const color = (t.line && t.line.color) || (t.marker && typeof t.marker.color === "string" && t.marker.color) ||
                    (t.marker && t.marker.line && t.marker.line.color) || t.fillcolor || "#444";
      if (t.type === "bar" || t.type === "box") out.push(`<rect x="${x}" y="${y - 6}" width="26" height="12" fill="${t.type === "box" ? t.fillcolor || "none" : color}" stroke="${t.type === "box" ? color : "none"}"/>`);
      else if ((t.mode || "lines").includes("lines")) out.push(`<path d="M${x},${y}h26" stroke="${color}" stroke-width="${Math.min(4, (t.line && t.line.width) || 2)}"${t.line && DASH[t.line.dash] ? ` stroke-dasharray="${DASH[t.line.dash]}"` : ""}/>`);
      else out.push(`<path transform="translate(${x + 13},${y}) scale(5)" d="${SYMBOLS[at(t.marker.symbol, 0)] || SYMBOLS.circle}" fill="${String(at(t.marker.symbol, 0) || "").includes("open") ? "none" : color}" stroke="${color}" stroke-width=".4"/>`);
      out.push(`<text x="${x + 32}" y="${y}" font-size="13" dominant-baseline="central" fill="#222">${esc(t.name)}</text>`);
    }
  });
  return out.join("");
}

export { axisKey, axes, axesSVG, colorbarSVG, legendSVG };
