// A small SVG plotter for the figures this app draws most: the grid's heatmap with its marks,
// the curves (lines, bands of one standard error, panels, log axes, a legend) and the arms
// of a k-armed testbed (bars, boxes, markers). It reads the same {data, layout} figures as Plotly, so a view
// builds one figure whichever draws it. A page draws with it at once; Plotly (several MB to
// parse on a slow laptop or phone) is loaded only for a figure this cannot draw
// (RLCPlot.supports says which). Each trace is one SVG group whose markup is replaced only
// when it changed, so a frame that changes the values and the arrows costs two groups.
// Hover shows a tooltip; a click on a cell or point sends "plot:click" with Plotly's event
// shape ({points: [{x, y, customdata}]}); the PNG button downloads the figure.
"use strict";
(function () {
  const { FONT, merge } = window.RLCPaint;  // paint.js, loaded before this file
  const SYMBOLS = {  // paths of about unit radius
    square: "M-1,-1H1V1H-1Z", "square-open": "M-1,-1H1V1H-1Z",
    circle: "M1,0A1,1 0 1,1 -1,0A1,1 0 1,1 1,0Z", "circle-open": "M1,0A1,1 0 1,1 -1,0A1,1 0 1,1 1,0Z",
    "circle-dot": "M1,0A1,1 0 1,1 -1,0A1,1 0 1,1 1,0ZM.25,0A.25,.25 0 1,1 -.25,0A.25,.25 0 1,1 .25,0Z",
    "circle-open-dot": "M1,0A1,1 0 1,1 -1,0A1,1 0 1,1 1,0ZM.25,0A.25,.25 0 1,1 -.25,0A.25,.25 0 1,1 .25,0Z",
    star: "M0,-1.1L.32,-.35L1.05,-.34L.5,.14L.68,.9L0,.48L-.68,.9L-.5,.14L-1.05,-.34L-.32,-.35Z",
    "diamond-open": "M0,-1.3L1.3,0L0,1.3L-1.3,0Z",
    "triangle-up": "M-1.15,.67H1.15L0,-1.33Z", "triangle-down": "M-1.15,-.67H1.15L0,1.33Z",
    "triangle-left": "M.67,-1.15V1.15L-1.33,0Z", "triangle-right": "M-.67,-1.15V1.15L1.33,0Z",
    "x-thin-open": "M-1,-1L1,1M1,-1L-1,1", "line-ew-open": "M-1,0H1",
  };
  // A symbol's path (about unit radius, absolute commands) as [command, numbers] pairs
  const OPS = {};
  function opsOf(d) {
    return OPS[d] || (OPS[d] = [...d.matchAll(/([MLHVAZ])([^MLHVAZ]*)/g)].map(([, c, a]) => [c, a.match(/-?(?:\d+\.?\d*|\.\d+)/g) || []].map((v, k) => (k ? v.map(Number) : v))));
  }
  // ... drawn at x, y with radius r
  function place(d, x, y, r) {
    let out = "";
    for (const [c, a] of opsOf(d)) {
      if (c === "H") out += "H" + f1(x + a[0] * r);
      else if (c === "V") out += "V" + f1(y + a[0] * r);
      else if (c === "A") out += `A${f1(a[0] * r)},${f1(a[1] * r)} ${a[2]} ${a[3]},${a[4]} ${f1(x + a[5] * r)},${f1(y + a[6] * r)}`;
      else if (c === "Z") out += "Z";
      else { out += c; for (let k = 0; k < a.length; k += 2) out += (k ? " " : "") + f1(x + a[k] * r) + "," + f1(y + a[k + 1] * r); }
    }
    return out;
  }
  // A symbol's box at unit radius [x0, y0, x1, y1] (its arcs are circles about the centre)
  const BOXES = {};
  function symbolBox(sym) {
    if (BOXES[sym]) return BOXES[sym];
    const xs = [0], ys = [0];
    for (const [c, a] of opsOf(SYMBOLS[sym] || SYMBOLS.circle)) {
      if (c === "H") xs.push(a[0]);
      else if (c === "V") ys.push(a[0]);
      else if (c === "A") { xs.push(a[0], -a[0], a[5]); ys.push(a[1], -a[1], a[6]); }
      else for (let k = 0; k + 1 < a.length; k += 2) { xs.push(a[k]); ys.push(a[k + 1]); }
    }
    return (BOXES[sym] = [Math.min(...xs), Math.min(...ys), Math.max(...xs), Math.max(...ys)]);
  }
  const DASH = { dot: "2,3", dash: "6,4", dashdot: "6,3,2,3" };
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

  // --- numbers -----------------------------------------------------------------------------
  function fmt(v, digits) {  // 10,000 and 0.0001, never 10k or 1e-4
    if (v === null || v === undefined || Number.isNaN(v)) return "";
    if (v === 0) return "0";
    const a = Math.abs(v);
    if (a < 1e-6 || a >= 1e15) return Number(v).toLocaleString("en", { maximumSignificantDigits: digits || 6 });
    const text = String(Number(Number(v).toPrecision(digits || 6)));  // 0.1 + 0.2 -> "0.3"
    const [whole, part] = (text.includes("e") ? Number(text).toFixed(12).replace(/\.?0+$/, "") : text).split(".");
    return whole.replace(/\B(?=(\d{3})+(?!\d))/g, ",") + (part ? "." + part : "");
  }
  function niceStep(span, n) {
    const raw = span / Math.max(1, n), mag = 10 ** Math.floor(Math.log10(raw)), r = raw / mag;
    return mag * (r <= 1 ? 1 : r <= 2 ? 2 : r <= 2.5 ? 2.5 : r <= 5 ? 5 : 10);
  }
  function linearTicks(lo, hi, n) {
    const a = Math.min(lo, hi), b = Math.max(lo, hi);
    if (!(b > a)) return [a];
    const step = niceStep(b - a, n), out = [];
    for (let v = Math.ceil(a / step - 1e-9) * step; v <= b + step * 1e-9; v += step) out.push(Math.abs(v) < step * 1e-9 ? 0 : +v.toPrecision(12));
    return out;
  }
  function logTicks(lo, hi, n) {  // lo, hi in log10 units
    const a = Math.min(lo, hi), b = Math.max(lo, hi), out = [];
    const every = Math.max(1, Math.ceil((b - a) / Math.max(1, n)));
    for (let k = Math.ceil(a - 1e-9); k <= b + 1e-9; k += every) out.push(10 ** k);
    if (out.length < 2) for (const m of [2, 5]) for (let k = Math.floor(a); k <= b; k++) {
      const v = m * 10 ** k; if (Math.log10(v) >= a && Math.log10(v) <= b) out.push(v);
    }
    return out.sort((x, y) => x - y);
  }
  const esc = (x) => String(x).replace(/&/g, "&amp;").replace(/</g, "&lt;").replace(/"/g, "&quot;");
  const at = (v, i) => (Array.isArray(v) ? v[i] : v);
  const f1 = (x) => (Math.round(x * 10) / 10).toString();
  // Plotly's rich text as SVG: <br> makes lines, other tags are dropped (their font size kept)
  function lines(text) {
    return String(text === undefined || text === null ? "" : text).split(/<br\s*\/?>/i).map((part) => {
      const size = /font-size:\s*(\d+)px/.exec(part);
      return { text: part.replace(/<[^>]*>/g, "").replace(/&amp;/g, "&"), size: size ? Number(size[1]) : null };
    });
  }
  function textWidth(text, size) { return String(text).length * size * 0.56; }
  // A title too long for its room broken after its commas (and before a parenthesis)
  function wrap(text, size, room) {
    return String(text).split(/<br\s*\/?>/i).map((line) => {
      if (textWidth(line.replace(/<[^>]*>/g, ""), size) <= room) return line;
      const words = line.split(/(?<=, )|(?= \()/), out = [""];
      for (const w of words) {
        const cur = out[out.length - 1];
        if (cur && textWidth((cur + w).replace(/<[^>]*>/g, ""), size) > room) out.push(w.replace(/^ /, ""));
        else out[out.length - 1] = cur + w;
      }
      return out.join("<br>");
    }).join("<br>");
  }
  function svgText(x, y, text, size, attrs, lineHeight) {  // multi-line text, first line at y
    const ls = lines(text);
    let out = `<text x="${f1(x)}" y="${f1(y)}" font-size="${size}" ${attrs || ""}>`;
    ls.forEach((l, i) => {
      out += `<tspan x="${f1(x)}"${i ? ` dy="${f1((lineHeight || 1.2) * (l.size || size))}"` : ""}${l.size ? ` font-size="${l.size}"` : ""}>${esc(l.text)}</tspan>`;
    });
    return out + "</text>";
  }

  // --- colour --------------------------------------------------------------------------------
  function hex(c) { return [1, 3, 5].map((i) => parseInt(c.slice(i, i + 2), 16)); }
  function colourAt(scale, t) {
    t = Math.max(0, Math.min(1, t));
    for (let i = 1; i < scale.length; i++) {
      if (t <= scale[i][0]) {
        const [t0, c0] = scale[i - 1], [t1, c1] = scale[i];
        const u = (t - t0) / (t1 - t0 || 1), a = hex(c0), b = hex(c1);
        return a.map((x, j) => x + u * (b[j] - x));
      }
    }
    return hex(scale[scale.length - 1][1]);
  }
  // A colour scale's colours: a colour in steps is computed once per run (the scale is fixed
  // for the run), not once per cell and frame.
  let lastPainter = { key: null, fn: null };
  function painter(ca) {
    if (!ca || !ca.colorscale) return (c) => c || "#000";
    const key = JSON.stringify([ca.colorscale, ca.cmin, ca.cmax]);
    if (lastPainter.key === key) return lastPainter.fn;
    const span = ca.cmax - ca.cmin || 1, memo = new Map();
    const rgb = (t) => `rgb(${colourAt(ca.colorscale, t).map(Math.round).join(",")})`;
    const fn = (c, steps) => {
      if (typeof c !== "number") return c || "#000";
      const t = (c - ca.cmin) / span;
      if (!steps) return rgb(t);
      const k = Math.round(Math.max(0, Math.min(1, t)) * steps) * 1000 + steps;
      let out = memo.get(k);
      if (out === undefined) memo.set(k, out = rgb(Math.round(t * steps) / steps));
      return out;
    };
    lastPainter = { key, fn };
    return fn;
  }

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
      if (!y.ticks) y.ticks = (y.log ? logTicks(y.r[0], y.r[1], Math.max(2, span / 40)) : linearTicks(y.r[0], y.r[1], Math.max(2, span / 40))).map((v) => [v, fmt(v)]);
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
      x.ticks = (x.log ? logTicks(x.r[0], x.r[1], (x.p1 - x.p0) / 90) : linearTicks(x.r[0], x.r[1], (x.p1 - x.p0) / 90)).map((v) => [v, fmt(v)]);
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

  // --- traces --------------------------------------------------------------------------------
  // A heatmap or scatter trace becomes shapes, drawn as SVG (curves) or on a canvas (a grid,
  // redrawn on every frame of a playing run: no element to style or lay out):
  // a path {d, fill, stroke, sw, rule, dash, join, opacity} or a text {t, x, y, size, fill, anchor}.
  function shapeSVG(it) {
    if (it.t !== undefined) {
      return `<text x="${f1(it.x)}" y="${f1(it.y)}" font-size="${it.size}" fill="${it.fill}" text-anchor="${it.anchor}" dominant-baseline="central">${esc(it.t)}</text>`;
    }
    const stroke = it.stroke && it.stroke !== "none" ? ` stroke="${it.stroke}" stroke-width="${it.sw}"` : "";
    return `<path d="${it.d}" fill="${it.fill || "none"}"${it.rule ? ' fill-rule="evenodd"' : ""}${stroke}` +
           `${it.dash ? ` stroke-dasharray="${it.dash}"` : ""}${it.join ? ` stroke-linejoin="${it.join}"` : ""}` +
           `${it.opacity !== undefined && it.opacity !== 1 ? ` opacity="${it.opacity}"` : ""}/>`;
  }
  // A shape may say the grid cell it belongs to (cx, cy: the cell's column and row in data
  // units), so a grid on a canvas repaints only the cells whose shapes changed, and its layer
  // (0 areas, 1 lines, 2 marker fills, 3 marker outlines; texts last), so shapes of one style
  // merge into one path without changing what is drawn over what.
  function heatmapShapes(t, A, paint) {
    const out = [], xg = (t.xgap || 0) / 2, yg = (t.ygap || 0) / 2;
    t.z.forEach((row, r) => row.forEach((v, c) => {
      if (v === null || v === undefined) return;
      const xa = A.x.px(c - 0.5), xb = A.x.px(c + 0.5), ya = A.y.px(r - 0.5), yb = A.y.px(r + 0.5);
      const w = f1(Math.max(0, Math.abs(xb - xa) - 2 * xg)), h = f1(Math.max(0, Math.abs(yb - ya) - 2 * yg));
      // the colour scale in 128 steps, finer than the eye tells apart: a few colours, a few paths
      out.push({ d: `M${f1(Math.min(xa, xb) + xg)},${f1(Math.min(ya, yb) + yg)}h${w}v${h}h-${w}Z`, fill: paint(v, 128), layer: 0, cx: c, cy: r });
    }));
    return out;
  }
  function scatterShapes(t, A, paint) {
    const n = t.x.length, px = new Float64Array(n), py = new Float64Array(n);  // each point mapped once
    for (let i = 0; i < n; i++) {
      const x = t.x[i], y = t.y[i];
      px[i] = x === null || x === undefined ? NaN : A.x.px(x);
      py[i] = y === null || y === undefined ? NaN : A.y.px(y);
    }
    const mode = t.mode || (n <= 20 ? "lines+markers" : "lines"), m = t.marker || {};
    const out = [], ok = (i) => Number.isFinite(px[i]) && Number.isFinite(py[i]);
    if (t.fill === "toself") {
      let d = "";
      for (let i = 0; i < n; i++) if (ok(i)) d += (d ? "L" : "M") + f1(px[i]) + "," + f1(py[i]);
      if (d) out.push({ d: d + "Z", fill: t.fillcolor || "rgba(0,0,0,.2)", layer: 0 });
    }
    const line = t.line || {};
    if (mode.includes("lines") && !(t.fill && !line.width)) {
      // each stroke from a point to the next break; strokes of one or two points (a grid's
      // arrow shafts) belong to the cell where they start
      const runs = [];
      for (let i = 0; i < n; i++) {
        if (!ok(i)) continue;
        if (!i || !ok(i - 1)) runs.push({ d: "", i, n: 0 });
        const run = runs[runs.length - 1];
        run.d += (run.n++ ? "L" : "M") + f1(px[i]) + "," + f1(py[i]);
      }
      const style = { stroke: line.color || "#1f77b4", sw: line.width === undefined ? 2 : line.width,
                      dash: DASH[line.dash], join: "round", opacity: t.opacity, layer: 1 };
      if (runs.some((r) => r.n > 2)) { if (runs.length) out.push(Object.assign({ d: runs.map((r) => r.d).join("") }, style)); }
      else {
        for (const r of runs) {
          const j = r.i + r.n - 1, e = style.sw / 2 + 1;
          out.push(Object.assign({ d: r.d, cx: Math.round(t.x[r.i]), cy: Math.round(t.y[r.i]),
                                   bb: [Math.min(px[r.i], px[j]) - e, Math.min(py[r.i], py[j]) - e, Math.max(px[r.i], px[j]) + e, Math.max(py[r.i], py[j]) + e] }, style));
        }
      }
    }
    if (mode.includes("markers")) {
      const ml = m.line || {};
      for (let i = 0; i < n; i++) {
        const size = at(m.size, i) || 6, sym = at(m.symbol, i) || "circle";
        if (!ok(i) || !(size > 0)) continue;
        const x = px[i], y = py[i], cx = Math.round(t.x[i]), cy = Math.round(t.y[i]);
        if (sym === "arrow") {  // pointing away from the previous point
          if (!i || !ok(i - 1)) continue;
          let dx = x - px[i - 1], dy = y - py[i - 1]; const len = Math.hypot(dx, dy) || 1;
          dx /= len; dy /= len;
          const tip = [x + dx * size * 0.35, y + dy * size * 0.35], base = [x - dx * size * 0.65, y - dy * size * 0.65], w = size * 0.45;
          const vx = [tip[0], base[0] - dy * w, base[0] + dy * w], vy = [tip[1], base[1] + dx * w, base[1] - dx * w];
          out.push({ d: `M${f1(vx[0])},${f1(vy[0])}L${f1(vx[1])},${f1(vy[1])}L${f1(vx[2])},${f1(vy[2])}Z`,
                     fill: paint(at(m.color, i)), layer: 2, cx, cy,
                     // the box it covers, for a canvas that repaints a cell at a time
                     bb: [Math.min(...vx) - 0.5, Math.min(...vy) - 0.5, Math.max(...vx) + 0.5, Math.max(...vy) + 0.5] });
          continue;
        }
        const r = size / 2, open = sym.includes("open");
        const colour = at(m.color, i) === undefined || at(m.color, i) === null ? line.color : at(m.color, i);  // 0 is a value
        const fill = open ? "none" : paint(colour, 128);
        const stroke = open ? paint(at(ml.color, i) || colour) : at(ml.color, i) ? paint(at(ml.color, i)) : "none";
        const sw = at(ml.width, i) || (open ? 1.5 : 0);
        const d = place(SYMBOLS[sym] || SYMBOLS.circle, x, y, r), box = symbolBox(sym), e = sw / 2 + 0.5;
        const bb = [x + box[0] * r - e, y + box[1] * r - e, x + box[2] * r + e, y + box[3] * r + e];
        if (fill !== "none") out.push({ d, fill, rule: true, layer: 2, cx, cy, bb });
        // round joins: a thick outline does not reach past its corners
        if (stroke !== "none" && sw > 0) out.push({ d, stroke, sw, join: "round", layer: 3, cx, cy, bb });
      }
    }
    if (mode.includes("text") && t.text) {
      const f = t.textfont || {}, right = t.textposition === "middle right";
      for (let i = 0; i < n; i++) {
        const text = at(t.text, i);
        if (!ok(i) || text === "" || text === undefined || text === null) continue;
        const offset = right ? (at(m.size, i) || 0) / 2 + 3 : 0;  // right of its own marker (a wall's is large)
        const size = at(f.size, i) || 12, x = px[i] + offset, w = textWidth(text, size) + 2;  // its box: about
        out.push({ t: text, x, y: py[i], size, fill: at(f.color, i) || "#000", anchor: right ? "start" : "middle",
                   cx: Math.round(t.x[i]), cy: Math.round(t.y[i]), bb: [right ? x - 1 : x - w / 2, py[i] - size * 0.7, right ? x + w : x + w / 2, py[i] + size * 0.7] });
      }
    }
    return out;
  }
  function barSVG(t, A, paint) {
    const out = [], w = 0.8, m = t.marker || {};
    const y0 = A.y.px(0);
    t.x.forEach((xv, i) => {
      const v = t.y[i]; if (v === null || v === undefined) return;
      const xa = A.x.px(xv - w / 2), xb = A.x.px(xv + w / 2), yv = A.y.px(v);
      out.push(`<rect x="${f1(xa)}" y="${f1(Math.min(y0, yv))}" width="${f1(xb - xa)}" height="${f1(Math.abs(y0 - yv))}" fill="${paint(at(m.color, i) || "#1f77b4")}"/>`);
      const e = t.error_y;
      if (e && e.array && e.array[i]) {
        const top = A.y.px(v + e.array[i]), cx = A.x.px(xv), cap = 4;
        out.push(`<path d="M${f1(cx)},${f1(yv)}V${f1(top)}M${f1(cx - cap)},${f1(top)}H${f1(cx + cap)}" stroke="${e.color || "#000"}" stroke-width="${e.thickness || 2}" fill="none"/>`);
      }
    });
    return out.join("");
  }
  function boxSVG(t, A) {
    const out = [], w = 0.3, line = t.line || {}, stroke = line.color || "#444", sw = line.width || 1;
    t.x.forEach((xv, i) => {
      const xa = A.x.px(xv - w), xb = A.x.px(xv + w), cx = A.x.px(xv);
      const [q1, md, q3, lo, hi] = [t.q1[i], t.median[i], t.q3[i], t.lowerfence[i], t.upperfence[i]].map((v) => A.y.px(v));
      out.push(`<rect x="${f1(xa)}" y="${f1(Math.min(q1, q3))}" width="${f1(xb - xa)}" height="${f1(Math.abs(q3 - q1))}" fill="${t.fillcolor || "none"}" stroke="${stroke}" stroke-width="${sw}"/>` +
               `<path d="M${f1(xa)},${f1(md)}H${f1(xb)}M${f1(cx)},${f1(q3)}V${f1(hi)}M${f1(cx)},${f1(q1)}V${f1(lo)}M${f1(cx - (cx - xa) / 2)},${f1(hi)}H${f1(cx + (cx - xa) / 2)}M${f1(cx - (cx - xa) / 2)},${f1(lo)}H${f1(cx + (cx - xa) / 2)}" stroke="${stroke}" stroke-width="${sw}" fill="none"/>`);
    });
    return out.join("");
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
    const W = fig.layout.width || el.clientWidth || 600, H = fig.layout.height || el.clientHeight || 400;
    const A = axes(fig, W, H);
    const ca = fig.layout.coloraxis, paint = painter(ca);
    s.fig = fig; s.A = A;
    const onCanvas = A.anchored && CANVAS, shapes = [];
    const parts = [];
    parts.push(axesSVG(A, fig));
    const clip = `${s.id}c`;
    parts.push(`<defs><clipPath id="${clip}"><rect x="${f1(A.x.p0 - 1)}" y="${f1(A.box.y0 - 1)}" width="${f1(A.x.p1 - A.x.p0 + 2)}" height="${f1(A.box.y1 - A.box.y0 + 2)}"/></clipPath></defs>`);
    for (const t of fig.data) {
      const ax = { x: A.x, y: A.ys[axisKey(t.yaxis)] || A.ys.yaxis };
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
      if (!window.RLCPaint.url || typeof HTMLCanvasElement.prototype.transferControlToOffscreen !== "function") throw new Error("no OffscreenCanvas");
      worker = new Worker(window.RLCPaint.url);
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
      else s.painter = new window.RLCPaint.Painter(c);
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
      const last = s.posted, same = window.RLCPaint.same;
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
    const num = (v) => (v === null || v === undefined ? "" : Math.abs(v) >= 100 ? v.toFixed(0) : v.toFixed(Math.abs(v) >= 10 ? 1 : 2));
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
    for (const x of el.querySelectorAll(".rlc-plot, .rlc-tip, .rlc-png, .rlc-canvas, table.visually-hidden")) x.remove();
    el._rlcPlot = null;
  }

  window.RLCPlot = { draw, supports, plotly, clear, fmt, colourAt };
})();
