// The study page: one stream per study (/api/studies/stream), one line per study with a band
// of one standard error; a log2 x axis when the values span powers of two (Figure 2.6).
(function () {
  const COLOURS = ["#E69F00", "#56B4E9", "#009E73", "#D55E00", "#0072B2", "#CC79A7", "#000000", "#F0E442"];
  const plot = document.getElementById("study-plot");
  if (!plot) return;
  const items = Array.from(document.querySelectorAll("[data-study-query]"));
  const studies = items.map((el, i) => ({ el, title: el.dataset.title, colour: COLOURS[i % COLOURS.length],
                                          x: [], y: [], se: [], meta: null }));
  function isLog2() {
    const xs = studies.flatMap((s) => (s.meta ? s.meta.values : []));
    if (!xs.length || xs.some((x) => !(x > 0))) return false;
    return xs.every((x) => Number.isInteger(Math.log2(x))) && Math.max(...xs) / Math.min(...xs) >= 8;
  }
  function label(x) { return x >= 1 ? String(x) : "1/" + Math.round(1 / x); }
  function draw() {
    const data = [];
    for (const s of studies) {
      if (!s.x.length) continue;
      const order = s.x.map((_, i) => i).sort((a, b) => s.x[a] - s.x[b]);
      const x = order.map((i) => s.x[i]), y = order.map((i) => s.y[i]), e = order.map((i) => s.se[i]);
      data.push({ x: x.concat(x.slice().reverse()), y: y.map((v, i) => v + e[i]).concat(y.map((v, i) => v - e[i]).reverse()),
                  fill: "toself", fillcolor: s.colour + "33", line: { width: 0 }, hoverinfo: "skip", showlegend: false, type: "scatter",
                  mode: "lines" });  // not Plotly's default markers for few points: dots on the band's edge
      data.push({ x, y, name: s.title, mode: "lines+markers", line: { color: s.colour, width: 2 }, type: "scatter" });
    }
    const meta = (studies.find((s) => s.meta) || {}).meta;
    const log2 = isLog2();
    let ticks = log2 ? Array.from(new Set(studies.flatMap((s) => (s.meta ? s.meta.values : [])))).sort((a, b) => a - b) : undefined;
    // a phone: every other power of two (level labels, not rotated onto the axis title), and
    // room below for a legend of one row per study
    const narrow = plot.clientWidth < 600;
    while (ticks && ticks.length > 2 && (plot.clientWidth - 80) / ticks.length < 44) ticks = ticks.filter((_, i) => i % 2 === 0);
    const layout = { margin: { l: narrow ? 76 : 60, r: 10, t: 20, b: narrow ? 70 + 24 * studies.length : 110 }, font: { size: 14 },
                     legend: { orientation: "h", yref: "container", y: 0, yanchor: "bottom" },
                     xaxis: { type: log2 ? "log" : "linear", tickvals: ticks, ticktext: ticks && ticks.map(label), tickangle: 0,
                              title: { text: studies.map((s) => s.meta && (s.meta.sweep_symbol || s.meta.sweep)).filter((v, i, a) => v && a.indexOf(v) === i).join(", ") } },
                     // on a phone in two lines: in one it is taller than the plot
                     yaxis: { title: { text: meta ? `${meta.metric_label || meta.metric},${narrow ? "<br>" : " "}mean over ${meta.unit ? meta.unit + "s " : ""}${meta.window[0]}\u2013${meta.window[1]}` : "" } },
                     paper_bgcolor: "rgba(0,0,0,0)",
                     // drawn at the box's own size each time (a phone's first layout is stale)
                     width: plot.clientWidth || undefined, height: plot.clientHeight || undefined };
    // The mode bar offers a PNG download and nothing that sends data to another host.
    window.Plotly.react(plot, data, layout, {
      displaylogo: false, responsive: true, showSendToCloud: false, showEditInChartStudio: false,
      showLink: false, toImageButtonOptions: { format: "png", scale: 2 },
      modeBarButtonsToRemove: ["select2d", "lasso2d", "sendDataToCloud", "editInChartStudio"] });
  }
  // One study at a time: the server computes them in turn, and each point shows when done.
  function next(i) { if (i < studies.length) open(studies[i], () => next(i + 1)); }
  function open(s, then) {
    const es = new EventSource("/api/studies/stream?" + s.el.dataset.studyQuery);
    const note = s.el.querySelector("[data-role=note]");
    es.addEventListener("meta", (e) => { s.meta = JSON.parse(e.data); note.textContent = `0 of ${s.meta.values.length} values`; draw(); });
    es.addEventListener("frame", (e) => {
      const f = JSON.parse(e.data);
      if (s.x.length >= f.id) return;
      s.x.push(f.value); s.y.push(f.mean); s.se.push(f.se);
      note.textContent = `${s.x.length} of ${s.meta.values.length} values`; draw();
    });
    es.addEventListener("done", () => { es.close(); note.textContent = "finished"; then(); });
    es.addEventListener("error", (e) => {
      if (e.data) { note.textContent = JSON.parse(e.data).message; es.close(); then(); }
      else if (es.readyState === EventSource.CLOSED) { note.textContent = "the stream could not be opened"; then(); }
    });
  }
  function start() { if (!window.Plotly) { setTimeout(start, 50); return; } next(0); }
  window.addEventListener("resize", () => { if (window.Plotly) draw(); });  // a phone that turns
  start();
})();
