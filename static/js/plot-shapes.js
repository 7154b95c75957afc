// A figure's traces as shapes: the symbols' paths, and heatmaps, scatters, bars and boxes
// as SVG or as shapes a canvas paints (paint.js).
import { at, esc, f1, textWidth } from "./plot-basics.js";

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
      const offset = right ? (at(m.size, i) || 0) / 2 + 3 : 0;  // right of its own marker (a block's is large)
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

export { SYMBOLS, DASH, shapeSVG, heatmapShapes, scatterShapes, barSVG, boxSVG };
