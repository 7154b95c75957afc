// The "line" view: values over a one-dimensional state (a capital, a position, ...).
// A run's page draws it when the run's env says view "line".
// Top: V over the states, with the sweeps that view_options.overlay names drawn beside the
// current one (as the book overlays sweeps 1, 2, 3 and the last). Bottom: the greedy action
// as a step chart and, where the run's results list them, every optimal action as dots.
// Absorbing states are not drawn; an action a state does not allow never is.
import { OKABE_ITO } from "../colour.js";

// Frame indices of the last frame of each sweep, cached on the timeline while it grows.
function sweepFrames(timeline) {
  const c = timeline._sweeps || (timeline._sweeps = { n: 0, at: {} });
  for (; c.n < timeline.frames.length; c.n++) {
    const f = timeline.frames[c.n];
    if (f.kind === "sweep" || f.kind === "improvement") c.at[f.iteration] = c.n + 1;
  }
  return c.at;
}

export default function (env, st, opts, timeline) {
  const o = env.view_options || {};
  const colours = OKABE_ITO;
  const absorbing = new Set(env.absorbing || []);
  const states = [];
  for (let s = 0; s < env.states.length; s++) if (!absorbing.has(s)) states.push(s);
  const xOf = (s) => (typeof env.states[s] === "number" ? env.states[s] : s);
  const x = states.map(xOf);
  const actionValue = (a) => (o.action_numbers ? Number(env.actions[a]) : a);
  const data = [];
  // the chosen sweeps, up to the frame shown
  const at = sweepFrames(timeline), now = st.id || 0;
  (o.overlay || []).forEach((k, i) => {
    const n = at[k];
    if (!n || n > now || (st.iteration === k && n === now)) return;
    const v = timeline.stateAt(n).V;
    if (!v) return;
    data.push({ type: "scatter", mode: "lines", x, y: states.map((s) => v[s]), name: `sweep ${k}`,
                line: { width: 1.6, color: colours[(i + 1) % colours.length], dash: ["dot", "dash", "dashdot"][i % 3] },
                customdata: states, hovertemplate: `sweep ${k}: V(%{x}) = %{y:.4f}<extra></extra>` });
  });
  if (st.V) {
    const last = st.status ? `sweep ${st.iteration} (final)` : `sweep ${st.iteration || 0} (now)`;
    data.push({ type: "scatter", mode: "lines", x, y: states.map((s) => st.V[s]), name: last,
                line: { width: 2.6, color: colours[0] }, customdata: states,
                hovertemplate: "V(%{x}) = %{y:.4f}<extra></extra>" });
  }
  // every optimal action (the run's result), or while running every tied greedy one
  const key = o.optimal_actions || "optimal_actions";
  const optimal = st.results && st.results[key];
  const dx = [], dy = [], ds = [];
  states.forEach((s) => {
    const acts = optimal ? optimal[s] || [] : st.pi && st.pi[s]
      ? st.pi[s].map((p, a) => (p > 1e-9 ? a : -1)).filter((a) => a >= 0) : [];
    for (const a of acts) {
      if (env.allowed && !env.allowed[s][a]) continue;  // never draw a masked action
      dx.push(xOf(s)); dy.push(actionValue(a)); ds.push(s);
    }
  });
  if (dx.length) {
    data.push({ type: "scatter", mode: "markers", x: dx, y: dy, yaxis: "y2", customdata: ds,
                name: optimal ? "every optimal " + (o.action_title || "action").replace(/ \(.*\)$/, "")
                              : "tied greedy actions",
                marker: { size: 4, color: colours[1], line: { width: 0 } },
                hovertemplate: "%{x}: %{y}<extra>" + (optimal ? "optimal" : "tied") + "</extra>" });
  }
  // the policy: the most probable action per state (the first of tied ones), as steps
  if (st.pi) {
    const y = states.map((s) => {
      const row = st.pi[s]; if (!row) return null;
      let best = -1;
      row.forEach((p, a) => { if (p > 1e-9 && (best < 0 || p > row[best] + 1e-9)) best = a; });
      return best < 0 ? null : actionValue(best);
    });
    data.push({ type: "scatter", mode: "lines", line: { shape: "hvh", width: 2, color: "#000" }, x, y,
                yaxis: "y2", name: "greedy " + (o.action_title || "action"), customdata: states,
                hovertemplate: "%{x}: %{y}<extra>greedy</extra>" });
  }
  const box = opts.box || { width: 600, height: 520 };
  const small = opts.small;
  // a phone's box: room for the legend above and two panels tall enough for their titles
  const narrow = !small && box.width < 600, height = narrow ? Math.max(box.height || 0, 540) : box.height;
  const layout = {
    width: box.width || undefined, height: height || undefined, showlegend: !small,
    margin: { l: 56, r: 10, t: small ? 8 : narrow ? 84 : 30, b: narrow ? 52 : 44 }, font: { size: small ? 12 : 13 },
    legend: { orientation: "h", x: 0, y: 1.0, yanchor: "bottom", font: { size: 12 } },
    paper_bgcolor: "rgba(0,0,0,0)", plot_bgcolor: "rgba(0,0,0,0)", dragmode: false,
    xaxis: { title: { text: o.x_title || "state" }, anchor: "y2", zeroline: false,
             range: [x.reduce((a, b) => Math.min(a, b), Infinity) - 0.5, x.reduce((a, b) => Math.max(a, b), -Infinity) + 0.5] },
    yaxis: { domain: [0.46, 1], title: { text: o.value_title || "V" }, zeroline: false,
             range: timeline.hi > timeline.lo ? [Math.min(0, timeline.lo), timeline.hi * 1.04] : undefined },
    yaxis2: { domain: [0, 0.38], title: { text: o.action_title || "action" }, zeroline: false, rangemode: "tozero" },
  };
  return { data, layout, height };  // the page resizes the box when it differs
}
