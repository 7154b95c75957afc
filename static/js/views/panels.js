// The "panels" view: small grids side by side, one heatmap of V per panel with the policy as
// a letter per cell. The environment's view_options say everything: panel titles (panels),
// row and column tick labels (rows, columns), axis titles (row_title, column_title), which
// state is drawn in which cell (cells[s] = [panel, row, column] or null) and the letter of
// each action (marks: action label -> text). A run's page draws it
// when the run's env says view "panels".
import { colourOf, inkOn, valueScale } from "../colour.js";

function markOf(env, marks, pi) {  // the policy's letter: its action, or both on a tie
  if (!pi) return "";
  const top = Math.max(...pi);
  const best = pi.map((p, a) => (p >= top - 1e-9 && p > 0 ? a : -1)).filter((a) => a >= 0);
  return best.map((a) => marks[env.actions[a]] || env.actions[a]).join("/");
}

export default function (env, st, opts, timeline) {
  const o = env.view_options || {};
  const names = o.panels || [""], rows = o.rows || [], cols = o.columns || [];
  const cells = o.cells || [], marks = o.marks || {};
  const box = opts.box || { width: 600, height: 420 };
  const stacked = box.width < 640;  // a phone: one panel under the other
  const n = names.length;
  // stacked panels need 15 px a row and 56 px between two (the upper one's ticks, the lower
  // one's title): a box too short for them asks for the height they need
  const between = 56, height = Math.max(box.height || 0, stacked ? n * rows.length * 15 + (n - 1) * between + 90 : 0);
  const scale = valueScale(timeline.lo, timeline.hi);
  const data = [], layout = {
    width: box.width || undefined, height: height || undefined, showlegend: false,
    dragmode: false, paper_bgcolor: "rgba(0,0,0,0)", plot_bgcolor: "rgba(0,0,0,0)",
    margin: { l: 58, r: 8, t: 34, b: stacked ? 58 : 48 }, annotations: [],
    coloraxis: { colorscale: scale.scale, cmin: scale.cmin, cmax: scale.cmax, showscale: !opts.small,
                 colorbar: { thickness: 12, len: 0.9, tickfont: { size: 12 } } },
  };
  const gap = stacked ? between / Math.max(1, height - 82) : 0.08;  // room for the titles between panels
  const across = stacked ? 1 : n, down = stacked ? n : 1;
  const cellPx = Math.min((box.width - 80) / (cols.length * across), (height - 90) / (rows.length * down));
  const lettered = cellPx >= 14;  // letters only where they can be read (12 px at least)
  names.forEach((title, p) => {
    const z = rows.map(() => cols.map(() => null));
    const ids = rows.map(() => cols.map(() => null));
    const tx = [], ty = [], tt = [], tc = [];
    cells.forEach((cell, s) => {
      if (!cell || cell[0] !== p) return;
      const [, r, c] = cell, v = st.V ? st.V[s] : null;
      z[r][c] = v; ids[r][c] = s;
      const mark = markOf(env, marks, st.pi && st.pi[s]);
      if (mark && lettered) {
        tx.push(c); ty.push(r); tt.push(mark);
        tc.push(v === null || v === undefined ? "#000" : inkOn(colourOf(scale, v)));
      }
    });
    const ax = p === 0 ? "" : String(p + 1);
    const lo = p / n + (p ? gap / 2 : 0), hi = (p + 1) / n - (p < n - 1 ? gap / 2 : 0);
    const dom = [lo, hi];
    data.push({ type: "heatmap", z, customdata: ids, coloraxis: "coloraxis", xgap: 1, ygap: 1,
                xaxis: "x" + ax, yaxis: "y" + ax,
                hovertemplate: `${o.row_title || "row"} %{y}, ${o.column_title || "column"} %{x}` +
                               "<br>V = %{z:.4f}<extra></extra>" });
    data.push({ type: "scatter", mode: "text", x: tx, y: ty, text: tt, hoverinfo: "skip",
                xaxis: "x" + ax, yaxis: "y" + ax, textfont: { size: stacked ? 12 : 13, color: tc } });
    layout["xaxis" + ax] = { domain: stacked ? [0, 1] : dom, anchor: "y" + ax, tickvals: cols.map((_, i) => i),
                             ticktext: cols, showgrid: false, zeroline: false, fixedrange: true,
                             title: { text: !stacked || p === n - 1 ? o.column_title || "" : "", font: { size: 12 } } };
    layout["yaxis" + ax] = { domain: stacked ? [1 - hi, 1 - lo] : [0, 1], anchor: "x" + ax,
                             tickvals: rows.map((_, i) => i), ticktext: rows, autorange: "reversed",
                             showgrid: false, zeroline: false, fixedrange: true,
                             title: { text: o.row_title || "", font: { size: 12 } } };
    layout.annotations.push({ text: title, showarrow: false, font: { size: 14 },
                              xref: "x" + ax + " domain", yref: "y" + ax + " domain",
                              x: 0.5, y: 1, yanchor: "bottom" });
  });
  return { data, layout, height };  // the page resizes the box when it differs
}
