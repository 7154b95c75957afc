// What the SVG plotter (plot.js) shares: numbers as a person writes them, ticks, text
// measured and wrapped, colours along a scale.
// --- numbers -----------------------------------------------------------------------------
function fmt(v, digits) {  // 10,000 and 0.0001, never 10k or 1e-4
  if (v === null || v === undefined || Number.isNaN(v)) return "";
  if (v === 0) return "0";
  const a = Math.abs(v);
  if (a < 1e-6 || a >= 1e15) return minus(Number(v).toLocaleString("en", { maximumSignificantDigits: digits || 6 }));
  const text = String(Number(Number(v).toPrecision(digits || 6)));  // 0.1 + 0.2 -> "0.3"
  const [whole, part] = (text.includes("e") ? Number(text).toFixed(12).replace(/\.?0+$/, "") : text).split(".");
  return minus(whole.replace(/\B(?=(\d{3})+(?!\d))/g, ",") + (part ? "." + part : ""));
}
function niceStep(span, n) {
  const raw = span / Math.max(1, n), mag = 10 ** Math.floor(Math.log10(raw)), r = raw / mag;
  return mag * (r <= 1 ? 1 : r <= 2 ? 2 : r <= 2.5 ? 2.5 : r <= 5 ? 5 : 10);
}
function linearTicks(lo, hi, n, integer) {  // integer: whole numbers only (episodes, sweeps)
  const a = Math.min(lo, hi), b = Math.max(lo, hi);
  if (!(b > a)) return [a];
  const step = integer ? Math.max(1, niceStep(b - a, n)) : niceStep(b - a, n), out = [];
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
// A log axis's tick: 0.01 to 1,000 as numbers, beyond as a power of ten (10⁻⁹, 2×10⁵)
const SUP = { "-": "\u207b", 0: "\u2070", 1: "\u00b9", 2: "\u00b2", 3: "\u00b3", 4: "\u2074", 5: "\u2075", 6: "\u2076", 7: "\u2077", 8: "\u2078", 9: "\u2079" };
function powerLabel(v) {
  const k = Math.floor(Math.log10(v) + 1e-9), m = Math.round(v / 10 ** k);
  if (k >= -2 && k <= 3) return fmt(v);
  const power = "10" + String(k).split("").map((c) => SUP[c]).join("");
  return m === 1 ? power : `${m}\u00d7${power}`;
}
// a minus sign, not a hyphen, as everywhere on the pages (U+2212)
const minus = (text) => String(text).replace(/^-/, "\u2212");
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

export { fmt, minus, powerLabel, linearTicks, logTicks, esc, at, f1, lines, textWidth, wrap, svgText, colourAt, painter };
