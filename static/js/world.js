// A grid world as the editor holds it (editor.js): rows of map characters, one number per
// column, the cells' own numbers; read from and written to the run's parameters, drawn from
// the environment's editing declaration (env.view_options.editor) before the server answers.
const esc = (s) => String(s).replace(/[&<>"]/g, (c) => ({ "&": "&amp;", "<": "&lt;", ">": "&gt;", '"': "&quot;" })[c]);

function parseColumns(text, cols) {  // "0,1,2" -> one whole number per column
  const xs = String(text || "").split(",").filter((x) => x.trim() !== "").map(Number);
  return Array.from({ length: cols }, (_, c) => (Number.isFinite(xs[c]) ? xs[c] : 0));
}
function parseCells(text) {  // "1,4:10;3,4:1" -> {"1,4": 10, "3,4": 1}
  const out = {};
  for (const part of String(text || "").split(";")) {
    const m = /^\s*(\d+)\s*,\s*(\d+)\s*:\s*(.+)$/.exec(part);
    if (m && Number.isFinite(Number(m[3]))) out[`${m[1]},${m[2]}`] = Number(m[3]);
  }
  return out;
}
function kindOf(spec, ch) {  // the declared kind a map character makes
  for (const k of spec.paint) if (k.char === ch) return k;
  for (const p of spec.pairs) {
    if (p.chars.includes(ch)) return spec.paint.find((k) => k.name === p.source);
    if (p.chars.toLowerCase().includes(ch)) return spec.paint.find((k) => k.name === p.target);
  }
  return null;
}
function partner(spec, ch) {  // the other cell character of a pair (A and a), or null
  for (const p of spec.pairs) {
    if (p.chars.includes(ch)) return ch.toLowerCase();
    if (p.chars.toLowerCase().includes(ch)) return ch.toUpperCase();
  }
  return null;
}
// The edited world drawn at once (the server's answer follows for a run that plans): the
// run's description with this world's shape, kinds and letters.
function localEnv(spec, env, world) {
  const rows = world.rows.length, cols = world.rows[0].length, flat = world.rows.flat();
  const kinds = flat.map((ch) => kindOf(spec, ch) || spec.paint[0]);
  const present = new Set(kinds.map((k) => k.name));
  const mark = (k, ch) => (k.letter || "").replace("{map}", ch).replace("{MAP}", ch.toUpperCase());
  const pushed = world.columns && world.columns.some((x) => x);
  return Object.assign({}, env, {
    shape: [rows, cols], cell_kinds: kinds.map((k) => k.name), cell_letters: flat,
    cell_marks: kinds.map((k, s) => mark(k, flat[s])), kinds: spec.paint.filter((k) => present.has(k.name)),
    absorbing: [], states: null, layout: Object.assign({}, env.layout, { shape: [rows, cols] }),
    column_labels: pushed ? world.columns.map(String) : null,
    // none of the run's own view options, which were its world's (numbers of its cells)
    view_options: Object.assign({ editor: spec }, pushed ? { column_title: spec.column_title } : {}),
  });
}
// The editor's controls: the palette (a pair's source stands for the pair), the tools.
function toolsHTML(spec) {
const s = spec, sources = new Set(s.pairs.map((p) => p.source)), targets = new Set(s.pairs.map((p) => p.target));
  const kinds = s.paint.filter((k) => !targets.has(k.name));
  const swatch = (k) => `<span class="kind-swatch role-${esc(k.role)}" aria-hidden="true">${esc(k.role === "block" ? "" : (k.letter || "").replace("{map}", (s.pairs.find((p) => p.source === k.name) || { chars: "?" }).chars[0]))}</span>`;
  const name = (k) => (sources.has(k.name) ? `${k.name.replace(/_/g, " ")} pair` : k.legend ? k.legend.replace(/\{\w+\}/g, "…") : k.name);
  return { kinds, html: `
    <ul id="editor-problems" class="editor-problems" aria-live="polite" aria-label="problems of this world" hidden></ul>
  <fieldset class="palette"><legend>Paint</legend>
      ${kinds.map((k, i) => `<label class="kind" title="key ${esc(k.char)}"><input type="radio" name="editor-kind" value="${i}"${i === 0 ? " checked" : ""}>${swatch(k)}<span>${esc(name(k))}</span> <kbd>${esc(k.char)}</kbd></label>`).join("")}
      ${s.cells ? `<label class="kind" title="key $"><input type="radio" name="editor-kind" value="reward"><span class="kind-swatch own" aria-hidden="true">r</span><span>own reward</span> <kbd>$</kbd></label>` : ""}
    </fieldset>
    ${s.cells ? `<div class="editor-reward" hidden><label for="editor-reward">reward of a clicked cell <small>(empty: the kind's own)</small></label>
      <input id="editor-reward" type="number" step="any" value="1">
      <label for="editor-reward-drag" class="sr-label">drag the selected cell's reward</label>
      <input id="editor-reward-drag" type="range" min="-10" max="10" step="0.1" value="1" disabled aria-label="the selected cell's own reward">
      <small class="help">${esc(s.cells_title)}</small></div>` : ""}
    <div class="editor-row" role="group" aria-label="size">
      <span>rows <b data-size="rows"></b></span>
      <button type="button" class="button small" data-edit="row-remove" aria-label="remove the last row">&minus;</button>
      <button type="button" class="button small" data-edit="row-add" aria-label="add a row">+</button>
      <span>columns <b data-size="cols"></b></span>
      <button type="button" class="button small" data-edit="col-remove" aria-label="remove the last column">&minus;</button>
      <button type="button" class="button small" data-edit="col-add" aria-label="add a column">+</button>
    </div>
    <div class="editor-row" role="group" aria-label="history">
      <button type="button" class="button small" data-edit="undo" title="Ctrl+Z">Undo</button>
      <button type="button" class="button small" data-edit="redo" title="Ctrl+Y">Redo</button>
      <button type="button" class="button small" data-edit="reset" title="back to the world this page opened with">Reset</button>
    </div>
    ${s.columns ? `<fieldset class="editor-columns"><legend>${esc(s.column_title)}, per column</legend><div class="columns-inputs"></div></fieldset>` : ""}
    <p id="editor-cursor" class="hint" aria-live="polite"></p>
    <p id="editor-note" class="hint" aria-live="polite">Click or drag on the grid to paint; on the grid, arrow keys move the cursor, a kind's key picks it and Enter paints.</p>
    <p class="hint editor-key"><span class="key-box cursor" aria-hidden="true"></span> the cursor · <span class="key-box problem" aria-hidden="true"></span> a problem's cell · <span class="key-box changed" aria-hidden="true"></span> greedy action changed by the last edit or drag${s.cells ? ' · <span class="key-box own" aria-hidden="true"></span> a cell\'s own reward' : ""}</p>
` };
}

export { esc, kindOf, localEnv, parseCells, parseColumns, partner, toolsHTML };
