// The colours of a run's views: a colour-blind safe palette, the value scale fixed for the
// run, and the ink (black or white) that reads on a colour.
import { colourAt } from "./plot-basics.js";

const OKABE_ITO = ["#0072B2", "#D55E00", "#009E73", "#CC79A7", "#E69F00", "#56B4E9"];
// ColorBrewer (colour-blind safe): RdBu for values of both signs, Blues or Reds for one sign.
const DIVERGING = [[0, "#b2182b"], [0.25, "#ef8a62"], [0.5, "#f7f7f7"], [0.75, "#67a9cf"],
                   [1, "#2166ac"]];
const POSITIVE = [[0, "#f7fbff"], [0.5, "#6baed6"], [1, "#08306b"]];
const NEGATIVE = [[0, "#67000d"], [0.5, "#fb6a4a"], [1, "#fff5f0"]];

function luminance(rgb) {
  const [r, g, b] = rgb.map((x) => { x /= 255; return x <= 0.03928 ? x / 12.92 : ((x + 0.055) / 1.055) ** 2.4; });
  return 0.2126 * r + 0.7152 * g + 0.0722 * b;
}
// Black or white, whichever contrasts more with the cell (WCAG: both meet 4.5:1 where the
// other does not).
function inkOn(rgb) {
  const l = luminance(rgb);
  return (l + 0.05) / 0.05 >= 1.05 / (l + 0.05) ? "#000" : "#fff";
}
// A colour scale fixed for the run: one-sided for one-signed values, diverging around 0.
function valueScale(lo, hi) {
  if (!(lo <= hi)) { lo = 0; hi = 1; }
  if (lo >= 0) return { scale: POSITIVE, cmin: 0, cmax: hi > 0 ? hi : 1 };
  if (hi <= 0) return { scale: NEGATIVE, cmin: lo < 0 ? lo : -1, cmax: 0 };
  const m = Math.max(-lo, hi);
  return { scale: DIVERGING, cmin: -m, cmax: m };
}
// One number format for every cell of a grid, from the run's scale (not each cell's size, so
// -10.00 is never beside -11.0): 2 decimals below 10, 1 below 100, none above; U+2212 minus.
function cellFormat(scale) {
  const m = Math.max(Math.abs(scale.cmin), Math.abs(scale.cmax)), d = m >= 100 ? 0 : m >= 10 ? 1 : 2;
  return (v) => (v === null || v === undefined ? "" : (Math.abs(v) < 0.5 * 10 ** -d ? 0 : v).toFixed(d).replace("-", "\u2212"));
}
function colourOf(scale, v) { return colourAt(scale.scale, (v - scale.cmin) / (scale.cmax - scale.cmin || 1)); }

export { OKABE_ITO, DIVERGING, cellFormat, inkOn, valueScale, colourOf };
