// The "bars" view: the action values of a few states, one row of bars per state, for a
// problem of few states whose actions differ from state to state (a grid has no room for ten
// actions without directions). view_options.rows lists them: [{state, title, actions (their
// indexes), labels, reference (optional values to mark, e.g. the true ones)}]; value_title
// and reference_title name the bars and the marks. Bars are Q(s, a) now (the greedy action's
// darker), each tick gives pi(a | s) where there is room; a click on a bar explains its state's update.
// A run's page draws it when the run's env says view "bars".

export default function (env, st, opts) {
  const o = env.view_options || {};
  const rows = o.rows || [];
  const box = opts.box || { width: 600, height: 500 };
  const small = opts.small;
  const data = [], annotations = [];
  const layout = {
    width: box.width || undefined, height: box.height || undefined, font: { size: small ? 12 : 14 },
    margin: { l: 56, r: 12, t: small ? 20 : 34, b: small ? 40 : 64 }, showlegend: !small,
    barmode: "overlay", dragmode: false, paper_bgcolor: "rgba(0,0,0,0)", annotations,
    legend: { orientation: "h", yref: "container", y: 0, yanchor: "bottom", x: 0 },
  };
  const gap = small ? 0.3 : 0.26, h = (1 - gap * (rows.length - 1)) / Math.max(1, rows.length);
  // One value range for every row (and zero), so that rows compare at a glance.
  let lo = 0, hi = 0;
  rows.forEach((row) => row.actions.forEach((a, j) => {
    for (const v of [st.Q && st.Q[row.state] ? st.Q[row.state][a] : null, row.reference ? row.reference[j] : null]) {
      if (v !== null && v !== undefined && Number.isFinite(v)) { lo = Math.min(lo, v); hi = Math.max(hi, v); }
    }
  }));
  const pad = 0.08 * (hi - lo || 1), range = [lo - pad, hi + pad];
  rows.forEach((row, i) => {
    const axis = i === 0 ? "" : String(i + 1);
    const top = 1 - i * (h + gap);
    const q = st.Q && st.Q[row.state];
    const pi = st.pi && st.pi[row.state];
    const x = row.actions.map((a, j) => j);
    const y = row.actions.map((a) => (q && q[a] != null ? q[a] : null));
    const known = y.filter((v) => v !== null);
    const best = known.length ? Math.max(...known) : null;
    const roomy = ((box.width || 600) - 70) / row.actions.length >= 42;  // room for pi
    const ticktext = row.actions.map((a, j) => row.labels[j] +
      (pi && roomy ? `<br><span style="font-size:12px">\u03c0 ${pi[a].toFixed(2)}</span>` : ""));
    layout["xaxis" + axis] = { anchor: "y" + axis, range: [-0.5, row.actions.length - 0.5],
                               tickvals: x, ticktext, fixedrange: true, tickangle: 0 };
    layout["yaxis" + axis] = { domain: [Math.max(0, top - h), top], zeroline: true, fixedrange: true, range,
                               title: { text: o.value_title || "Q", font: { size: 12 } } };
    annotations.push({ xref: "paper", yref: "paper", x: 0, y: top, yanchor: "bottom", xanchor: "left",
                       showarrow: false, text: row.title, font: { size: 13 } });
    data.push({ type: "bar", x, y, xaxis: "x" + axis, yaxis: "y" + axis, width: x.length < 4 ? 0.4 : 0.7,
                name: o.value_title || "Q", showlegend: i === 0, customdata: row.actions.map(() => row.state),
                marker: { color: y.map((v) => (v !== null && v === best ? "#0072B2" : "#56B4E9")) },
                hovertext: row.labels, hovertemplate: `${row.title}, %{hovertext}: %{y:.4f}<extra></extra>` });
    if (row.reference) {
      data.push({ type: "scatter", mode: "markers", x, y: row.reference, xaxis: "x" + axis,
                  yaxis: "y" + axis, name: o.reference_title || "reference", showlegend: i === 0,
                  hoverinfo: "skip", customdata: row.actions.map(() => row.state),
                  marker: { symbol: "line-ew-open", size: Math.min(40, ((box.width || 600) - 70) / row.actions.length * 0.6),
                            line: { width: 3, color: "#D55E00" } } });
    }
  });
  return { data, layout };
}
