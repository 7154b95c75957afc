// The "policy_panels" view: a state that is a pair (row, column) drawn as small grids side by
// side: one panel per policy of the run so far (the first one, then each improvement's, then
// the current one), numbers of the chosen action on a diverging scale, and V as a heatmap.
// view_options: rows, cols (state s = row * cols + col, row 0 at the bottom), row_title,
// col_title, action_title, action_numbers (the action labels are numbers), history (one
// panel per improvement). A wide screen shows every panel; a phone one policy at a time (the
// one at the frame shown: the timeline steps through them) above V.
// A run's page draws it when the run's env says view "policy_panels".
import { colourAt } from "../plot-basics.js";
import { inkOn, valueScale } from "../colour.js";
// ColorBrewer PuOr (colour-blind safe): negative actions orange, positive purple
const ACTIONS = [[0, "#b35806"], [0.17, "#f1a340"], [0.33, "#fee0b6"], [0.5, "#f7f7f7"],
                 [0.67, "#d8daeb"], [0.83, "#998ec3"], [1, "#542788"]];

// Frames where a policy was set: the first with pi, and every improvement (cached).
function policyFrames(timeline) {
  const c = timeline._policies || (timeline._policies = { n: 0, at: [] });
  for (; c.n < timeline.frames.length; c.n++) {
    const f = timeline.frames[c.n];
    if ((!c.at.length && (f.pi || f.dpi)) || f.kind === "improvement") c.at.push(c.n + 1);
  }
  return c.at;
}

const SUB = "\u2080\u2081\u2082\u2083\u2084\u2085\u2086\u2087\u2088\u2089";
const pi = (k) => "\u03c0" + String(k).split("").map((d) => SUB[Number(d)]).join("");  // π₄
function spanOf(env) {
  const o = env.view_options || {};
  const num = (a) => (o.action_numbers ? Number(env.actions[a]) : a);
  return env.actions.reduce((m, _, a) => Math.max(m, Math.abs(num(a))), 0) || 1;
}
function chosen(env, row, s) {  // the most probable allowed action (the first of ties)
  if (!row) return null;
  let best = -1;
  row.forEach((p, a) => {
    if (env.allowed && !env.allowed[s][a]) return;  // never a masked action
    if (p > 1e-9 && (best < 0 || p > row[best] + 1e-9)) best = a;
  });
  return best;
}

// The policies so far, as the action number per state: π₀, then each improvement's that
// changed it, then the one at the frame shown.
function policiesAt(env, st, timeline) {
  const o = env.view_options || {};
  const rows = o.rows, cols = o.cols;
  const num = (a) => (o.action_numbers ? Number(env.actions[a]) : a);
  const same = (p, q) => p.length === q.length && p.every((x, i) => x === q[i]);
  const policies = [];
  const add = (pi, title) => {
    if (!pi) return;
    const acts = Array.from({ length: rows * cols }, (_, s) => {
      const a = chosen(env, pi[s], s); return a === null || a < 0 ? null : num(a);
    });
    if (policies.length && same(policies[policies.length - 1].acts, acts)) return;
    policies.push({ acts, title });
  };
  const now = st.id || 0;
  if (o.history) {
    policyFrames(timeline).filter((n) => n <= now).forEach((n) => {
      add(timeline.stateAt(n).pi, pi(policies.length));
    });
  }
  add(st.pi, pi(policies.length));
  return policies;
}

export default function (env, st, opts, timeline) {
  const o = env.view_options || {};
  const rows = o.rows, cols = o.cols;
  const span = spanOf(env);
  const policies = policiesAt(env, st, timeline);
  const box = opts.box || { width: 600, height: 520 };
  const phone = opts.small || box.width < 560;
  const shown = phone ? policies.slice(-1) : policies;
  const panels = shown.map((p) => ({ kind: "policy", ...p }));
  if (st.V) panels.push({ kind: "value", title: st.status ? `v of ${policies.length ? policies[policies.length - 1].title : "\u03c0"}` : "V (now)" });
  const ncols = phone ? 1 : Math.max(1, Math.min(panels.length, Math.floor(box.width / 240)));
  const nrows = Math.ceil(panels.length / ncols);
  const pw = (box.width - 40) / ncols;  // px per panel
  const ph = pw - 6;  // square panels (cells) plus the title
  const height = Math.round(nrows * (ph + 34) + 46);
  const cell = (pw - 40) / cols;
  const layout = { width: box.width || undefined, height, showlegend: false, dragmode: false,
                   margin: { l: 30, r: 10, t: 10, b: 36 }, font: { size: 12 },  // l: the row title clear of 12 px ticks
                   paper_bgcolor: "rgba(0,0,0,0)", plot_bgcolor: "rgba(0,0,0,0)", annotations: [] };
  const data = [];
  const scale = valueScale(timeline.lo, timeline.hi);
  const customdata = Array.from({ length: rows }, (_, r) => Array.from({ length: cols }, (_, c) => r * cols + c));
  panels.forEach((p, i) => {
    const pr = Math.floor(i / ncols), pc = i % ncols, k = i === 0 ? "" : String(i + 1);
    const x0 = pc / ncols + 0.07 / ncols, x1 = (pc + 1) / ncols - 0.03 / ncols;
    const top = 1 - pr / nrows, bottom = 1 - (pr + 1) / nrows;
    const y1 = top - 30 / height, y0 = bottom + 18 / height;
    layout["xaxis" + k] = { domain: [x0, x1], anchor: "y" + k, range: [-0.5, cols - 0.5], showgrid: false,
                            zeroline: false, tickfont: { size: 12 }, dtick: 5, constrain: "domain",
                            title: pr === nrows - 1 && pc === 0 ? { text: o.col_title || "column", font: { size: 12 } } : undefined };
    layout["yaxis" + k] = { domain: [y0, y1], anchor: "x" + k, range: [-0.5, rows - 0.5], showgrid: false,
                            zeroline: false, tickfont: { size: 12 }, dtick: 5, scaleanchor: "x" + k, constrain: "domain",
                            title: pc === 0 ? { text: o.row_title || "row", font: { size: 12 } } : undefined };
    layout.annotations.push({ text: p.title, xref: "paper", yref: "paper", x: (x0 + x1) / 2, y: top - 4 / height,
                              yanchor: "top", showarrow: false, font: { size: 14 } });
    const z = [], hover = [];
    for (let r = 0; r < rows; r++) {
      const line = [];
      for (let c = 0; c < cols; c++) {
        const s = r * cols + c;
        line.push(p.kind === "policy" ? p.acts[s] : st.V[s]);
      }
      z.push(line); hover.push(null);
    }
    const trace = { type: "heatmap", z, xaxis: "x" + k, yaxis: "y" + k, xgap: 1, ygap: 1, customdata };
    if (p.kind === "policy") {
      Object.assign(trace, { colorscale: ACTIONS, zmin: -span, zmax: span, showscale: false,
                             hovertemplate: `${o.row_title || "row"} %{y}, ${o.col_title || "column"} %{x}<br>${o.action_title || "action"}: %{z}<extra>${p.title}</extra>` });
      // the numbers only where they can be read (12 px at least)
      if (cell >= 14) Object.assign(trace, { texttemplate: "%{z}", textfont: { size: Math.max(12, Math.min(14, cell * 0.6)) } });
    } else {
      Object.assign(trace, { colorscale: scale.scale, zmin: scale.cmin, zmax: scale.cmax, showscale: true,
                             colorbar: { thickness: 10, len: (y1 - y0) * 0.9, y: (y0 + y1) / 2, x: x1 + 0.005, tickfont: { size: 12 } },
                             hovertemplate: `${o.row_title || "row"} %{y}, ${o.col_title || "column"} %{x}<br>V = %{z:.2f}<extra></extra>` });
    }
    data.push(trace);
  });
  return { data, layout, height };
}

// The key of the policy panels' colours: one swatch per action, as the book labels its
// regions (5 ... −4), and what the numbers are (view_options.action_title).
export function legend(env) {
  const o = env.view_options || {};
  const num = (a) => (o.action_numbers ? Number(env.actions[a]) : a), span = spanOf(env);
  const order = env.actions.map((_, a) => a).sort((a, b) => num(b) - num(a));
  const swatches = order.map((a) => {
    const c = colourAt(ACTIONS, (num(a) + span) / (2 * span)).map(Math.round);
    const label = String(env.actions[a]).replace("-", "\u2212");
    return `<span class="key-swatch" style="background: rgb(${c.join(",")}); color: ${inkOn(c)}">${label}</span>`;
  }).join("");
  return `<li><span class="key" role="img" aria-label="colours of the actions, ${order.map((a) => env.actions[a]).join(", ")}">${swatches}</span>` +
         ` ${o.action_title || "action"} (negative: the other way)</li>` +
         "<li>one panel per policy: \u03c0\u2080, then one after each improvement</li>";
}

// What the counter says: the policy shown (how many improvements so far), then the sweep.
export function counter(env, st, timeline) {
  if (!(env.view_options || {}).history) return null;
  const k = policiesAt(env, st, timeline).length - 1;
  return k >= 0 ? `${pi(k)}: ${k} improvement${k === 1 ? "" : "s"}` : null;
}
