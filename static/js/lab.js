// RL Classroom live view: reads a run's Server-Sent Events, keeps every frame in the browser
// (so stepping back needs no request) and draws what the run's `meta` event says: its view
// (a grid with policy arrows, arms with their estimates, ...) and its declared curves, with Plotly.
// It knows no environment and no algorithm: frames carry what changed (V, pi, Q rows, metrics,
// the update's terms, the arms) and are applied the same way for every run.
// One module for /lab and /compare; it talks to the page only through data-* attributes and
// DOM events, and htmx loads the explain partial. No inline scripts anywhere (CSP 'self').
"use strict";
(function () {
  const OKABE_ITO = ["#0072B2", "#D55E00", "#009E73", "#CC79A7", "#E69F00", "#56B4E9"];
  const DIRS = { up: [0, -1], right: [1, 0], down: [0, 1], left: [-1, 0] };
  const TRIANGLES = { up: "triangle-up", right: "triangle-right", down: "triangle-down",
                      left: "triangle-left" };
  // Cell kinds are told apart by shape and letter, not only by colour: walls fill the cell,
  // the others carry a symbol and a letter in the cell's top-left corner.
  const MARKS = {
    wall: { symbol: "square", color: "#3a3a3a", text: "" },
    hole: { symbol: "circle-open", color: "#111", text: "H" },
    goal: { symbol: "star", color: "#111", text: "G" },
    terminal: { symbol: "square-open", color: "#111", text: "T" },
    cliff: { symbol: "triangle-down", color: "#111", text: "C" },
    start: { symbol: "diamond-open", color: "#111", text: "S" },
    penalty: { symbol: "x-thin-open", color: "#111", text: "−" },
    teleport: { symbol: "circle-dot", color: "#111", text: "" },
    teleport_target: { symbol: "circle-open-dot", color: "#111", text: "" },
  };
  // ColorBrewer (colour-blind safe): RdBu for values of both signs, Blues or Reds for one sign.
  const DIVERGING = [[0, "#b2182b"], [0.25, "#ef8a62"], [0.5, "#f7f7f7"], [0.75, "#67a9cf"],
                     [1, "#2166ac"]];
  const POSITIVE = [[0, "#f7fbff"], [0.5, "#6baed6"], [1, "#08306b"]];
  const NEGATIVE = [[0, "#67000d"], [0.5, "#fb6a4a"], [1, "#fff5f0"]];
  const CHECKPOINT = 64;
  // The mode bar offers a PNG download and nothing that sends data to another host.
  const PLOT_CONFIG = { displaylogo: false, responsive: true, showSendToCloud: false,
                        showEditInChartStudio: false, showLink: false,
                        modeBarButtonsToRemove: ["select2d", "lasso2d", "sendDataToCloud",
                                                 "editInChartStudio"],
                        toImageButtonOptions: { format: "png", scale: 2 } };
  window.RLC_PLOT_CONFIG = PLOT_CONFIG;  // for a page's own checks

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

  // Draw fig in el: with this app's SVG plotter when it can (RLCPlot), else with Plotly, loaded
  // the first time a figure needs it. A figure asked for while Plotly loads waits for it; the
  // last one asked for is drawn.
  function show(el, fig, config) {
    if (window.RLCPlot.supports(fig)) {
      if (el._rlcPlotly) { Plotly.purge(el); el._rlcPlotly = false; el._rlcDrawn = null; }
      el._rlcWant = null;
      window.RLCPlot.draw(el, fig);
      return;
    }
    const first = !el._rlcWant;
    el._rlcWant = { fig, config };
    if (!first) return;
    window.RLCPlot.plotly().then(() => {
      const want = el._rlcWant; el._rlcWant = null;
      if (!want) return;
      window.RLCPlot.clear(el);
      el._rlcPlotly = true;
      plotFig(el, want.fig, want.config);
      if (!el._rlcClicks) {  // Plotly's clicks as the page's plot:click
        el._rlcClicks = true;
        el.on("plotly_click", (ev) => el.dispatchEvent(new CustomEvent("plot:click", { bubbles: true, detail: ev })));
      }
    }).catch(() => {});
  }

  // --- frames -> state -------------------------------------------------------------------
  function patch(rows, changes) {  // a copy of rows with [[index, value], ...] applied
    const out = rows ? rows.slice() : [];
    for (const [i, x] of changes) out[i] = x;
    return out;
  }

  function apply(prev, f) {
    const s = Object.assign({}, prev);
    s.id = f.id; s.kind = f.kind; s.note = f.note; s.iteration = f.iteration;
    s.step = f.step; s.tr = f.tr || null; s.updated = f.updated || [];
    for (const name of ["V", "pi", "Q"]) {
      if (f[name]) s[name] = f[name];
      if (f["d" + name]) s[name] = patch(s[name], f["d" + name]);
    }
    if (f.m) s.m = f.m;
    if (f.arms) s.arms = f.arms;
    if (f.status) s.status = f.status;
    if (f.results) s.results = f.results;
    return s;
  }

  // Every frame of the run. A frame arrives as text and is parsed when it is first needed or
  // in slices of a few milliseconds between the page's other work (digest): a stream's
  // hundreds of frames, often delivered in one go, never hold the page for long.
  class Timeline {
    constructor(curves) {
      this.raw = []; this.frames = []; this.checkpoints = [{ id: 0 }]; this.points = [];
      this.curves = curves || [];
      this.lo = Infinity; this.hi = -Infinity;  // the range of every V seen in the run
    }
    get count() { return this.raw.length; }  // frames received
    add(text) { this.raw.push(text); }
    newest() {  // the last frame received
      const n = this.raw.length;
      if (!n) return null;
      if (n <= this.frames.length) return this.frames[n - 1];
      if (!this._newest || this._newest.n !== n) this._newest = { n, f: JSON.parse(this.raw[n - 1]) };
      return this._newest.f;
    }
    // Parse the frames up to n (at most budget ms of it, when given); true when all are parsed.
    digest(n, budget) {
      const stop = Math.min(n, this.raw.length), t0 = performance.now();
      while (this.frames.length < stop) {
        const i = this.frames.length;
        this.push(JSON.parse(this.raw[i]));
        this.raw[i] = null;  // parsed: the text is no longer needed
        if (budget && performance.now() - t0 > budget) break;
      }
      return this.frames.length >= this.raw.length;
    }
    push(f) {
      this.frames.push(f);
      const n = this.frames.length;
      const widen = (v) => { if (v !== null && v !== undefined) { if (v < this.lo) this.lo = v; if (v > this.hi) this.hi = v; } };
      if (f.V) f.V.forEach(widen);
      if (f.dV) f.dV.forEach(([, v]) => widen(v));
      const p = curvePoint(this.curves, f);
      if (p) this.points.push(p);
      if (n % CHECKPOINT === 0) this.checkpoints.push(this.stateAt(n));
    }
    stateAt(n) {  // the state after frame n (1-based); frames before n are replayed
      if (n <= 0) return this.checkpoints[0];
      if (n > this.frames.length) this.digest(n);
      const last = this.last;  // playing forward: one frame on from the last state asked for
      if (last && last.n === n) return last.s;
      const k = Math.min(Math.floor(n / CHECKPOINT), this.checkpoints.length - 1);
      let i = k * CHECKPOINT, s = this.checkpoints[k];
      if (last && last.n <= n && last.n > i) { i = last.n; s = last.s; }
      for (; i < n; i++) s = apply(s, this.frames[i]);
      this.last = { n, s };
      return s;
    }
  }

  // --- colour and contrast ---------------------------------------------------------------
  function colourAt(scale, t) { return window.RLCPlot.colourAt(scale, t); } // plot.js's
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
  function colourOf(scale, v) { return colourAt(scale.scale, (v - scale.cmin) / (scale.cmax - scale.cmin || 1)); }

  // --- curves ----------------------------------------------------------------------------
  function curvePoint(curves, f) {  // the frame's contribution to the curves, or null
    if (!f.m) return null;
    const p = { frame: f.id, iteration: f.iteration, step: f.step };
    let any = false;
    for (const c of curves) {
      if (f.m[c.name] !== undefined) { p[c.name] = f.m[c.name]; p[c.name + "_se"] = f.m[c.name + "_se"]; any = true; }
    }
    return any ? p : null;
  }
  function xOf(curve, p) { return curve.x === "step" ? p.step : p.iteration; }

  function movingAverage(y, w) {
    const out = []; let sum = 0, n = 0;
    for (let i = 0; i < y.length; i++) {
      const v = y[i] === null || y[i] === undefined ? 0 : y[i];
      sum += v; n++;
      if (i >= w) { const old = y[i - w]; sum -= old === null || old === undefined ? 0 : old; n--; }
      out.push(sum / n);
    }
    return out;
  }

  function bandTraces(x, y, se, color, name, yaxis, opts) {
    const k = opts.percent ? 100 : 1;
    const traces = [];
    if (se && se.some((v) => v)) {
      const hi = y.map((v, i) => (v + (se[i] || 0)) * k), lo = y.map((v, i) => (v - (se[i] || 0)) * k);
      traces.push({ x: x.concat(x.slice().reverse()), y: hi.concat(lo.reverse()), fill: "toself",
                    fillcolor: color + "33", line: { width: 0 }, hoverinfo: "skip", showlegend: false,
                    yaxis, type: "scatter", mode: "lines" });
    }
    traces.push({ x, y: y.map((v) => (v === null || v === undefined ? null : v * k)), name,
                  line: { color, width: opts.faint ? 1 : 2 }, opacity: opts.faint ? 0.45 : 1, yaxis,
                  type: "scatter", mode: x.length <= 40 ? "lines+markers" : "lines",
                  marker: { size: 6, color }, showlegend: opts.legend !== false });
    return traces;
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
  // 12,345 (toLocaleString is slow enough to matter 20 times a second)
  function thousands(n) { return String(n).replace(/\B(?=(\d{3})+(?!\d))/g, ","); }

  function runsText(n) { return n === 1 ? "1 run" : `${thousands(n)} runs`; }

  // runs: [{name, points, color, meta}]; the curves are the first run's declared ones.
  function curveFigure(runs) {
    const meta = runs[0].meta, curves = meta.algorithm.curves;
    const have = curves.filter((c) => runs.some((r) => r.points.some((p) => p[c.name] !== undefined && p[c.name] !== null)));
    const panels = [...new Set(have.map((c) => c.panel))];
    const layout = { margin: { l: 62, r: 12, t: 30, b: 44 }, font: { size: 14 }, hovermode: "x unified",
                     paper_bgcolor: "rgba(0,0,0,0)", legend: { orientation: "h", yref: "container", y: 0, yanchor: "bottom" } };
    layout.margin.b = 44 + 24 * Math.min(3, runs.length > 1 ? runs.length : 2);
    const many = runs.length > 1, nRuns = meta.spec.runs || 1;
    let traces = [];
    // panels stacked from the top, the first twice as tall as the others (it carries the
    // longer title), 0.1 of the height between two
    const gap = 0.1, unit = (1 - gap * (panels.length - 1)) / (panels.length + 1), shares = [];
    for (let i = 0, top = 1; i < panels.length; i++) {
      const h = unit * (i ? 1 : 2);
      shares.push([Math.max(0, top - h), top]); top -= h + gap;
    }
    panels.forEach((panel, i) => {
      const axis = i === 0 ? "y" : "y" + (i + 1), key = i === 0 ? "yaxis" : "yaxis" + (i + 1);
      const first = have.find((c) => c.panel === panel);
      let title = first.label;
      const n = Math.max(0, ...runs.map((r) => r.points.length));
      const w = first.smooth && n > 100 && many ? Math.round(n / 50) : 1;  // compare: smooth, and say so
      if (i === 0 && nRuns > 1) title += `, mean of ${runsText(nRuns)}`;
      if (w > 1) title += `<br>(moving average of ${w} ${first.x}s)`;
      layout[key] = { title: { text: title, font: { size: 13 } }, domain: shares[i],
                      type: first.log ? "log" : "linear", exponentformat: "power", automargin: true,
                      hoverformat: ",.4~r" };
      if (!first.log) layout[key].tickformat = ",~r";  // 10,000 and 0.0001, never 10k or 100µ
      if (first.percent) layout[key].range = [0, 100];
      have.filter((x) => x.panel === panel).forEach((c) => {
        const k = have.indexOf(c);
        for (const r0 of runs) {  // one run: each curve its own colour (the legend tells them apart)
          const r = many || !k ? r0 : Object.assign({}, r0, { color: OKABE_ITO[k % OKABE_ITO.length] });
          const pts = r.points.filter((p) => p[c.name] !== undefined && p[c.name] !== null && !(c.log && p[c.name] <= 0));
          const x = pts.map((p) => xOf(c, p));
          let y = pts.map((p) => p[c.name]), se = pts.map((p) => p[c.name + "_se"]);
          if (w > 1) { y = movingAverage(y, w); se = movingAverage(se.map((v) => v || 0), w); }
          const faint = !many && c.smooth && y.length > 300;
          const name = many ? r.name : c.label;
          const lines = r.runCurves && r.runCurves[c.name];
          if (lines && !many) {  // one thin line per run (the first runs), not averaged
            const upto = x.length ? x[x.length - 1] : 0;
            lines.forEach((line, k) => traces.push({
              x: line.slice(0, upto).map((_, e) => e + 1), y: line.slice(0, upto), yaxis: axis, type: "scatter",
              mode: "lines", name: `runs 1-${lines.length}, one line each`, showlegend: k === 0, legendgroup: "runs",
              line: { width: 1, color: OKABE_ITO[(k + 1) % OKABE_ITO.length] }, opacity: 0.7 }));
          }
          traces = traces.concat(bandTraces(x, y, se, r.color, name, axis,
                                            { percent: c.percent, faint, legend: i === 0 || !many }));
          if (!many && c.smooth && y.length > 10) {
            const mw = Math.max(5, Math.round(y.length / 20));
            traces.push({ x, y: movingAverage(y, mw), name: `moving average of ${mw}`, yaxis: axis,
                          line: { color: "#000", width: 2, dash: "dot" }, type: "scatter", mode: "lines" });
          }
        }
        if (c.reference !== null && c.reference !== undefined) {
          const xs = runs.flatMap((r) => r.points.map((p) => xOf(c, p)));
          if (xs.length) traces.push({ x: [Math.min(...xs), Math.max(...xs)], y: [c.reference * (c.percent ? 100 : 1), c.reference * (c.percent ? 100 : 1)],
                                       yaxis: axis, name: "optimal", mode: "lines", type: "scatter",
                                       line: { color: "#555", dash: "dash", width: 1.5 } });
        }
      });
      if (first.smooth) {  // zoom on what follows the first tenth (the book's figures do); autoscale shows all
        const late = runs.flatMap((r) => r.points.slice(Math.floor(r.points.length / 10)).map((p) => p[first.name]))
          .filter((v) => v !== null && v !== undefined);
        if (late.length > 10) {
          const lo = Math.min(...late), hi = Math.max(...late), pad = 0.08 * (hi - lo || 1);
          layout[key].range = [lo - pad, hi + pad];
        }
      }
    });
    const xKind = (have[0] || curves[0] || { x: "step" }).x;
    const bottom = panels.length > 1 ? "y" + panels.length : "y";
    const logX = have.some((c) => c.log_x);
    layout.xaxis = { title: { text: xKind, font: { size: 13 } }, anchor: bottom, exponentformat: "power",
                     type: logX ? "log" : "linear", automargin: true, hoverformat: ",~r" };
    if (!logX) layout.xaxis.tickformat = ",~r";
    return { data: traces, layout };
  }

  // --- views: what the run's meta says to draw --------------------------------------------
  function gridFigure(env, st, opts, timeline) {
    const [rows, cols] = env.shape;
    const kinds = env.cell_kinds || [];
    const letters = env.cell_letters || [];
    const absorbing = new Set(env.absorbing || []);
    const labels = env.actions;
    const big = rows * cols > 400;
    const scale = valueScale(timeline.lo, timeline.hi);
    // black or white, whichever reads on cell s (none: the ink of a cell without a value)
    const inkAt = (s, none) => (st.V && st.V[s] !== null && st.V[s] !== undefined ? inkOn(colourOf(scale, st.V[s])) : none);
    const z = [];
    for (let r = 0; r < rows; r++) {
      const row = [];
      for (let c = 0; c < cols; c++) {
        const s = r * cols + c;
        row.push(kinds[s] === "wall" || !st.V ? null : st.V[s]);
      }
      z.push(row);
    }
    const small = opts.small;
    const box = opts.box || { width: small ? 260 : 600, height: small ? 260 : 520 };
    const cell = Math.min((box.width - (small ? 10 : 70)) / cols, (box.height - 12) / rows);  // px
    const fontSize = Math.max(12, Math.min(26, Math.round(cell / 3.4)));
    const data = [{ type: "heatmap", z, coloraxis: "coloraxis", xgap: 1, ygap: 1,
                    hovertemplate: "row %{y}, col %{x}<br>V = %{z:.4f}<extra></extra>" }];
    const showQ = opts.q && st.Q && !big;
    const numbers = opts.values && !showQ && !big && cell >= 36 && st.V;
    if (numbers) {  // in the lower part of the cell, black or white by the cell's colour
      const tx = [], ty = [], tt = [], tc = [];
      for (let s = 0; s < rows * cols; s++) {
        if (kinds[s] === "wall" || kinds[s] === "cliff") continue;
        const v = st.V[s];
        if (v === null || v === undefined) continue;
        tx.push(s % cols); ty.push(Math.floor(s / cols) + 0.27);
        tt.push(Math.abs(v) >= 100 ? v.toFixed(0) : v.toFixed(Math.abs(v) >= 10 ? 1 : 2));
        tc.push(inkOn(colourOf(scale, v)));
      }
      data.push({ type: "scatter", mode: "text", x: tx, y: ty, text: tt, hoverinfo: "skip",
                  textfont: { size: fontSize, color: tc } });
    }
    // arrows from just above the centre: length proportional to pi(a|s), ties all visible,
    // width and head scaled with the cell so they read from the back of a room
    // (one trace per ink: black arrows on light cells, white on dark ones)
    if (st.pi && cell >= 8) {
      const inks = { "#000": { x: [], y: [], size: [] }, "#fff": { x: [], y: [], size: [] } };
      const lift = numbers ? 0.2 : 0, reach = numbers ? 0.26 : 0.42;  // clear of the number below
      for (let s = 0; s < rows * cols; s++) {
        if (absorbing.has(s) || kinds[s] === "wall" || kinds[s] === "cliff" || !st.pi[s]) continue;
        // a cell with a letter in its top left corner (S, A...): the arrows start lower right of it
        const marked = MARKS[kinds[s]] && kinds[s] !== "wall", shift = marked ? 0.12 : 0;
        const r = Math.floor(s / cols) - lift + shift, c = s % cols + shift;
        const t = inks[inkAt(s, "#000")];
        st.pi[s].forEach((p, a) => {
          const d = DIRS[labels[a]];
          if (!d || !(p > 1e-6)) return;
          const head = Math.max(7, Math.min(24, cell / 4.5)) * Math.sqrt(p);  // px
          // a tie still shows an arrow one can see; the head's tip stays inside the cell
          const start = d[0] * shift + d[1] * (shift - lift), room = 0.46 - start - 0.35 * head / cell;
          const len = Math.max(0.05, Math.min(room, reach * Math.max(p, 0.35) * (marked ? 0.75 : 1)));
          t.x.push(c, c + d[0] * len, null); t.y.push(r, r + d[1] * len, null);
          t.size.push(0, head, 0);
        });
      }
      for (const [ink, t] of Object.entries(inks)) {
        if (!t.x.length) continue;
        data.push({ type: "scatter", mode: "lines+markers", x: t.x, y: t.y, hoverinfo: "skip",
                    line: { color: ink, width: Math.max(1.5, Math.min(5, cell / 22)) },
                    marker: { symbol: "arrow", angleref: "previous", size: t.size, color: ink } });
      }
    }
    // Q triangles: one per action, coloured by its own value; the best marked with an outline
    if (showQ) {
      const qx = [], qy = [], qc = [], qs = [], ql = [], lw = [], qt = [], tx = [], ty = [], tcol = [];
      for (let s = 0; s < rows * cols; s++) {
        if (kinds[s] === "wall" || absorbing.has(s) || !st.Q[s]) continue;
        const r = Math.floor(s / cols), c = s % cols;
        const row = st.Q[s], best = Math.max(...row.filter((x) => x !== null));
        row.forEach((q, a) => {
          const d = DIRS[labels[a]]; if (!d || q === null) return;
          // inside the cell, outline and all (a canvas then repaints a changed cell alone)
          qx.push(c + d[0] * 0.25); qy.push(r + d[1] * 0.25); qc.push(q); qs.push(TRIANGLES[labels[a]]);
          ql.push(q === best ? "#000" : "#777"); lw.push(q === best ? 2.5 : 0.5);
          if (cell >= 90) { tx.push(c + d[0] * 0.25); ty.push(r + d[1] * 0.25); qt.push(q.toFixed(1)); tcol.push(inkOn(colourOf(scale, q))); }
        });
      }
      data.push({ type: "scatter", mode: "markers", x: qx, y: qy,
                  marker: { symbol: qs, size: Math.max(8, cell * 0.32), color: qc, coloraxis: "coloraxis",
                            line: { color: ql, width: lw } },
                  hovertemplate: "Q = %{marker.color:.4f}<extra></extra>" });
      if (qt.length) data.push({ type: "scatter", mode: "text", x: tx, y: ty, text: qt, hoverinfo: "skip",
                                 textfont: { size: 12, color: tcol } });
    }
    // cell kinds
    const kx = [], ky = [], kt = [], ksym = [], kcol = [], ksize = [], kink = [];
    for (let s = 0; s < rows * cols; s++) {
      const mark = MARKS[kinds[s]];
      if (!mark) continue;
      const r = Math.floor(s / cols), c = s % cols;
      if (kinds[s] === "wall") {
        kx.push(c); ky.push(r); kt.push(""); kink.push("#111"); ksym.push("square"); kcol.push(mark.color); ksize.push(cell * 0.9);
      } else {
        let text = mark.text;
        if (kinds[s] === "teleport") text = letters[s];
        if (kinds[s] === "teleport_target") text = letters[s].toUpperCase() + "\u2032";
        // black or white by the cell's colour, like the cell's number (the cliff's start is dark)
        const ink = inkAt(s, "#111");
        kx.push(c - 0.34); ky.push(r - 0.34); kt.push(cell < 22 ? "" : text); kink.push(ink);
        ksym.push(mark.symbol); kcol.push(ink === "#fff" ? "#fff" : mark.color); ksize.push(Math.min(16, Math.max(Math.min(6, cell * 0.5), cell * 0.16)));
      }
    }
    data.push({ type: "scatter", mode: "markers+text", x: kx, y: ky, text: kt, hoverinfo: "skip",
                textposition: "middle right", textfont: { size: Math.max(12, fontSize * 0.6), color: kink },
                marker: { symbol: ksym, color: kcol, size: ksize, line: { width: 1.5, color: kcol } } });
    // the agent and its last transition
    if (st.tr && st.tr.s !== undefined && st.tr.s_next !== undefined) {
      const p = (s) => [s % cols, Math.floor(s / cols)];
      const up = numbers ? 0.12 : 0;  // above the cell's number
      const [x0, y0] = p(st.tr.s).map((v, i) => v - (i ? up : 0)), [x1, y1] = p(st.tr.s_next).map((v, i) => v - (i ? up : 0));
      data.push({ type: "scatter", mode: "lines+markers", x: [x0, x1], y: [y0, y1], hoverinfo: "skip",
                  line: { color: "#E69F00", width: 4 },
                  marker: { symbol: ["circle-open", "circle"], size: [Math.min(44, cell * 0.4), Math.min(40, cell * 0.36)],
                            color: "#E69F00", line: { width: 3, color: "#000" } } });
    } else if (st.updated && st.updated.length && st.updated.length < 20) {
      data.push({ type: "scatter", mode: "markers", hoverinfo: "skip",
                  x: st.updated.map((s) => s % cols), y: st.updated.map((s) => Math.floor(s / cols)),
                  marker: { symbol: "square-open", size: cell * 0.95, color: "#E69F00", line: { width: 4 } } });
    }
    const columnLabels = env.column_labels;
    const stateLabels = rows === 1 && env.states && env.states.every((x) => typeof x === "string") ? env.states : null;
    const ticks = columnLabels || stateLabels, columnTitle = columnLabels && (env.view_options || {}).column_title;
    const layout = { width: box.width || undefined, height: box.height || undefined,
                     margin: { l: 6, r: 6, t: small ? 30 : 34, b: ticks ? (columnTitle ? 54 : 34) : 6 }, showlegend: false, dragmode: false,
                     paper_bgcolor: "rgba(0,0,0,0)", plot_bgcolor: "rgba(0,0,0,0)",
                     coloraxis: { colorscale: scale.scale, cmin: scale.cmin, cmax: scale.cmax,
                                  colorbar: { thickness: 12, len: 0.9, tickfont: { size: 12 }, tickformat: ",.3~r" }, showscale: !small },
                     xaxis: ticks
                       ? { range: [-0.5, cols - 0.5], constrain: "domain", showgrid: false, zeroline: false,
                           tickvals: ticks.map((_, i) => i), ticktext: ticks,
                           ticks: "", side: "bottom", tickfont: { size: Math.max(12, fontSize * 0.8) },
                           title: columnTitle ? { text: columnTitle, font: { size: 13 } } : undefined }
                       : { visible: false, range: [-0.5, cols - 0.5], constrain: "domain" },
                     yaxis: { visible: false, range: [rows - 0.5, -0.5], scaleanchor: "x", constrain: "domain" } };
    return { data, layout };
  }

  function armsFigure(env, st, opts) {
    const box = opts.box;
    const a = st.arms || null;
    const k = env.k || (a && a.q_star ? a.q_star.length : 0);
    const arms = Array.from({ length: k }, (_, i) => i + 1);
    const data = [];
    let ticktext = arms.map(String);
    // a narrow plot names the second tick line once, in the axis title, so labels stay level
    const narrow = box.width < 480, size = 12;
    let tight = false;  // arms narrower than "0.00": pi in percent
    if (a && a.reward_sd && Array.isArray(a.q_star) && !Array.isArray(a.q_star[0])) {
      // Figure 2.1: each arm's reward distribution N(q*(a), sd^2) as a box: quartiles at
      // +-0.674 sd, whiskers at +-1.96 sd (95% of rewards), drawn behind the estimates
      const sd = a.reward_sd, q = a.q_star;
      data.push({ type: "box", x: arms, q1: q.map((m) => m - 0.674 * sd), median: q,
                  q3: q.map((m) => m + 0.674 * sd), lowerfence: q.map((m) => m - 1.96 * sd),
                  upperfence: q.map((m) => m + 1.96 * sd), name: "reward distribution (95%)",
                  fillcolor: "rgba(150,150,150,0.18)", line: { color: "#888", width: 1 },
                  hoverinfo: "skip" });
    }
    if (a && a.H) {  // preferences, with the soft-max probabilities
      data.push({ type: "bar", x: arms, y: a.H, name: "preference H (run 0)", marker: { color: "#56B4E9" } });
      // under arms narrower than "0.00" (a compare's panel), pi in percent: "5", "100"
      tight = (box.width - 70) / k < 34;
      ticktext = arms.map((i) => `${i}<br><span style="font-size:${size}px">${narrow ? "" : "\u03c0 "}${tight ? Math.round(100 * a.pi[i - 1]) : a.pi[i - 1].toFixed(2)}</span>`);
    } else if (a && a.Q) {
      const bar = { type: "bar", x: arms, y: a.Q, name: "estimate Q (run 0)", marker: { color: "#56B4E9" } };
      if (a.bonus) {  // an exploration bonus on top of each estimate
        bar.error_y = { type: "data", symmetric: false, array: a.bonus.map((b) => (b === null ? 0 : b)),
                        arrayminus: a.bonus.map(() => 0), color: "#0072B2", thickness: 2 };
        bar.name = "estimate Q + bonus (run 0)";
      }
      data.push(bar);
      ticktext = arms.map((i) => `${i}<br><span style="font-size:${size}px">${narrow ? "" : "N "}${a.N[i - 1]}</span>`);
    }
    if (a) {
      data.push({ type: "scatter", mode: "markers", x: arms, y: a.q_star, name: "true q* (run 0)",
                  marker: { symbol: "line-ew-open", size: Math.min(28, (box.width - 70) / k * 0.6),
                            line: { width: 4, color: "#D55E00" } } });
      data.push({ type: "scatter", mode: "markers", x: [a.action + 1], y: [a.reward], name: "last action and reward",
                  marker: { symbol: "star", size: 16, color: "#000" } });
    }
    const legendRows = box.width >= 720 ? 1 : box.width >= 480 ? 2 : 3;
    return { data, layout: { width: box.width || undefined, height: box.height || undefined,
                             margin: { l: 52, r: 10, t: 34, b: 46 + 22 * legendRows + (narrow ? 18 : 0) }, font: { size: 14 },
                             legend: { orientation: "h", yref: "container", y: 0, yanchor: "bottom", x: 0 },
                             barmode: "overlay",
                             xaxis: { range: [0.5, k + 0.5], tickvals: arms, ticktext, fixedrange: true, tickangle: 0,
                                      title: (narrow || tight) && a ? { text: a.H ? (tight ? "arm (\u03c0 below, in %)" : "arm (\u03c0 below)") : "arm (N: times pulled)",
                                                              font: { size: 12 } } : undefined },
                             yaxis: { title: { text: "value" }, tickformat: ",~r", hoverformat: ",.4~r" }, paper_bgcolor: "rgba(0,0,0,0)" } };
  }

  // What the grid's marks mean, from the cell kinds the run's environment has.
  const KIND_MEANS = {
    start: "start", goal: "goal", hole: "hole", terminal: "terminal: the episode ends",
    cliff: "cliff", penalty: "penalty cell", wall: "wall",
  };
  function gridLegend(env, st, scale) {
    const kinds = new Set(env.cell_kinds || []), letters = env.cell_letters || [];
    const stops = scale.scale.map(([t, c]) => `${c} ${Math.round(t * 100)}%`).join(", ");
    const items = [`<span class="swatch" aria-hidden="true" style="background: linear-gradient(90deg, ${stops})"></span>` +
                   "colour: the value V(s)" + (scale.scale === DIVERGING ? ", red below 0, blue above" : "")];
    items.push('<b aria-hidden="true">→</b> arrows: the policy, longer where an action is more likely');
    for (const [kind, means] of Object.entries(KIND_MEANS)) {
      if (!kinds.has(kind)) continue;
      const mark = kind === "wall" ? "■" : MARKS[kind].text;
      items.push(`<b>${mark}</b> ${means}`);
    }
    if (kinds.has("teleport")) {
      const from = [...new Set((env.cell_kinds || []).map((k, s) => (k === "teleport" ? letters[s] : null)).filter(Boolean))];
      items.push(`<b>${from.join(", ")}</b> every action from here jumps to <b>${from.map((x) => x.toUpperCase() + "′").join(", ")}</b>`);
    }
    if (st && st.tr && st.tr.s !== undefined) items.push('<span class="agent" aria-hidden="true"></span>the agent and its last move');
    else if (st && st.updated && st.updated.length) items.push('<span class="updated" aria-hidden="true"></span>the states just updated');
    return items.map((x) => `<li>${x}</li>`).join("");
  }

  // A view is a function (env, state, opts, timeline) -> {data, layout}, named by the
  // `view` of the run's env description. Each view kind beyond these two lives in its own
  // file (static/js/view-*.js), loaded before this one, that adds itself to RLC_VIEWS; it
  // may use the helpers this module shares as RLC.
  const VIEWS = Object.assign({ grid: gridFigure, arms: armsFigure }, window.RLC_VIEWS || {});
  window.RLC = { valueScale, colourOf, inkOn, PLOT_CONFIG, OKABE_ITO };

  // --- one run: stream, buffer, render --------------------------------------------------
  class RunView {
    constructor(el, opts) {
      this.el = el; this.opts = opts || {};
      this.query = el.dataset.query;
      // a view that shows only a run's last frame and its curves asks for fewer frames (one in
      // opts.every); the curves then come whole from the run's result, recorded by the server
      const thin = this.opts.every && !/(^|&)every=/.test(this.query);
      this.streamQuery = thin ? `${this.query}&every=${this.opts.every}` : this.query;
      this.timeline = new Timeline(); this.env = null; this.done = false;
      this.gridEl = el.querySelector("#grid-plot, [data-role=grid]");
      this.noteEl = el.querySelector("#frame-note, [data-role=note]");
      this.legendEl = el.querySelector("[data-role=legend]");
      this.connect();
    }
    // The run's Server-Sent Events, read with fetch: a network chunk of hundreds of frames is
    // one task that keeps each frame's text (parsed later, in slices), not one DOM event per
    // frame. A stream cut before its done event resumes after the last frame received
    // (Last-Event-ID, as an EventSource would); a busy server (503) is asked again.
    connect() {
      const headers = this.timeline.count ? { "Last-Event-ID": String(this.timeline.count) } : {};
      let ended = false;
      fetch("/api/runs/stream?" + this.streamQuery, { headers, cache: "no-store" }).then((res) => {
        if (!res.ok || !res.body) {
          ended = true;
          if (res.status === 503 || res.status >= 500) { this.retry(); return null; }
          return res.json().then((body) => {
            const d = body && body.detail;
            this.fail(Array.isArray(d) ? d.map((x) => x.msg).join("; ") : (d && d.message) || d || `the server answered ${res.status}`);
          }, () => this.fail(`the server answered ${res.status}`));
        }
        const reader = res.body.getReader(), decoder = new TextDecoder();
        let buf = "";
        const pump = () => reader.read().then(({ done, value }) => {
          if (value) buf += decoder.decode(value, { stream: true });
          if (buf.includes("\r")) buf = buf.replace(/\r\n?/g, "\n");
          const end = buf.lastIndexOf("\n\n");  // complete events end with a blank line
          if (end >= 0) { const text = buf.slice(0, end); buf = buf.slice(end + 2); this.events(text); }
          if (done) { ended = true; if (!this.done && !this.failure) this.retry(); return null; }
          return pump();
        });
        return pump();
      }).catch(() => { if (!ended && !this.done && !this.failure) this.retry(); });
    }
    events(text) {  // complete events: meta, frames, done or error
      let frames = false;
      for (const block of text.split("\n\n")) {
        let event = "message", data = "", id = null;
        for (const line of block.split("\n")) {
          if (line.startsWith("data:")) data += (data ? "\n" : "") + line.slice(line[5] === " " ? 6 : 5);
          else if (line.startsWith("event:")) event = line.slice(6).trim();
          else if (line.startsWith("id:")) id = line.slice(3).trim();
        }
        if (event === "frame") {
          // a resumed stream repeats nothing, but be safe (the event's id is the frame's)
          if (id && Number(id) <= this.timeline.count) continue;
          this.timeline.add(data); frames = true;
        } else if (event === "meta") this.onMeta(JSON.parse(data));
        else if (event === "done") this.onDone(JSON.parse(data));
        else if (event === "error") this.fail(JSON.parse(data).message);
      }
      if (frames) this.digestSoon();  // which says "changed" once for all the frames of a delivery
    }
    fail(message) { this.failure = message; this.changed(); }
    retry() {  // a few times, 5 s apart; frames already here are not asked for again
      this.retries = (this.retries || 0) + 1;
      if (this.retries <= 6) {
        this.busy = `The server is busy; trying again in 5 s (${this.retries}/6)…`;
        setTimeout(() => { this.busy = null; this.connect(); }, 5000);
      } else { this.busy = null; this.failure = "the stream could not be opened"; }
      this.changed();
    }
    onMeta(meta) {
      this.env = meta.env; this.meta = meta;
      this.timeline.curves = meta.algorithm.curves;
      this.el.querySelectorAll("[data-view-option]").forEach((x) => {
        const want = x.dataset.viewOption;
        const show = want === meta.env.view || (want === "states" && meta.env.states);
        // the toolbar keeps the room of what it does not show, so nothing below it moves
        if (x.classList.contains("reserve")) x.style.visibility = show ? "visible" : "hidden";
        else x.hidden = !show;
      });
      this.fitGrid();
      this.el.dispatchEvent(new CustomEvent("run:meta", { bubbles: true, detail: meta }));
    }
    onDone(summary) {
      this.done = true; this.summary = summary; this.changed();
      // With every > 1 the frames skip sweeps or episodes; the curves then come whole from
      // the result of the same run (same query, so the same numbers).
      // A curve with per-run lines (Curve.runs) gets them from the result too.
      const perRun = this.meta && this.meta.algorithm.curves.some((c) => c.runs);
      if (this.meta && (this.meta.spec.every > 1 || perRun)) this.fetchCurves(!(this.meta.spec.every > 1));
    }
    fitGrid() {  // wide worlds (cliff, windy) get the full width and a height that fits
      const wide = this.env && (this.env.view_options || {}).wide;
      const plotsEl = this.el.querySelector(".plots");
      if (wide && plotsEl) plotsEl.classList.add("wide-env");  // a view of panels side by side
      const shape = this.env && this.env.shape;
      if (!shape || !this.gridEl) return;
      if (this.gridEl.classList.contains("shaped")) return;  // the page came with its height (app.css)
      const [rows, cols] = shape;
      const plots = this.el.querySelector(".plots");
      if (plots && cols >= 1.6 * rows) plots.classList.add("wide-env");
      const w = this.gridEl.clientWidth - (this.opts.small ? 10 : 70);
      const h = Math.round(Math.min(this.opts.small ? 300 : 560, w * rows / cols + (this.opts.small ? 24 : 60)));
      const oneColumn = plots && getComputedStyle(plots).gridTemplateColumns.split(" ").length === 1;
      if (cols >= 1.6 * rows || rows > cols || oneColumn) {
        this.gridEl.style.minHeight = "0";  // the box's usual minimum would leave it half empty
        this.gridEl.style.height = Math.max(160, h) + "px";
      }
    }
    fetchCurves(runsOnly) {
      this.fetching = true;
      const settle = () => { this.fetching = false; };
      fetch("/api/runs/result?" + this.streamQuery).then((r) => (r.ok ? r.json() : null)).then((body) => {
        settle();
        if (!body) { this.changed(); return; }
        const curves = this.meta.algorithm.curves;
        this.runCurves = {};
        for (const c of curves) if (c.runs && body[c.name + "_runs"]) this.runCurves[c.name] = body[c.name + "_runs"];
        if (runsOnly) { this.changed(); return; }
        const n = Math.max(0, ...Object.values(body.curves).map((c) => c.length));
        const counts = {};  // a curve's points are its sweeps, episodes or steps, from 1
        this.fullPoints = Array.from({ length: n }, (_, i) => {
          const p = { iteration: i + 1, step: i + 1 };
          for (const c of curves) {
            if (body.curves[c.name]) { p[c.name] = body.curves[c.name][i]; p[c.name + "_se"] = (body.curves[c.name + "_se"] || [])[i]; counts[c.name] = 1; }
          }
          return p;
        });
        this.changed();
      }).catch(() => { settle(); this.changed(); });
    }
    changed() { this.el.dispatchEvent(new CustomEvent("run:changed", { bubbles: true })); }
    digestSoon() {  // parse the frames received, 6 ms at a time, then say so
      if (this.digesting) return;
      this.digesting = true;
      const step = () => {
        const all = this.timeline.digest(Infinity, 6);
        if (all) this.digesting = false;
        // a still page hears of new frames at once; one that plays, as often as it draws
        if (all || performance.now() - (this.toldAt || 0) > 100) { this.toldAt = performance.now(); this.changed(); }
        if (!all) setTimeout(step, 0);
      };
      setTimeout(step, 0);
    }
    stateAt(n) { return this.timeline.stateAt(n); }
    pointsUpTo(n) {
      if (this.fullPoints) {  // whole curves, cut where frame n is: a frame with metrics closes its point
        const st = this.stateAt(n);
        const step = this.meta.algorithm.curves.some((c) => c.x === "step");
        const at = step ? st.step : st.m && this.timeline.frames[n - 1] && this.timeline.frames[n - 1].m ? st.iteration : (st.iteration || 1) - 1;
        return this.fullPoints.filter((p) => (step ? p.step : p.iteration) <= (at || 0));
      }
      this.timeline.digest(n);
      return this.timeline.points.filter((p) => p.frame <= n);
    }
    render(n, view) {
      if (!this.env) {  // nothing to draw yet: say why
        if (this.noteEl) this.noteEl.textContent = this.failure ? "Error: " + this.failure : this.busy || "Connecting…";
        return;
      }
      const st = this.stateAt(n);
      const draw = VIEWS[this.env.view];
      if (this.gridEl && draw) {
        const box = Object.assign({}, sizeOf(this.gridEl));
        const fig = draw(this.env, st, { values: view.values, q: view.q, small: this.opts.small, box }, this.timeline);
        // a view may ask for the height it needs (panels that wrap onto more rows)
        if (fig.height && Math.abs(fig.height - box.height) > 2) this.gridEl.style.height = fig.height + "px";
        show(this.gridEl, fig);
        if (!this.clickBound && this.env.states) {
          this.clickBound = true;
          this.gridEl.addEventListener("plot:click", (ev) => {
            const pt = ev.detail.points && ev.detail.points[0]; if (!pt) return;
            // a view names a point's state as its customdata; on a grid it is the cell's
            const s = typeof pt.customdata === "number" ? pt.customdata
              : this.env.shape ? Math.round(pt.y) * this.env.shape[1] + Math.round(pt.x) : null;
            if (s === null) return;
            this.el.dispatchEvent(new CustomEvent("run:cell", { bubbles: true, detail: { state: s } }));
          });
        }
      }
      if (this.legendEl && this.env.view === "grid" && this.env.shape) {
        const html = gridLegend(this.env, st, valueScale(this.timeline.lo, this.timeline.hi));
        if (html !== this.legendHtml) { this.legendHtml = html; this.legendEl.innerHTML = html; this.legendEl.hidden = false; }
      }
      if (this.noteEl) {
        let note = st.note || (this.failure ? "" : "Waiting for the first frame…");
        if (this.failure) note = "Error: " + this.failure;
        else if (this.done && n === this.timeline.count && this.summary.outcome) {
          if (!note.includes(this.summary.outcome)) note += ` — ${this.summary.outcome}`;
        }
        if (this.noteEl.textContent !== note) this.noteEl.textContent = note;
      }
    }
    progress(n) {  // "episode 1,240 of 2,000" while computing, from the declared counters
      const st = this.stateAt(n), meta = this.meta;
      if (!meta) return `frame ${n}`;
      const [name, attr] = Object.entries(meta.algorithm.counters)[0] || [];
      const value = st[attr];
      if (value === undefined || value === null) return `frame ${n} of ${this.timeline.count}`;
      const unit = name.replace(/s$/, "");
      const budget = meta.spec[name] || meta.spec[name === "iterations" ? "max_sweeps" : name] || meta.env[name];
      return `${unit} ${thousands(value)}` + (budget && name !== "iterations" ? ` of ${thousands(budget)}` : "");
    }
    computed() {  // how far the run has got: the newest frame's counter (a frame carries it whole)
      const [, attr] = Object.entries((this.meta && this.meta.algorithm.counters) || {})[0] || [];
      const f = this.timeline.newest();
      const value = f && attr ? f[attr] : null;
      return value === undefined || value === null ? `${thousands(this.timeline.count)} frames` : thousands(value);
    }
  }

  // --- /lab: one run with a timeline -----------------------------------------------------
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
    const view = () => ({ values: valuesBox ? valuesBox.checked : false, q: qBox ? qBox.checked : false });
    const total = () => run.timeline.count;
    function setPos(n) { pos = Math.max(0, Math.min(total(), n)); dirty = true; moved = true; }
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
        const shown = [pos, v.values, v.q, box.width, box.height, run.done, run.failure, run.busy].join();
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
        const key = points.length + ":" + box.width + "x" + box.height + (run.runCurves ? ":r" : "");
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
      if (playing) {
        if (speed === 0) { if (pos !== total()) setPos(total()); }
        else {
          carry += dt * speed;
          const steps = Math.floor(carry);
          if (steps > 0) { carry -= steps; if (pos < total()) setPos(pos + steps); }
        }
        if (run.done && pos >= total()) playing = false, dirty = true;  // the end: Play replays
      }
      if (dirty) {
        if (!run.env) { dirty = false; run.render(0, view()); }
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
      htmx.ajax("GET", "/lab/explain?" + q, { target: "#explain-panel", swap: "innerHTML" });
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
    if (explainEl) explainEl.addEventListener("htmx:afterSwap", () => {
      explainEl.classList.remove("stale");
      if (staleEl) staleEl.hidden = true;
    });
    el.addEventListener("run:cell", (e) => {
      explainState = e.detail.state; clearTimeout(explainTimer); requestExplain();
    });
    el.querySelector("[data-action=back]").addEventListener("click", () => { playing = false; setPos(pos - 1); });
    el.querySelector("[data-action=forward]").addEventListener("click", () => { playing = false; setPos(pos + 1); });
    playBtn.addEventListener("click", () => {
      playing = !playing;
      if (playing && pos >= total() && run.done) {  // replay from the start, at a speed one can follow
        setPos(0);
        if (speedSel.value === "0") speedSel.value = "20";
      }
      dirty = true;
    });
    scrub.addEventListener("input", () => { playing = false; setPos(Number(scrub.value)); });
    [valuesBox, qBox, speedSel].forEach((x) => x && x.addEventListener("change", () => { dirty = true; }));
    document.addEventListener("keydown", (e) => {
      if (e.target.closest("input, select, textarea")) return;
      if (e.key === " ") { e.preventDefault(); playBtn.click(); }
      else if (e.key === "ArrowLeft") { e.preventDefault(); playing = false; setPos(pos - 1); }
      else if (e.key === "ArrowRight") { e.preventDefault(); playing = false; setPos(pos + 1); }
    });
    requestAnimationFrame(tick);
  }

  // --- /compare: several runs, curves overlaid -------------------------------------------
  function initCompare(el) {
    const runs = Array.from(el.querySelectorAll("[data-run-view]")).map((x) => new RunView(x, { small: true, every: 10 }));
    const curvesEl = el.querySelector("#compare-curves");
    let dirty = true, curvesKey = null;
    el.addEventListener("run:changed", () => { dirty = true; });
    window.addEventListener("resize", () => { dirty = true; });  // a phone that turns redraws
    el.addEventListener("plot:resized", () => { dirty = true; });
    el.addEventListener("run:cell", (e) => {
      const fig = e.target.closest("[data-run-view]");
      if (fig) window.location.href = fig.querySelector("figcaption a").href;
    });
    // One drawing per animation frame (a run's grid, or the curves): short tasks, not one long one.
    (function tick() {
      let more = false;
      if (dirty) {
        // each run's newest frame parsed so far (the rest is parsed in slices, see digest);
        // a run or the curves drawn again only when they changed
        const keyOf = (r) => {
          const box = r.gridEl ? sizeOf(r.gridEl) : {};
          return [r.timeline.frames.length, r.timeline.lo, r.timeline.hi, box.width, box.height, r.done, r.failure, r.busy, Boolean(r.env)].join();
        };
        const ready = runs.filter((r) => r.meta);
        const box = sizeOf(curvesEl);
        const key = ready.map((r) => (r.fullPoints || r.timeline.points).length + (r.fullPoints ? "f" : "")).join() + ":" + box.width + "x" + box.height;
        const stale = runs.filter((r) => keyOf(r) !== r.drawnKey);
        if (stale.length) {
          const r = stale[0];
          r.drawnKey = keyOf(r); r.render(r.timeline.frames.length, { values: false, q: false });
        } else if (ready.length && key !== curvesKey && !(curvesKey && runs.some((r) => r.fetching))) {
          // whole curves coming for some runs: drawn once when they have all come, not once each
          curvesKey = key;
          const fig = curveFigure(ready.map((r) => ({
            name: r.el.dataset.title, color: OKABE_ITO[Number(r.el.dataset.index) % OKABE_ITO.length],
            points: r.fullPoints || r.timeline.points, meta: r.meta })));
          show(curvesEl, { data: fig.data, layout: sized(fig.layout, curvesEl) });
        }
        more = stale.length > 1 || (stale.length === 1 && ready.length && key !== curvesKey);
        dirty = more;
      }
      // while runs arrive (the server may compute them for many seconds), a round of drawing
      // every 2 s is enough to follow them
      const arriving = runs.some((r) => !r.done || r.digesting);
      if (more) requestAnimationFrame(tick);
      else setTimeout(() => requestAnimationFrame(tick), arriving ? 2000 : 100);
    })();
  }

  function boot(root) {
    root.querySelectorAll("#run-view[data-run-view]").forEach((el) => { if (!el.dataset.started) { el.dataset.started = "1"; initLab(el); } });
    root.querySelectorAll("[data-compare]").forEach((el) => { if (!el.dataset.started) { el.dataset.started = "1"; initCompare(el); } });
  }
  if (window.htmx) htmx.onLoad(boot);
  else document.addEventListener("DOMContentLoaded", () => boot(document));
})();
