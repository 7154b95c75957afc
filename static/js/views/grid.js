// The "grid" view: a heatmap of V with the policy's arrows (or Q triangles), the cells
// marked as the environment declares its cell kinds (env.kinds: letter, colour role, mark,
// legend; env.cell_marks: the letter of each cell), the agent and its last move.
import { DIVERGING, cellFormat, colourOf, inkOn, valueScale } from "../colour.js";
import { overlaid, overlayLegend } from "../overlays.js";

const DIRS = { up: [0, -1], right: [1, 0], down: [0, 1], left: [-1, 0] };
const TRIANGLES = { up: "triangle-up", right: "triangle-right", down: "triangle-down",
                    left: "triangle-left" };
// Cell kinds are told apart by shape and letter, not only by colour: a kind whose colour role
// is "block" fills its cell, a "mark" carries a symbol and a letter in the cell's top-left
// corner, a "plain" cell shows its value alone.
const ROLE_COLOURS = { block: "#3a3a3a", mark: "#111" };
const PLAIN = { role: "plain", values: true, arrows: true, legend: "" };
// Each cell's declared kind (env.kinds), found once per description.
const declared = new WeakMap();
function kindsOf(env) {
  let out = declared.get(env);
  if (!out) {
    const byName = new Map((env.kinds || []).map((k) => [k.name, k]));
    out = (env.cell_kinds || []).map((name) => byName.get(name) || PLAIN);
    declared.set(env, out);
  }
  return out;
}

function gridFigure(env, st, opts, timeline) {
  const [rows, cols] = env.shape;
  const kinds = kindsOf(env), at = (s) => kinds[s] || PLAIN;
  const marks = env.cell_marks || [];
  const absorbing = new Set(env.absorbing || []);
  const labels = env.actions;
  const big = rows * cols > 400;
  const scale = valueScale(timeline.lo, timeline.hi), num = cellFormat(scale);
  // black or white, whichever reads on cell s (none: the ink of a cell without a value)
  const inkAt = (s, none) => (st.V && st.V[s] !== null && st.V[s] !== undefined ? inkOn(colourOf(scale, st.V[s])) : none);
  const z = [];
  for (let r = 0; r < rows; r++) {
    const row = [];
    for (let c = 0; c < cols; c++) {
      const s = r * cols + c;
      row.push(at(s).role === "block" || !st.V ? null : st.V[s]);
    }
    z.push(row);
  }
  const small = opts.small;
  const box = opts.box || { width: small ? 260 : 600, height: small ? 260 : 520 };
  // every grid keeps room for its colour scale, whose numbers let two runs' V be compared
  const cell = Math.min((box.width - 70) / cols, (box.height - 12) / rows);  // px
  const fontSize = Math.max(12, Math.min(26, Math.round(cell / 3.4)));
  const over = overlaid(env, st, opts, timeline, cell);  // the overlays that are on (overlays.js)
  st = over.st;
  const data = [{ type: "heatmap", z, coloraxis: "coloraxis", xgap: 1, ygap: 1,
                  hovertemplate: "row %{y}, col %{x}<br>V = %{z:.4f}<extra></extra>" }, ...over.below];
  const showQ = opts.q && st.Q && !big;
  const numbers = opts.values && !showQ && !big && cell >= 36 && st.V;
  if (numbers) {  // in the lower part of the cell, black or white by the cell's colour
    const tx = [], ty = [], tt = [], tc = [];
    for (let s = 0; s < rows * cols; s++) {
      if (!at(s).values) continue;
      const v = st.V[s];
      if (v === null || v === undefined) continue;
      tx.push(s % cols); ty.push(Math.floor(s / cols) + 0.27);
      tt.push(num(v));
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
      if (absorbing.has(s) || !at(s).arrows || !st.pi[s]) continue;
      // a cell with a letter in its top left corner (S, A...): the arrows start lower right of it
      const marked = at(s).role === "mark", shift = marked ? 0.12 : 0;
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
      if (at(s).role === "block" || absorbing.has(s) || !st.Q[s]) continue;
      const r = Math.floor(s / cols), c = s % cols;
      const row = st.Q[s], best = Math.max(...row.filter((x) => x !== null));
      row.forEach((q, a) => {
        const d = DIRS[labels[a]]; if (!d || q === null) return;
        // inside the cell, outline and all (a canvas then repaints a changed cell alone)
        qx.push(c + d[0] * 0.25); qy.push(r + d[1] * 0.25); qc.push(q); qs.push(TRIANGLES[labels[a]]);
        ql.push(q === best ? "#000" : "#777"); lw.push(q === best ? 2.5 : 0.5);
        if (cell >= 90) { tx.push(c + d[0] * 0.25); ty.push(r + d[1] * 0.25); qt.push(num(q)); tcol.push(inkOn(colourOf(scale, q))); }
      });
    }
    data.push({ type: "scatter", mode: "markers", x: qx, y: qy,
                marker: { symbol: qs, size: Math.max(8, cell * 0.32), color: qc, coloraxis: "coloraxis",
                          line: { color: ql, width: lw } },
                hovertemplate: "Q = %{marker.color:.4f}<extra></extra>" });
    if (qt.length) data.push({ type: "scatter", mode: "text", x: tx, y: ty, text: qt, hoverinfo: "skip",
                               textfont: { size: 12, color: tcol } });
  }
  // the book's numbers of the cells, where it numbers them (view_options.cell_numbers)
  const numbered = (env.view_options || {}).cell_numbers;
  if (numbered && cell >= 30) {
    const nx = [], ny = [], nt = [], nc = [];
    numbered.forEach((t, s) => { if (t) { nx.push(s % cols - 0.36); ny.push(Math.floor(s / cols) - 0.34); nt.push(t); nc.push(inkAt(s, "#111")); } });
    data.push({ type: "scatter", mode: "text", x: nx, y: ny, text: nt, hoverinfo: "skip", textposition: "middle right",
                textfont: { size: Math.max(12, Math.round(fontSize * 0.55)), color: nc } });
  }
  // cell kinds
  const kx = [], ky = [], kt = [], ksym = [], kcol = [], ksize = [], kink = [];
  for (let s = 0; s < rows * cols; s++) {
    const kind = at(s);
    if (kind.role === "plain") continue;
    const r = Math.floor(s / cols), c = s % cols;
    if (kind.role === "block") {
      kx.push(c); ky.push(r); kt.push(""); kink.push("#111"); ksym.push(kind.symbol); kcol.push(ROLE_COLOURS.block); ksize.push(cell * 0.9);
    } else {
      const text = marks[s] || "";
      // black or white by the cell's colour, like the cell's number (a start on a dark value)
      const ink = inkAt(s, "#111");
      // a small cell (a phone) keeps its letter alone, in its corner: symbol and letter crowded it
      const tight = cell < 36 && text;
      kx.push(c - (tight ? 0.3 : 0.34)); ky.push(r - (tight ? 0.28 : 0.34)); kt.push(cell < 16 ? "" : text); kink.push(ink);
      ksym.push(kind.symbol); kcol.push(ink === "#fff" ? "#fff" : ROLE_COLOURS.mark);
      ksize.push(tight ? 0.01 : Math.min(16, Math.max(Math.min(6, cell * 0.5), cell * 0.16)));
    }
  }
  data.push({ type: "scatter", mode: "markers+text", x: kx, y: ky, text: kt, hoverinfo: "skip",
              textposition: cell < 36 ? "middle center" : "middle right", textfont: { size: Math.max(12, fontSize * 0.6), color: kink },
              marker: { symbol: ksym, color: kcol, size: ksize, line: { width: 1.5, color: kcol } } });
  data.push(...over.above);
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
  // cells marked by the page (opts.marks: [{cells, color, width, size, text?}]): the editor's
  // cursor and problems, the cells a what-if changed
  for (const m of opts.marks || []) {
    if (!m.cells.length) continue;
    const x = m.cells.map((s) => s % cols), y = m.cells.map((s) => Math.floor(s / cols));
    data.push({ type: "scatter", mode: "markers", x, y, hoverinfo: "skip",
                marker: { symbol: "square-open", size: cell * (m.size || 0.95), color: m.color, line: { width: m.width || 3 } } });
    if (m.text) data.push({ type: "scatter", mode: "text", x: x.map((v) => v + 0.2), y: y.map((v) => v - 0.3), text: m.text,
                            hoverinfo: "skip", textfont: { size: Math.max(12, fontSize * 0.6), color: m.color } });
  }
  const columnLabels = env.column_labels;
  const stateLabels = rows === 1 && env.states && env.states.every((x) => typeof x === "string") ? env.states : null;
  const ticks = columnLabels || stateLabels, columnTitle = columnLabels && (env.view_options || {}).column_title;
  const layout = { width: box.width || undefined, height: box.height || undefined,
                   margin: { l: 6, r: 6, t: small ? 30 : 34, b: ticks ? (columnTitle ? 54 : 34) : 6 }, showlegend: false, dragmode: false,
                   paper_bgcolor: "rgba(0,0,0,0)", plot_bgcolor: "rgba(0,0,0,0)",
                   coloraxis: { colorscale: scale.scale, cmin: scale.cmin, cmax: scale.cmax,
                                colorbar: { thickness: 12, len: 0.9, tickfont: { size: 12 }, tickformat: ",.3~r" }, showscale: true },
                   xaxis: ticks
                     ? { range: [-0.5, cols - 0.5], constrain: "domain", showgrid: false, zeroline: false,
                         tickvals: ticks.map((_, i) => i), ticktext: ticks,
                         ticks: "", side: "bottom", tickfont: { size: Math.max(12, fontSize * 0.8) },
                         title: columnTitle ? { text: columnTitle, font: { size: 13 } } : undefined }
                     : { visible: false, range: [-0.5, cols - 0.5], constrain: "domain" },
                   yaxis: { visible: false, range: [rows - 0.5, -0.5], scaleanchor: "x", constrain: "domain" } };
  return { data, layout };
}

// What the grid shows, in words: the value's colour, the arrows, each declared kind its cells
// have (a block as a filled square, the others by their letters; a kind's legend may name
// another kind's letters as {name}), the agent or the states just updated.
function legend(env, st, timeline, opts) {
  if (!env.shape) return null;
  const scale = valueScale(timeline.lo, timeline.hi);
  const names = env.cell_kinds || [], marks = env.cell_marks || [];
  const letters = (name) => [...new Set(names.map((k, s) => (k === name ? marks[s] : null)).filter(Boolean))].sort().join(", ");
  const stops = scale.scale.map(([t, c]) => `${c} ${Math.round(t * 100)}%`).join(", ");
  const items = [`<span class="swatch" aria-hidden="true" style="background: linear-gradient(90deg, ${stops})"></span>` +
                 "colour: the value V(s)" + (scale.scale === DIVERGING ? ", red below 0, blue above" : "")];
  items.push('<b aria-hidden="true">→</b> arrows: the policy, longer where an action is more likely');
  for (const kind of env.kinds || []) {
    if (!kind.legend) continue;
    const said = kind.legend.replace(/\{(\w+)\}/g, (_, name) => `<b>${letters(name)}</b>`);
    items.push(`<b>${kind.role === "block" ? "■" : letters(kind.name)}</b> ${said}`);
  }
  items.push(...overlayLegend(env, st, opts));
  if (st && st.tr && st.tr.s !== undefined) items.push('<span class="agent" aria-hidden="true"></span>the agent and its last move');
  else if (st && st.updated && st.updated.length) items.push('<span class="updated" aria-hidden="true"></span>the states just updated');
  return items.map((x) => `<li>${x}</li>`).join("");
}

export { gridFigure as default, legend };
