// Painting a grid's shapes on a canvas. plot.js turns a figure into shapes: a path {d, fill,
// stroke, sw, rule, dash, join, opacity} or a text {t, x, y, size, fill, anchor}, each with its
// layer and, on a grid, its cell. Where the browser can, a page's grids are painted here in a
// worker (the page hands its canvases over with transferControlToOffscreen), so a playing run
// costs the page's main thread only the building of its shapes; elsewhere the page paints
// with the same Painter itself. paint-worker.js is the worker.
const FONT = 'system-ui, -apple-system, "Segoe UI", Roboto, Arial, sans-serif';
const ANCHOR = { start: "left", middle: "center", end: "right" };

// A shape's look but not its place: shapes of one style and layer merge into one path.
const styleOf = (it) => `${it.layer}|${it.fill}|${it.rule}|${it.stroke}|${it.sw}|${it.dash}|${it.join}|${it.opacity}`;
// One trace's shapes with those of one style merged into one path (a grid's hundreds of
// triangles are a few paths to draw), layer by layer (0 areas, 1 lines, 2 marker fills,
// 3 marker outlines, texts last), so what is drawn over what does not change.
function merge(items) {
  const layers = [[], [], [], [], []];
  for (const it of items) layers[it.t !== undefined ? 4 : it.layer || 0].push(it);
  const out = [];
  for (const list of layers.slice(0, 4)) {
    const byStyle = new Map();
    for (const it of list) {
      const k = styleOf(it), p = byStyle.get(k);
      if (p) p.ds.push(it.d); else byStyle.set(k, { it, ds: [it.d] });
    }
    for (const { it, ds } of byStyle.values()) out.push(Object.assign({}, it, { d: ds.join("") }));
  }
  return out.concat(layers[4]);
}
function paintShapes(ctx, shapes) {
  for (const it of shapes) {
    ctx.globalAlpha = it.opacity === undefined ? 1 : it.opacity;
    if (it.t !== undefined) {
      ctx.font = `${it.size}px ${FONT}`; ctx.fillStyle = it.fill; ctx.textAlign = ANCHOR[it.anchor] || "center";
      ctx.textBaseline = "middle"; ctx.fillText(String(it.t), it.x, it.y);
      continue;
    }
    const path = new Path2D(it.d);
    if (it.fill && it.fill !== "none") { ctx.fillStyle = it.fill; ctx.fill(path, it.rule ? "evenodd" : "nonzero"); }
    if (it.stroke && it.stroke !== "none" && it.sw > 0) {
      ctx.strokeStyle = it.stroke; ctx.lineWidth = it.sw; ctx.lineJoin = it.join || "miter";
      ctx.setLineDash(it.dash ? it.dash.split(",").map(Number) : []);
      ctx.stroke(path);
    }
  }
  ctx.globalAlpha = 1;
}

// Do two shapes look the same and stand in the same place?
const same = (a, b) => a.d === b.d && a.fill === b.fill && a.stroke === b.stroke && a.sw === b.sw &&
  a.t === b.t && a.x === b.x && a.y === b.y && a.size === b.size && a.anchor === b.anchor && a.rule === b.rule &&
  a.dash === b.dash && a.join === b.join && a.opacity === b.opacity && a.layer === b.layer && a.cx === b.cx && a.cy === b.cy;
const cellKey = (r, c) => (r + 2048) * 8192 + (c + 2048);

// One canvas's painter. The canvas keeps what it shows, so a frame repaints only the cells
// where a shape changed, clipped to those cells: a shape whose box (bb) reaches into other
// cells counts in each of them. A frame that changes most cells, the figure's size or a
// shape not on a cell repaints the whole canvas.
// geom: {W, H, dpr, x: [p0, p1, r0, r1], y: [...]}, the grid's axes in CSS pixels.
class Painter {
  constructor(canvas) { this.canvas = canvas; this.ctx = canvas.getContext("2d"); this.traces = null; }
  paint(traces, geom) {
    const c = this.canvas, ctx = this.ctx, { W, H, dpr } = geom;
    const bw = Math.round(W * dpr), bh = Math.round(H * dpr);
    const resized = c.width !== bw || c.height !== bh;  // a resized canvas is blank: paint it whole
    if (resized) { c.width = bw; c.height = bh; }
    const axis = ([p0, p1, r0, r1]) => {
      const k = (p1 - p0) / (r1 - r0 || 1);
      return { px: (v) => p0 + (v - r0) * k, cell: (p) => Math.round(r0 + (p - p0) / k), n: Math.abs(r1 - r0) };
    };
    const X = axis(geom.x), Y = axis(geom.y);
    // each cell a shape covers, as f(cellKey) until f says true
    const cover = (it, f) => {
      if (it.cx === undefined) return true;
      if (!it.bb) return f(cellKey(it.cy, it.cx));
      const c0 = X.cell(it.bb[0]), c1 = X.cell(it.bb[2]), r0 = Y.cell(it.bb[1]), r1 = Y.cell(it.bb[3]);
      for (let r = Math.min(r0, r1); r <= Math.max(r0, r1); r++) {
        for (let col = Math.min(c0, c1); col <= Math.max(c0, c1); col++) if (f(cellKey(r, col))) return true;
      }
      return false;
    };
    const old = this.traces, place = [bw, bh, dpr, geom.x, geom.y].join(), dirty = new Set();
    let whole = !old || resized || this.place !== place || old.length !== traces.length;
    const mark = (it) => { if (cover(it, (k) => { dirty.add(k); })) whole = true; };
    for (let k = 0; k < traces.length && !whole; k++) {
      const a = old[k], b = traces[k];
      if (a.length === b.length) {  // mostly the same shapes in the same order
        for (let i = 0; i < a.length; i++) if (a[i] !== b[i] && !same(a[i], b[i])) { mark(a[i]); mark(b[i]); }
        continue;
      }
      const byCell = (list) => {  // shapes came or went: compare cell by cell
        const m = new Map();
        for (const it of list) { const key = it.cx === undefined ? "loose" : cellKey(it.cy, it.cx); if (m.has(key)) m.get(key).push(it); else m.set(key, [it]); }
        return m;
      };
      const ma = byCell(a), mb = byCell(b);
      for (const key of new Set([...ma.keys(), ...mb.keys()])) {
        const x = ma.get(key) || [], y = mb.get(key) || [];
        if (x.length === y.length && x.every((it, i) => same(it, y[i]))) continue;
        x.forEach(mark); y.forEach(mark);
      }
    }
    this.traces = traces; this.place = place;
    if (!whole && dirty.size > 0.6 * X.n * Y.n) whole = true;
    if (!whole && !dirty.size) return;  // nothing changed: the canvas already shows it
    ctx.setTransform(1, 0, 0, 1, 0, 0);
    if (whole) {
      ctx.clearRect(0, 0, bw, bh);
      ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
      for (const list of traces) paintShapes(ctx, merge(list));
      return;
    }
    // the changed cells in whole device pixels: cleared and painted exactly
    const clip = new Path2D();
    for (const key of dirty) {
      const r = Math.floor(key / 8192) - 2048, col = (key % 8192) - 2048;
      const xs = [X.px(col - 0.5) * dpr, X.px(col + 0.5) * dpr], ys = [Y.px(r - 0.5) * dpr, Y.px(r + 0.5) * dpr];
      const x0 = Math.floor(Math.min(...xs)), y0 = Math.floor(Math.min(...ys));
      clip.rect(x0, y0, Math.ceil(Math.max(...xs)) - x0, Math.ceil(Math.max(...ys)) - y0);
    }
    const touches = (it) => cover(it, (k) => dirty.has(k));
    ctx.save();
    ctx.clip(clip);
    ctx.clearRect(0, 0, bw, bh);
    ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
    for (const list of traces) paintShapes(ctx, merge(list.filter(touches)));
    ctx.restore();
  }
}

export { FONT, merge, paintShapes, Painter, same };
