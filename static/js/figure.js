// Drawing a figure ({data, layout}) in a box: with this app's SVG plotter (plot.js) when it
// can, else with Plotly, loaded the first time a figure needs it and given only what changed;
// and the boxes' sizes, kept by a ResizeObserver.
import { clear, draw, plotly, supports } from "./plot.js";

// The mode bar offers a PNG download and nothing that sends data to another host.
const PLOT_CONFIG = { displaylogo: false, responsive: true, showSendToCloud: false,
                      showEditInChartStudio: false, showLink: false,
                      modeBarButtonsToRemove: ["select2d", "lasso2d", "sendDataToCloud",
                                               "editInChartStudio"],
                      toImageButtonOptions: { format: "png", scale: 2 } };

// --- drawing: only what changed ---------------------------------------------------------
// A figure's attributes flattened to "marker.size" -> value (arrays are leaves).
function flatten(obj, prefix, out) {
  for (const [k, v] of Object.entries(obj)) {
    const key = prefix ? prefix + "." + k : k;
    if (v && typeof v === "object" && !Array.isArray(v)) flatten(v, key, out);
    else out[key] = v;
  }
  return out;
}
// Draw fig in el: when the layout and the traces' attribute names are those drawn last,
// one Plotly.restyle of the attributes whose values changed (a new frame of a 10x10 grid
// changes the heatmap's z, the arrows, the numbers); otherwise Plotly.react.
function plotFig(el, fig, config) {
  const layout = JSON.stringify(fig.layout);
  const traces = fig.data.map((t) => {
    const flat = flatten(t, "", {});
    const values = {};
    for (const k of Object.keys(flat)) values[k] = JSON.stringify(flat[k]);
    return { flat, values, names: Object.keys(flat).sort().join(",") };
  });
  const last = el._rlcDrawn;
  el._rlcDrawn = { layout, traces };
  if (!last || last.layout !== layout || last.traces.length !== traces.length ||
      traces.some((t, i) => t.names !== last.traces[i].names) || !el.data) {
    return Plotly.react(el, fig.data, fig.layout, config || PLOT_CONFIG);
  }
  const update = {}, which = [];
  traces.forEach((t, i) => {
    const keys = Object.keys(t.values).filter((k) => t.values[k] !== last.traces[i].values[k]);
    if (!keys.length) return;
    const j = which.length; which.push(i);
    for (const k of keys) {
      if (!update[k]) update[k] = [];
      update[k][j] = t.flat[k];
    }
  });
  if (!which.length) return null;
  for (const k of Object.keys(update)) {  // undefined: unchanged in that trace
    for (let j = 0; j < which.length; j++) if (!(j in update[k])) update[k][j] = undefined;
  }
  return Plotly.restyle(el, update, which);
}

// A box whose CSS sets --plot-font-scale (the class's projector view, where text is 24 px or
// more) gets its figures' axis and title fonts scaled by it, and their data's text (a grid's
// values) at least 12 px times it; on a copy, since a caller may reuse its figure.
// The scale is read once per box and again when the box changes size: a computed style read
// after a frame changed the page is a style recalculation on every frame.
const fontScales = new WeakMap();
function fontScale(el) {
  let scale = fontScales.get(el);
  if (scale === undefined) {
    scale = Number(getComputedStyle(el).getPropertyValue("--plot-font-scale")) || 1;
    fontScales.set(el, scale);
  }
  return scale;
}
window.addEventListener("resize", () => { for (const el of scaledBoxes) fontScales.delete(el); });
const scaledBoxes = new Set();
function scaled(el, fig) {
  scaledBoxes.add(el);
  const scale = fontScale(el);
  if (scale === 1) return fig;
  const grow = (x, size) => {
    if (Array.isArray(x)) return x.map((v) => grow(v, size));
    if (!x || typeof x !== "object") return x;
    const out = {};
    for (const [k, v] of Object.entries(x)) {
      out[k] = /font$/i.test(k) && v && typeof v === "object" && !Array.isArray(v)
        ? { ...v, size: size(typeof v.size === "number" ? v.size : 12) } : grow(v, size);
    }
    return out;
  };
  const layout = grow({ font: { size: 12 }, ...fig.layout }, (s) => s * scale);
  return { ...fig, layout, data: grow(fig.data, (s) => Math.max(s, 12 * scale)) };
}

// Draw fig in el: with this app's SVG plotter when it can (plot.js), else with Plotly, loaded
// the first time a figure needs it. A figure asked for while Plotly loads waits for it; the
// last one asked for is drawn.
function show(el, fig, config) {
  fig = scaled(el, fig);
  if (supports(fig)) {
    if (el._rlcPlotly) { Plotly.purge(el); el._rlcPlotly = false; el._rlcDrawn = null; }
    el._rlcWant = null;
    draw(el, fig);
    return;
  }
  const first = !el._rlcWant;
  el._rlcWant = { fig, config };
  if (!first) return;
  plotly().then((Plotly) => {
    const want = el._rlcWant; el._rlcWant = null;
    if (!want) return;
    clear(el);
    el._rlcPlotly = true;
    plotFig(el, want.fig, want.config);
    if (!el._rlcClicks) {  // Plotly's clicks as the page's plot:click
      el._rlcClicks = true;
      el.on("plotly_click", (ev) => el.dispatchEvent(new CustomEvent("plot:click", { bubbles: true, detail: ev })));
    }
  }).catch(() => {});
}

// The box's own size, read at every draw: a layout made before the page settled (or
// before a phone turned) must not keep a stale width.
function sized(layout, el) {
  const box = sizeOf(el);
  return Object.assign(layout, { width: box.width || undefined, height: box.height || undefined });
}
// A plot box's size, kept by a ResizeObserver: reading clientWidth after a frame has
// changed the page would make the browser lay it out again, on every frame. A box that
// changes size sends "plot:resized" (the page redraws).
const sizes = new WeakMap();
const observer = window.ResizeObserver && new ResizeObserver((entries) => {
  for (const e of entries) {
    const box = { width: Math.round(e.contentRect.width), height: Math.round(e.contentRect.height) }, old = sizes.get(e.target);
    sizes.set(e.target, box);
    if (!old || old.width !== box.width || old.height !== box.height) fontScales.delete(e.target);
    if (!old || old.width !== box.width || old.height !== box.height) e.target.dispatchEvent(new CustomEvent("plot:resized", { bubbles: true }));
  }
});
function sizeOf(el) {
  let box = sizes.get(el);
  if (!box) {
    box = { width: el.clientWidth, height: el.clientHeight };
    sizes.set(el, box);
    if (observer) observer.observe(el);
  }
  return box;
}

export { show, sized, sizeOf };
