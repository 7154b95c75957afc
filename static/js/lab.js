// RL Classroom live view: reads a run's Server-Sent Events, keeps every frame in the browser
// (so stepping back needs no request) and draws the grid and the curves with Plotly.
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
    cliff: { symbol: "triangle-down", color: "#111", text: "C" },
    start: { symbol: "diamond-open", color: "#111", text: "S" },
    penalty: { symbol: "x-thin-open", color: "#111", text: "−" },
    teleport: { symbol: "circle-dot", color: "#111", text: "" },
    teleport_target: { symbol: "circle-open-dot", color: "#111", text: "" },
  };
  // ColorBrewer RdBu (colour-blind safe): negative red, zero white, positive blue.
  const DIVERGING = [[0, "#b2182b"], [0.25, "#ef8a62"], [0.5, "#f7f7f7"], [0.75, "#67a9cf"],
                     [1, "#2166ac"]];
  const CHECKPOINT = 64;
  const PLOT_CONFIG = { displaylogo: false, responsive: true,
                        modeBarButtonsToRemove: ["select2d", "lasso2d"],
                        toImageButtonOptions: { format: "png", scale: 2 } };

  // --- frames -> state -------------------------------------------------------------------
  function apply(prev, f) {
    const s = Object.assign({}, prev);
    s.id = f.id; s.kind = f.kind; s.note = f.note; s.iteration = f.iteration;
    s.step = f.step; s.tr = f.tr || null; s.updated = f.updated || [];
    if (f.V) s.V = f.V;
    if (f.dV) { s.V = s.V.slice(); for (const [i, v] of f.dV) s.V[i] = v; }
    if (f.pi) s.pi = f.pi;
    if (f.dpi) { s.pi = s.pi.slice(); for (const [i, row] of f.dpi) s.pi[i] = row; }
    if (f.Q) s.Q = f.Q;
    if (f.dQ) { s.Q = s.Q.slice(); for (const [i, row] of f.dQ) s.Q[i] = row; }
    if (f.m) s.m = f.m;
    if (f.delta !== undefined) s.delta = f.delta;
    if (f.agents) s.agents = f.agents;
    if (f.q_star) s.q_star = f.q_star;
    if (f.status) s.status = f.status;
    const tr = s.tr;
    if (tr && tr.value !== undefined && s.V) {  // TD(0): one value
      s.V = s.V.slice(); s.V[tr.s] = tr.value;
    } else if (tr && tr.row && s.prediction && s.V) {  // MC prediction: V lives in column 0
      s.V = s.V.slice(); s.V[tr.s] = tr.row[0];
    } else if (tr && tr.row && s.Q) {  // a control step updates one row of Q; V = max_a Q
      s.Q = s.Q.slice(); s.Q[tr.s] = tr.row;
      s.V = s.V.slice(); s.V[tr.s] = Math.max(...tr.row);
    }
    return s;
  }

  function initialState(meta) {  // what the learner starts from, before frame 1
    const env = meta.env, spec = meta.spec;
    if (env.family === "bandit") return { id: 0 };
    const absorbing = new Set(env.absorbing || []);
    const v0 = meta.algorithm.family === "dp" ? 0 : spec.q0;
    const V = Array.from({ length: env.n_states }, (_, s) => (absorbing.has(s) ? 0 : v0));
    const Q = V.map((v) => Array(env.n_actions).fill(v));
    return { id: 0, V, Q, prediction: meta.algorithm.prediction };
  }

  class Timeline {
    constructor() { this.frames = []; this.checkpoints = [{ id: 0 }]; this.points = []; }
    push(f) {
      this.frames.push(f);
      const n = this.frames.length;
      if (n % CHECKPOINT === 0) this.checkpoints.push(this.stateAt(n));
    }
    stateAt(n) {  // the state after frame n (1-based); frames before n are replayed
      if (n <= 0) return this.checkpoints[0];
      const k = Math.min(Math.floor(n / CHECKPOINT), this.checkpoints.length - 1);
      let s = this.checkpoints[k];
      for (let i = k * CHECKPOINT; i < n; i++) s = apply(s, this.frames[i]);
      return s;
    }
  }

  // --- curves ----------------------------------------------------------------------------
  function curvePoint(family, f) {
    if (family === "bandit" && f.agents) {
      const a = f.agents[0];
      return { x: f.step, average_reward: a.average_reward, average_reward_se: a.average_reward_se,
               optimal_action: a.optimal_action, optimal_action_se: a.optimal_action_se };
    }
    if (family === "dp" && f.kind === "sweep" && f.delta !== undefined) return { x: f.iteration, delta: f.delta };
    if ((family === "td" || family === "mc") && f.kind === "episode" && f.m) return Object.assign({ x: f.iteration }, f.m);
    return null;
  }

  function series(points, key) {
    return { x: points.map((p) => p.x), y: points.map((p) => p[key]),
             se: points.map((p) => p[key + "_se"]) };
  }

  function movingAverage(y, w) {
    const out = []; let sum = 0;
    for (let i = 0; i < y.length; i++) {
      sum += y[i]; if (i >= w) sum -= y[i - w];
      out.push(sum / Math.min(i + 1, w));
    }
    return out;
  }

  function bandTraces(s, color, name, yaxis, scale, faint) {
    const k = scale || 1;
    const traces = [];
    if (s.se.some((v) => v)) {
      const hi = s.y.map((v, i) => (v + (s.se[i] || 0)) * k), lo = s.y.map((v, i) => (v - (s.se[i] || 0)) * k);
      traces.push({ x: s.x.concat(s.x.slice().reverse()), y: hi.concat(lo.reverse()), fill: "toself",
                    fillcolor: color + "33", line: { width: 0 }, hoverinfo: "skip", showlegend: false,
                    yaxis, type: "scatter", mode: "lines" });
    }
    traces.push({ x: s.x, y: s.y.map((v) => (v === null || v === undefined ? null : v * k)), name, line: { color, width: faint ? 1 : 2 }, yaxis,
                  opacity: faint ? 0.45 : 1,
                  type: "scatter", mode: s.x.length <= 40 ? "lines+markers" : "lines",
                  marker: { size: 6, color } });  // a lone first point must show
    return traces;
  }

  // The box's own size, read at every draw: a layout made before the page settled (or
  // before a phone turned) must not keep a stale width.
  function sized(layout, el) {
    return Object.assign(layout, { width: el.clientWidth || undefined, height: el.clientHeight || undefined });
  }

  function curveFigure(family, runs, prediction) {
    // runs: [{name, points, color}]
    const layout = { margin: { l: 58, r: 12, t: 30, b: 40 }, legend: { orientation: "h", y: -0.18 },
                     font: { size: 14 }, hovermode: "x unified", paper_bgcolor: "rgba(0,0,0,0)" };
    let traces = [];
    if (family === "bandit") {
      layout.yaxis = { title: { text: "average reward" }, domain: [0.55, 1] };
      layout.yaxis2 = { title: { text: "% optimal action" }, domain: [0, 0.45], range: [0, 100] };
      layout.xaxis = { title: { text: "step" }, anchor: "y2" };
      for (const r of runs) {
        traces = traces.concat(bandTraces(series(r.points, "average_reward"), r.color, r.name, "y"));
        const opt = bandTraces(series(r.points, "optimal_action"), r.color, r.name, "y2", 100);
        opt.forEach((t) => { t.showlegend = false; });
        traces = traces.concat(opt);
      }
    } else if (family === "dp") {
      layout.yaxis = { title: { text: "largest change (delta)" }, type: "log" };
      layout.xaxis = { title: { text: "sweep" } };
      for (const r of runs) {
        const d = series(r.points, "delta");
        d.y = d.y.map((v) => (v > 0 ? v : null));  // a change of exactly 0 has no place on a log axis
        traces = traces.concat(bandTraces(d, r.color, r.name, "y"));
      }
    } else if (prediction && runs.some((r) => r.points.length && r.points[0].rms_error !== undefined)) {
      layout.yaxis = { title: { text: "RMS error (vs exact v_pi)" } };
      layout.xaxis = { title: { text: "episode" } };
      for (const r of runs) traces = traces.concat(bandTraces(series(r.points, "rms_error"), r.color, r.name, "y"));
    } else {
      const n = Math.max(0, ...runs.map((r) => r.points.length));
      const w = runs.length > 1 && n > 100 ? Math.round(n / 50) : 1;  // compare: smooth, and say so
      layout.yaxis = { title: { text: w > 1 ? `return (mean of ${w})` : "return" },
                       domain: [0.42, 1] };
      layout.yaxis2 = { title: { text: "steps" }, domain: [0, 0.32] };
      layout.xaxis = { title: { text: "episode" }, anchor: "y2" };
      // Zoom on what follows the first tenth of the episodes (the book's Figure 6.4 does the
      // same); the modebar's autoscale button shows everything.
      const late = runs.flatMap((r) => r.points.slice(Math.floor(r.points.length / 10)).map((p) => p.episode_return));
      if (late.length > 10) {
        const lo = Math.min(...late), hi = Math.max(...late), pad = 0.08 * (hi - lo || 1);
        layout.yaxis.range = [lo - pad, hi + pad];
      }
      // one run of many episodes: its raw curves faint, so that the moving average reads
      const faint = runs.length === 1 && n > 300;
      for (const r of runs) {
        const ret = series(r.points, "episode_return");
        if (w > 1) { ret.y = movingAverage(ret.y, w); ret.se = movingAverage(ret.se.map((v) => v || 0), w); }
        traces = traces.concat(bandTraces(ret, r.color, r.name, "y", 1, faint));
        if (runs.length === 1 && ret.y.length > 10) {
          const w = Math.max(5, Math.round(ret.y.length / 20));
          traces.push({ x: ret.x, y: movingAverage(ret.y, w), name: `moving average (${w})`,
                        line: { color: "#000", width: 2, dash: "dot" }, type: "scatter", mode: "lines", yaxis: "y" });
        }
        const len = bandTraces(series(r.points, "episode_length"), r.color, r.name, "y2", 1, faint);
        len.forEach((t) => { t.showlegend = false; });
        traces = traces.concat(len);
      }
    }
    return { data: traces, layout };
  }

  // --- the grid --------------------------------------------------------------------------
  function gridFigure(env, st, opts) {
    const [rows, cols] = env.shape;
    const kinds = env.cell_kinds || [];
    const letters = env.cell_letters || [];
    const absorbing = new Set(env.absorbing || []);
    const labels = env.action_labels;
    const big = rows * cols > 400;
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
    const fontSize = Math.max(8, Math.min(24, Math.round(cell / 3.6)));
    const data = [{ type: "heatmap", z, coloraxis: "coloraxis", xgap: 1, ygap: 1,
                    hovertemplate: "row %{y}, col %{x}<br>V = %{z:.4f}<extra></extra>" }];
    const values = (st.V || []).filter((v, s) => kinds[s] !== "wall" && v !== null);
    const span = Math.max(1e-9, ...values.map(Math.abs));
    // numbers in the lower part of the cell, dark on light colours and light on dark ones
    const showQ = opts.q && st.Q && !big;
    if (opts.values && !showQ && !big && cell >= 30 && st.V) {  // Q triangles replace numbers
      const tx = [], ty = [], tt = [], tc = [];
      for (let s = 0; s < rows * cols; s++) {
        if (kinds[s] === "wall" || kinds[s] === "cliff") continue;
        const v = st.V[s];
        tx.push(s % cols); ty.push(Math.floor(s / cols) + 0.27);
        tt.push(Math.abs(v) >= 100 ? v.toFixed(0) : v.toFixed(Math.abs(v) >= 10 ? 1 : 2));
        tc.push(Math.abs(v) / span > 0.6 ? "#fff" : "#111");
      }
      data.push({ type: "scatter", mode: "text", x: tx, y: ty, text: tt, hoverinfo: "skip",
                  textfont: { size: fontSize, color: tc } });
    }
    // arrows from just above the centre: length proportional to pi(a|s), ties all visible
    if (st.pi && cell >= 8) {  // below 8 px a cell has no room for a readable arrow
      const ax = [], ay = [], sizes = [];
      // with numbers in the lower part of the cell, arrows keep to the upper part
      const numbers = opts.values && !showQ && !big && cell >= 30;
      const lift = numbers ? 0.18 : 0, reach = numbers ? 0.28 : 0.4;
      for (let s = 0; s < rows * cols; s++) {
        if (absorbing.has(s) || kinds[s] === "wall" || kinds[s] === "cliff") continue;
        const r = Math.floor(s / cols) - lift, c = s % cols;
        st.pi[s].forEach((p, a) => {
          const d = DIRS[labels[a]];
          if (!d || p < 1e-6) return;
          const len = reach * p;  // proportional to pi(a|s)
          ax.push(c, c + d[0] * len, null); ay.push(r, r + d[1] * len, null);
          sizes.push(0, Math.max(4, Math.min(14, cell / 7) * Math.sqrt(p)), 0);
        });
      }
      data.push({ type: "scatter", mode: "lines+markers", x: ax, y: ay, hoverinfo: "skip",
                  line: { color: "#111", width: Math.max(1.2, Math.min(3, cell / 40)) },
                  marker: { symbol: "arrow", angleref: "previous", size: sizes, color: "#111" } });
    }
    // Q triangles: one marker per action, coloured on the same scale as V
    if (showQ) {
      const qx = [], qy = [], qc = [], qs = [];
      for (let s = 0; s < rows * cols; s++) {
        if (kinds[s] === "wall" || absorbing.has(s)) continue;
        const r = Math.floor(s / cols), c = s % cols;
        st.Q[s].forEach((q, a) => {
          const d = DIRS[labels[a]]; if (!d) return;
          qx.push(c + d[0] * 0.36); qy.push(r + d[1] * 0.36); qc.push(q); qs.push(TRIANGLES[labels[a]]);
        });
      }
      data.push({ type: "scatter", mode: "markers", x: qx, y: qy,
                  marker: { symbol: qs, size: Math.max(5, cell * 0.2), color: qc, coloraxis: "coloraxis",
                            line: { color: "#222", width: 0.5 } },
                  hovertemplate: "Q = %{marker.color:.4f}<extra></extra>" });
    }
    // cell kinds
    const kx = [], ky = [], kt = [], ksym = [], kcol = [], ksize = [];
    for (let s = 0; s < rows * cols; s++) {
      const mark = MARKS[kinds[s]];
      if (!mark) continue;
      const r = Math.floor(s / cols), c = s % cols;
      if (kinds[s] === "wall") {
        kx.push(c); ky.push(r); kt.push(""); ksym.push("square"); kcol.push(mark.color); ksize.push(cell * 0.9);
      } else {
        let text = mark.text;
        if (kinds[s] === "teleport") text = letters[s];
        if (kinds[s] === "teleport_target") text = letters[s].toUpperCase() + "\u2032";
        kx.push(c - 0.34); ky.push(r - 0.34); kt.push(cell < 22 ? "" : text);
        // small cells: a smaller mark, so that holes do not cover their neighbours
        ksym.push(mark.symbol); kcol.push(mark.color); ksize.push(Math.max(Math.min(6, cell * 0.5), cell * 0.16));
      }
    }
    data.push({ type: "scatter", mode: "markers+text", x: kx, y: ky, text: kt, hoverinfo: "skip",
                textposition: "middle right", textfont: { size: Math.max(8, fontSize * 0.55), color: "#111" },
                marker: { symbol: ksym, color: kcol, size: ksize, line: { width: 1.5, color: kcol } } });
    // the agent and its last transition
    if (st.tr && st.tr.s !== undefined && st.tr.s_next !== undefined) {
      const p = (s) => [s % cols, Math.floor(s / cols)];
      const [x0, y0] = p(st.tr.s), [x1, y1] = p(st.tr.s_next);
      data.push({ type: "scatter", mode: "lines+markers", x: [x0, x1], y: [y0, y1], hoverinfo: "skip",
                  line: { color: "#E69F00", width: 4 },
                  marker: { symbol: ["circle-open", "circle"], size: [cell * 0.5, cell * 0.45],
                            color: "#E69F00", line: { width: 3, color: "#000" } } });
    } else if (st.updated && st.updated.length && st.updated.length < 20) {
      data.push({ type: "scatter", mode: "markers", hoverinfo: "skip",
                  x: st.updated.map((s) => s % cols), y: st.updated.map((s) => Math.floor(s / cols)),
                  marker: { symbol: "square-open", size: cell * 0.95, color: "#E69F00", line: { width: 4 } } });
    }
    const layout = { width: box.width || undefined, height: box.height || undefined,
                     margin: { l: 6, r: 6, t: 6, b: env.column_labels ? 30 : 6 }, showlegend: false, dragmode: false,
                     paper_bgcolor: "rgba(0,0,0,0)", plot_bgcolor: "rgba(0,0,0,0)",
                     coloraxis: { colorscale: DIVERGING, cmin: -span, cmax: span,
                                  colorbar: { thickness: 12, len: 0.9 }, showscale: !small },
                     xaxis: env.column_labels
                       ? { range: [-0.5, cols - 0.5], constrain: "domain", showgrid: false, zeroline: false,
                           tickvals: env.column_labels.map((_, i) => i), ticktext: env.column_labels,
                           ticks: "", side: "bottom", tickfont: { size: Math.max(10, fontSize * 0.8) } }
                       : { visible: false, range: [-0.5, cols - 0.5], constrain: "domain" },
                     yaxis: { visible: false, range: [rows - 0.5, -0.5], scaleanchor: "x", constrain: "domain" } };
    return { data, layout };
  }

  function banditFigure(st, box) {
    const a = st.agents ? st.agents[0] : null;
    const k = st.q_star ? st.q_star.length : 0;
    const arms = Array.from({ length: k }, (_, i) => i + 1);
    const data = [];
    let ticktext = arms.map(String);
    // a narrow plot names the second tick line once, in the axis title, so labels stay level
    const narrow = box.width < 480, small = narrow ? 11 : 12;
    if (a && a.H) {  // gradient bandit: preferences, with the soft-max probabilities
      data.push({ type: "bar", x: arms, y: a.H, name: "preference H (run 0)", marker: { color: "#56B4E9" } });
      ticktext = arms.map((i) => `${i}<br><span style="font-size:${small}px">${narrow ? "" : "\u03c0 "}${a.pi[i - 1].toFixed(2)}</span>`);
    } else if (a) {
      const bar = { type: "bar", x: arms, y: a.Q, name: "estimate Q (run 0)", marker: { color: "#56B4E9" } };
      if (a.ucb_bonus) {  // UCB: the bonus c sqrt(ln t / N) on top of each estimate
        bar.error_y = { type: "data", symmetric: false, array: a.ucb_bonus.map((b) => (b === null ? 0 : b)),
                        arrayminus: a.ucb_bonus.map(() => 0), color: "#0072B2", thickness: 2 };
        bar.name = "estimate Q + UCB bonus (run 0)";
      }
      data.push(bar);
      ticktext = arms.map((i) => `${i}<br><span style="font-size:${small}px">${narrow ? "" : "N "}${a.N[i - 1]}</span>`);
    }
    if (a) {
      data.push({ type: "scatter", mode: "markers", x: arms, y: st.q_star, name: "true q* (run 0)",
                  marker: { symbol: "line-ew-open", size: Math.min(28, (box.width - 70) / k * 0.6),
                            line: { width: 4, color: "#D55E00" } } });
      data.push({ type: "scatter", mode: "markers", x: [a.action + 1], y: [a.reward], name: "last action and reward",
                  marker: { symbol: "star", size: 16, color: "#000" } });
    }
    // The arm numbers (with N or pi under them) say what the x axis is. The legend sits at the
    // bottom of the figure, in a margin kept for its rows (three on a phone), under the ticks.
    const legendRows = box.width >= 720 ? 1 : box.width >= 480 ? 2 : 3;
    return { data, layout: { width: box.width || undefined, height: box.height || undefined,
                             margin: { l: 48, r: 10, t: 30, b: 46 + 22 * legendRows + (narrow ? 18 : 0) }, font: { size: 14 },
                             legend: { orientation: "h", yref: "container", y: 0, yanchor: "bottom", x: 0 },
                             barmode: "overlay",
                             xaxis: { range: [0.5, k + 0.5], tickvals: arms, ticktext, fixedrange: true, tickangle: 0,
                                      title: narrow && a ? { text: a.H ? "arm (\u03c0 below)" : "arm (N: times pulled)",
                                                              font: { size: 12 } } : undefined },
                             yaxis: { title: { text: "value" } }, paper_bgcolor: "rgba(0,0,0,0)" } };
  }

  // --- one run: stream, buffer, render --------------------------------------------------
  class RunView {
    constructor(el, opts) {
      this.el = el; this.opts = opts || {};
      this.query = el.dataset.query; this.family = el.dataset.family;
      this.timeline = new Timeline(); this.pos = 0; this.env = null; this.done = false;
      this.gridEl = el.querySelector("#grid-plot, [data-role=grid]");
      this.noteEl = el.querySelector("#frame-note, [data-role=note]");
      this.pending = false;
      this.connect();
    }
    connect() {
      const es = new EventSource("/api/runs/stream?" + this.query);
      this.es = es;
      es.addEventListener("meta", (e) => {
        const meta = JSON.parse(e.data);
        this.env = meta.env; this.meta = meta;
        if (!this.timeline.frames.length) this.timeline.checkpoints[0] = initialState(meta);
        this.fitGrid();
        this.el.dispatchEvent(new CustomEvent("run:meta", { bubbles: true, detail: meta }));
      });
      es.addEventListener("frame", (e) => {
        const f = JSON.parse(e.data);
        if (f.id <= this.timeline.frames.length) return;  // a resumed stream repeats nothing, but be safe
        this.timeline.push(f);
        const p = curvePoint(this.family, f);
        if (p) { p.frame = f.id; this.timeline.points.push(p); }
        this.changed();
      });
      es.addEventListener("done", (e) => {
        this.done = true; this.summary = JSON.parse(e.data); es.close(); this.changed();
        // With every > 1 the frames skip sweeps or episodes; the curves then come whole from
        // the result of the same run (same query, so the same numbers).
        if (this.meta && this.meta.spec.every > 1) this.fetchCurves();
      });
      es.addEventListener("error", (e) => {
        if (e.data) { this.failure = JSON.parse(e.data).message; es.close(); this.changed(); return; }
        // Refused (a full worker answers 503): EventSource gives up, so try again a few times.
        // Frames already here are skipped when the replay repeats them.
        if (es.readyState === EventSource.CLOSED && !this.done) {
          this.retries = (this.retries || 0) + 1;
          if (this.retries <= 6) {
            this.busy = `The server is busy; trying again in 5 s (${this.retries}/6)…`;
            setTimeout(() => { this.busy = null; this.connect(); }, 5000);
          } else { this.busy = null; this.failure = "the stream could not be opened"; }
          this.changed();
        }
      });
    }
    fitGrid() {  // wide worlds (cliff, windy) get the full width and a height that fits
      const shape = this.env && this.env.shape;
      if (!shape || !this.gridEl) return;
      const [rows, cols] = shape;
      const plots = this.el.querySelector(".plots");
      if (plots && cols >= 1.6 * rows) plots.classList.add("wide-env");
      const w = this.gridEl.clientWidth - (this.opts.small ? 10 : 70);
      const h = Math.round(Math.min(this.opts.small ? 300 : 560, w * rows / cols + 24));
      const oneColumn = plots && getComputedStyle(plots).gridTemplateColumns.split(" ").length === 1;
      if (cols >= 1.6 * rows || rows > cols || oneColumn) {
        this.gridEl.style.minHeight = "0";  // the box's usual minimum would leave it half empty
        this.gridEl.style.height = Math.max(160, h) + "px";
      }
    }
    fetchCurves() {
      fetch("/api/runs/result?" + this.query).then((r) => (r.ok ? r.json() : null)).then((body) => {
        if (!body) return;
        const names = Object.keys(body.curves);
        const n = Math.max(0, ...names.map((k) => body.curves[k].length));
        this.fullPoints = Array.from({ length: n }, (_, i) => {
          const p = { x: i + 1 };
          for (const k of names) p[k] = body.curves[k][i];
          return p;
        });
        this.changed();
      }).catch(() => {});
    }
    changed() { this.el.dispatchEvent(new CustomEvent("run:changed", { bubbles: true })); }
    stateAt(n) { return this.timeline.stateAt(n); }
    pointsUpTo(n) {
      if (this.fullPoints) {  // whole curves, cut at the sweep, episode or step frame n shows
        const st = this.stateAt(n);
        const x = this.family === "bandit" ? st.step : st.kind === "backup" || st.kind === "step" ? st.iteration - 1 : st.iteration;
        return this.fullPoints.filter((p) => p.x <= (x || 0));
      }
      return this.timeline.points.filter((p) => p.frame <= n);
    }
    render(n, view) {
      if (!this.env) {  // nothing to draw yet: say why
        if (this.noteEl) {
          this.noteEl.textContent = this.failure ? "Error: " + this.failure : this.busy || "Connecting…";
        }
        return;
      }
      const st = this.stateAt(n);
      if (this.gridEl && window.Plotly) {
        const box = { width: this.gridEl.clientWidth, height: this.gridEl.clientHeight };
        const fig = this.family === "bandit" ? banditFigure(st, box)
          : gridFigure(this.env, st, { values: view.values, q: view.q, small: this.opts.small, box });
        Plotly.react(this.gridEl, fig.data, fig.layout, PLOT_CONFIG);
        if (!this.clickBound && this.family !== "bandit") {
          this.clickBound = true;
          this.gridEl.on("plotly_click", (ev) => {
            const pt = ev.points && ev.points[0]; if (!pt) return;
            const s = Math.round(pt.y) * this.env.shape[1] + Math.round(pt.x);
            this.el.dispatchEvent(new CustomEvent("run:cell", { bubbles: true, detail: { state: s } }));
          });
        }
      }
      if (this.noteEl) {
        let note = st.note || (this.failure ? "" : "Waiting for the first frame…");
        if (this.failure) note = "Error: " + this.failure;
        else if (this.done && n === this.timeline.frames.length) {
          const status = this.summary.status.replace("_", " ");  // unless the note says it already
          if (!note.toLowerCase().includes(status)) note += ` — ${status}`;
        }
        this.noteEl.textContent = note;
      }
    }
  }

  // --- /lab: one run with a timeline -----------------------------------------------------
  function initLab(el) {
    const run = new RunView(el);
    const scrub = el.querySelector("#scrub"), counter = el.querySelector("#frame-number");
    const playBtn = el.querySelector("[data-action=play]"), speedSel = el.querySelector("#speed");
    const valuesBox = el.querySelector("#show-values"), qBox = el.querySelector("#show-q");
    const curvesEl = el.querySelector("#curves-plot");
    let playing = true, pos = 0, last = performance.now(), carry = 0, dirty = true;
    // URL fragment flags: #live jumps to the newest frame, #q shows Q triangles (#live+q both)
    const flags = new Set(window.location.hash.slice(1).split("+"));
    if (flags.has("live")) speedSel.value = "0";
    if (flags.has("q") && qBox) qBox.checked = true;
    const view = () => ({ values: valuesBox ? valuesBox.checked : false, q: qBox ? qBox.checked : false });
    const total = () => run.timeline.frames.length;
    function setPos(n) { pos = Math.max(0, Math.min(total(), n)); dirty = true; }
    function draw() {
      scrub.max = String(total()); scrub.value = String(pos);
      counter.textContent = `frame ${pos} / ${total()}${run.done ? "" : " …"}`;
      playBtn.textContent = playing ? "Pause" : "Play";
      run.render(pos, view());
      if (curvesEl && window.Plotly && run.env) {
        const fig = curveFigure(run.family, [{ name: run.meta.algorithm.title, color: OKABE_ITO[0],
                                               points: run.pointsUpTo(pos) }], run.meta.algorithm.prediction);
        Plotly.react(curvesEl, fig.data, sized(fig.layout, curvesEl), PLOT_CONFIG);
      }
    }
    function tick(now) {
      const dt = (now - last) / 1000; last = now;
      const speed = Number(speedSel.value);
      if (playing) {
        if (speed === 0) { if (pos !== total()) setPos(total()); }
        else {
          carry += dt * speed;
          const steps = Math.floor(carry);
          if (steps > 0) { carry -= steps; if (pos < total()) setPos(pos + steps); }
        }
        if (run.done && pos >= total()) playing = false, dirty = true;  // the end: Play replays
      }
      if (dirty) { dirty = false; if (run.env) draw(); else run.render(0, view()); }
      requestAnimationFrame(tick);
    }
    el.addEventListener("run:changed", () => { dirty = true; });
    window.addEventListener("resize", () => { dirty = true; });
    el.addEventListener("run:cell", (e) => {
      const q = run.query + `&frame=${Math.max(1, pos)}&state=${e.detail.state}`;
      htmx.ajax("GET", "/lab/explain?" + q, { target: "#explain-panel", swap: "innerHTML" });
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
    const runs = Array.from(el.querySelectorAll("[data-run-view]")).map((x) => new RunView(x, { small: true }));
    const curvesEl = el.querySelector("#compare-curves");
    let dirty = true;
    el.addEventListener("run:changed", () => { dirty = true; });
    el.addEventListener("run:cell", (e) => {
      const fig = e.target.closest("[data-run-view]");
      if (fig) window.location.href = fig.querySelector("figcaption a").href;
    });
    (function tick() {
      if (dirty && window.Plotly) {
        dirty = false;
        runs.forEach((r) => r.render(r.timeline.frames.length, { values: false, q: false }));
        const ready = runs.filter((r) => r.meta);
        if (ready.length) {
          const fig = curveFigure(runs[0].family, ready.map((r) => ({
            name: r.el.dataset.title, color: OKABE_ITO[Number(r.el.dataset.index) % OKABE_ITO.length],
            points: r.fullPoints || r.timeline.points })), ready[0].meta.algorithm.prediction);
          Plotly.react(curvesEl, fig.data, sized(fig.layout, curvesEl), PLOT_CONFIG);
        }
      }
      setTimeout(() => requestAnimationFrame(tick), 100);
    })();
  }

  function boot(root) {
    root.querySelectorAll("#run-view[data-run-view]").forEach((el) => { if (!el.dataset.started) { el.dataset.started = "1"; initLab(el); } });
    root.querySelectorAll("[data-compare]").forEach((el) => { if (!el.dataset.started) { el.dataset.started = "1"; initCompare(el); } });
  }
  if (window.htmx) htmx.onLoad(boot);
  else document.addEventListener("DOMContentLoaded", () => boot(document));
})();
