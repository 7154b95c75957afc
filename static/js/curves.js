// The run's declared curves as a figure: panels stacked from the top, bands of one
// standard error, moving averages, a reference line; several runs overlaid on /compare.
import { OKABE_ITO } from "./colour.js";

function curvePoint(curves, f) {  // the frame's contribution to the curves, or null
  if (!f.m) return null;
  const p = { frame: f.id, iteration: f.iteration, step: f.step };
  let any = false;
  for (const c of curves) {
    if (f.m[c.name] !== undefined) { p[c.name] = f.m[c.name]; p[c.name + "_se"] = f.m[c.name + "_se"]; any = true; }
  }
  return any ? p : null;
}
// lowest and highest of many numbers (a spread into Math.min overflows the stack past ~100,000)
function extent(values) {
  let lo = Infinity, hi = -Infinity;
  for (const v of values) { if (v < lo) lo = v; if (v > hi) hi = v; }
  return [lo, hi];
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

// At most about MAX_POINTS points a curve: each point the mean of a bin of episodes (or steps),
// its standard error combined.
const MAX_POINTS = 500;
function binned(x, y, se, bin) {
  const bx = [], by = [], bs = [];
  for (let i = 0; i < y.length; i += bin) {
    const end = Math.min(y.length, i + bin), k = end - i;
    let sum = 0, sq = 0;
    for (let j = i; j < end; j++) { sum += y[j]; sq += (se[j] || 0) ** 2; }
    bx.push(x[end - 1]); by.push(sum / k); bs.push(Math.sqrt(sq) / k);
  }
  return [bx, by, bs];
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
    const n = runs.reduce((m, r) => Math.max(m, r.points.length), 0);
    const bin = n > 2 * MAX_POINTS ? Math.ceil(n / MAX_POINTS) : 1;  // 500,000 episodes: bins of 500
    const w = first.smooth && n > 100 && many && bin === 1 ? Math.round(n / 50) : 1;  // compare: smooth, and say so
    if (i === 0 && nRuns > 1) title += `, mean of ${runsText(nRuns)}`;
    if (w > 1) title += `<br>(moving average of ${w} ${first.x}s)`;
    // say what the points are: the mean of each bin, or the one episode in N a stream keeps
    if (bin > 1) title += `<br>(mean of each ${thousands(bin)} ${first.x}s)`;
    const every = meta.spec.every || 1;
    if (bin === 1 && every > 1 && runs.some((r) => r.points.length && r.points[0].frame !== undefined)) {
      title += `<br>(one ${first.x} in ${thousands(every)})`;
    }
    layout[key] = { title: { text: title, font: { size: 13 } }, domain: shares[i],
                    type: first.log ? "log" : "linear", exponentformat: "power", automargin: true,
                    hoverformat: ",.4~r" };
    if (!first.log) layout[key].tickformat = ",~r";  // 10,000 and 0.0001, never 10k or 100µ
    if (first.percent) layout[key].range = [0, 100];
    have.filter((x) => x.panel === panel).forEach((c) => {
      const k = have.indexOf(c);
      for (const r0 of runs) {  // one run: each curve its own colour (the legend tells them apart)
        const r = many || !k ? r0 : Object.assign({}, r0, { color: OKABE_ITO[k % OKABE_ITO.length] });
        const drawn = (p) => p[c.name] !== undefined && p[c.name] !== null && !(c.log && p[c.name] <= 0);
        const pts = r.points.filter((p) => drawn(p) && !p.partial);
        const x = pts.map((p) => xOf(c, p));
        let y = pts.map((p) => p[c.name]), se = pts.map((p) => p[c.name + "_se"]);
        let x2 = x;
        if (bin > 1) [x2, y, se] = binned(x, y, se, bin);
        if (w > 1) { y = movingAverage(y, w); se = movingAverage(se.map((v) => v || 0), w); }
        const faint = !many && c.smooth && y.length > 300 && bin === 1;
        const name = many ? r.name : c.label;
        const lines = r.runCurves && r.runCurves[c.name];
        if (lines && !many) {  // one thin line per run (the first runs), not averaged
          const upto = x.length ? x[x.length - 1] : 0;
          lines.forEach((line, k) => traces.push({
            x: line.slice(0, upto).map((_, e) => e + 1), y: line.slice(0, upto), yaxis: axis, type: "scatter",
            mode: "lines", name: `runs 1-${lines.length}, one line each`, showlegend: k === 0, legendgroup: "runs",
            line: { width: 1, color: OKABE_ITO[(k + 1) % OKABE_ITO.length] }, opacity: 0.7 }));
        }
        traces = traces.concat(bandTraces(x2, y, se, r.color, name, axis,
                                          { percent: c.percent, faint, legend: i === 0 || !many }));
        const end = r.points[r.points.length - 1];
        if (end && end.partial && drawn(end)) {  // the point of the sweep in progress, so far
          const v = end[c.name] * (c.percent ? 100 : 1), at = xOf(c, end), join = x.length && bin === 1 && w === 1;
          if (join) traces.push({ x: [x[x.length - 1], at], y: [y[y.length - 1] * (c.percent ? 100 : 1), v], yaxis: axis,
                                  type: "scatter", mode: "lines", hoverinfo: "skip", showlegend: false,
                                  line: { color: r.color, width: 1.5, dash: "dot" } });
          traces.push({ x: [at], y: [v], yaxis: axis, type: "scatter", mode: "markers", showlegend: !many,
                        name: `${c.x} ${thousands(at)} so far (its point when it ends)`,
                        marker: { size: 9, color: "#fff", line: { color: r.color, width: 2 } } });
        }
        if (!many && c.smooth && y.length > 10 && bin === 1) {
          const mw = Math.max(5, Math.round(y.length / 20));
          traces.push({ x, y: movingAverage(y, mw), name: `moving average of ${mw}`, yaxis: axis,
                        line: { color: "#000", width: 2, dash: "dot" }, type: "scatter", mode: "lines" });
        }
      }
      if (c.reference !== null && c.reference !== undefined) {
        const xs = runs.flatMap((r) => r.points.map((p) => xOf(c, p)));
        if (xs.length) traces.push({ x: extent(xs), y: [c.reference * (c.percent ? 100 : 1), c.reference * (c.percent ? 100 : 1)],
                                     yaxis: axis, name: "optimal", mode: "lines", type: "scatter",
                                     line: { color: "#555", dash: "dash", width: 1.5 } });
      }
    });
    if (first.smooth && bin === 1) {  // zoom on what follows the first tenth (the book's figures do); autoscale shows all
      const late = runs.flatMap((r) => r.points.slice(Math.floor(r.points.length / 10)).map((p) => p[first.name]))
        .filter((v) => v !== null && v !== undefined);
      if (late.length > 10) {
        const [lo, hi] = extent(late), pad = 0.08 * (hi - lo || 1);
        layout[key].range = [lo - pad, hi + pad];
      }
    }
  });
  const xKind = (have[0] || curves[0] || { x: "step" }).x;
  if (!have.length && curves.length) {  // nothing yet (a state-by-state sweep): say when a point comes
    const c = curves[0];
    layout.yaxis = { title: { text: c.label, font: { size: 13 } }, type: c.log ? "log" : "linear", range: c.log ? [-2, 1] : [0, 1] };
    layout.xaxis = { title: { text: `${c.x}: the first point comes when ${c.x} 1 ends`, font: { size: 13 } },
                     range: [0, 2], tickvals: [0, 1, 2], ticktext: ["0", "1", "2"] };
    return { data: [], layout };
  }
  const bottom = panels.length > 1 ? "y" + panels.length : "y";
  const logX = have.some((c) => c.log_x);
  layout.xaxis = { title: { text: xKind, font: { size: 13 } }, anchor: bottom, exponentformat: "power",
                   type: logX ? "log" : "linear", automargin: true, hoverformat: ",~r" };
  if (!logX) layout.xaxis.tickformat = ",~r";
  return { data: traces, layout };
}

export { curvePoint, curveFigure, thousands };
