// The world editor: paint the grid with the cell kinds its environment declares (the run's
// env.view_options.editor: the palette, the parameter holding the map, the per-column and the
// per-cell parameters, the kinds painted in pairs), a cell's own reward, per-column values,
// rows and columns added or removed within the cell limit, undo, redo and reset. Every edit is
// the run's parameters at once (whatif.js's Live: the URL, the form, a new answer); the world's
// problems (GET /api/worlds/problems) are marked on their cells and Run says why it cannot run.
// Keyboard: arrow keys move the cursor, a kind's key picks it, Enter or space paints, Ctrl+Z
// and Ctrl+Y undo and redo. Touch: a drag paints (the page does not scroll under it).
import { PROBLEM } from "./whatif.js";
import { esc, kindOf, localEnv, parseCells, parseColumns, partner, toolsHTML } from "./world.js";

const CURSOR = "#0072B2", OWN = "#009E73";

class Editor {
  constructor(el, lab, live, meta) {
    this.el = el; this.lab = lab; this.live = live; this.run = lab.run;
    this.box = el.querySelector("#world-editor");
    this.grid = this.run.gridEl;
    this.spec = meta.env.view_options.editor;
    this.env = meta.env;
    this.maxCells = Number(this.box.dataset.maxCells) || Infinity;
    const [rows, cols] = meta.env.shape, letters = this.spec.rows.join("").split("");
    const params = live.params;
    this.world = {
      rows: Array.from({ length: rows }, (_, r) => letters.slice(r * cols, (r + 1) * cols)),
      columns: this.spec.columns ? parseColumns(params.get(this.spec.columns) ?? this.spec.world[this.spec.columns], cols) : null,
      cells: this.spec.cells ? parseCells(params.get(this.spec.cells)) : {},
    };
    this.opening = this.copy();
    this.undos = []; this.redos = [];
    this.kind = this.spec.paint[0]; this.tool = "paint";
    this.cursor = [0, 0]; this.pending = null; this.down = false; this.problems = [];
    this.targets = new Map();  // a pair's source kind -> its target kind and characters
    for (const p of this.spec.pairs) this.targets.set(p.source, p);
    this.build();
  }
  // --- the world as data -----------------------------------------------------------------
  copy() { return JSON.parse(JSON.stringify(this.world)); }
  get shape() { return [this.world.rows.length, this.world.rows[0].length]; }
  // The parameters of the world edited: the map, the per-column and per-cell values, and the
  // values that made the opening world beside its map (the named world's own rewards) where
  // the run does not give them yet.
  changes() {
    const s = this.spec, out = { [s.map]: this.world.rows.map((r) => r.join("")).join("/") };
    for (const name of s.replaces) out[name] = null;
    for (const [name, v] of Object.entries(s.world || {})) {
      if (name === s.columns || this.live.params.has(name) || !this.hasField(name)) continue;
      out[name] = v;
    }
    if (s.columns) out[s.columns] = this.world.columns.some((x) => x) ? this.world.columns.join(",") : null;
    if (s.cells) {
      const text = Object.entries(this.world.cells).map(([rc, v]) => `${rc}:${v}`).join(";");
      out[s.cells] = text || null;
    }
    return out;
  }
  hasField(name) { return Boolean(this.live.form && this.live.form.elements.namedItem(name)); }
  // An edit: kept for undo (one per stroke), then the run's parameters and the preview.
  // A stroke (a drag, a click, a key) keeps the world before it; its first change files it.
  begin() { this.snap = this.copy(); }
  changed() {
    if (!this.snap) return;
    this.undos.push(this.snap); this.snap = null; this.redos = [];
    if (this.undos.length > 200) this.undos.shift();
  }
  commit(t0) {
    this.live.set(this.changes(), t0);  // first: it keeps the state before the drag
    this.preview();
    this.askProblems();
    this.refresh();
  }
  paintAt(r, c) {
    const [rows, cols] = this.shape;
    if (r < 0 || c < 0 || r >= rows || c >= cols) return false;
    const row = this.world.rows[r], old = row[c];
    if (this.tool === "reward") return this.rewardAt(r, c);
    let ch = this.kind.char;
    const pair = this.targets.get(this.kind.name);
    if (this.pending) { ch = this.pending; this.pending = null; }
    else if (pair) {  // a pair's source: the first free character, then its target is asked for
      const used = new Set(this.world.rows.flat());
      const free = [...pair.chars].find((x) => !used.has(x));
      if (!free) { this.say(`Every pair character (${pair.chars}) is in use: paint one over first.`); return false; }
      ch = free; this.pending = free.toLowerCase();
    }
    if (old === ch) return false;
    this.changed();
    const other = partner(this.spec, old);  // painting over one end of a pair clears the other end
    if (other) this.world.rows.forEach((rw) => rw.forEach((x, j) => { if (x === other) rw[j] = this.spec.paint[0].char; }));
    row[c] = ch;
    if (this.pending) this.say(`Now click (or press Enter on) the cell ${ch} leads to.`);
    return true;
  }
  rewardAt(r, c) {
    const input = this.box.querySelector("#editor-reward"), key = `${r},${c}`;
    this.selected = [r, c];
    this.changed();
    const v = input.value.trim();
    if (v === "") delete this.world.cells[key]; else if (Number.isFinite(Number(v))) this.world.cells[key] = Number(v);
    this.syncRewardSlider();
    return true;
  }
  resize(dr, dc) {
    const [rows, cols] = this.shape, R = rows + dr, C = cols + dc;
    if (R < 1 || C < 1 || R * C > this.maxCells) return;
    this.begin(); this.changed();
    const fill = this.spec.paint[0].char;
    const w = this.world;
    w.rows = Array.from({ length: R }, (_, r) => Array.from({ length: C }, (_, c) => (w.rows[r] && w.rows[r][c] !== undefined ? w.rows[r][c] : fill)));
    // a pair cut in half loses its other end too
    const chars = new Set(w.rows.flat());
    w.rows.forEach((rw) => rw.forEach((x, j) => { const o = partner(this.spec, x); if (o && !chars.has(o)) rw[j] = fill; }));
    if (w.columns) w.columns = Array.from({ length: C }, (_, c) => w.columns[c] || 0);
    for (const key of Object.keys(w.cells)) { const [r, c] = key.split(",").map(Number); if (r >= R || c >= C) delete w.cells[key]; }
    this.cursor = [Math.min(this.cursor[0], R - 1), Math.min(this.cursor[1], C - 1)];
    this.commit();
  }
  restore(world) { this.world = JSON.parse(JSON.stringify(world)); this.pending = null; this.commit(); }
  undo() { if (!this.undos.length) return; this.redos.push(this.copy()); this.restore(this.undos.pop()); }
  redo() { if (!this.redos.length) return; this.undos.push(this.copy()); this.restore(this.redos.pop()); }
  reset() { this.begin(); this.changed(); this.restore(this.opening); }
  // --- what the grid shows while editing ---------------------------------------------------
  // The edited world as its declaration draws it, before the server's answer (a world that
  // cannot run keeps no values: they were another world's).
  preview() {
    const env = localEnv(this.spec, this.env, this.world), same = String(env.shape) === String(this.env.shape) && this.run.shown;
    const note = this.problems.length ? `This world cannot run: ${this.problems.map((p) => p.message).join("; ")}` : "Editing the world…";
    const st = same && this.run.shown.st.V && !this.problems.length ? { V: this.run.shown.st.V, note } : { note };
    const V = (st.V || []).filter((v) => typeof v === "number");
    this.env = env;
    this.live.redraw({ env, st, timeline: { lo: V.length ? Math.min(...V) : 0, hi: V.length ? Math.max(...V) : 1 } });
  }
  editorMarks() {
    const [, cols] = this.shape, at = ([r, c]) => r * cols + c, out = [];
    const own = Object.keys(this.world.cells).map((k) => k.split(",").map(Number));
    if (own.length) out.push({ cells: own.map(at), color: OWN, width: 2, size: 0.7, text: own.map(([r, c]) => String(this.world.cells[`${r},${c}`])), label: "a cell's own reward" });
    const bad = this.problems.filter((p) => Array.isArray(p.cell)).map((p) => at(p.cell));
    if (bad.length) out.push({ cells: bad, color: PROBLEM, width: 4, size: 0.96, label: "a problem" });
    if (this.editing) out.push({ cells: [at(this.cursor)], color: CURSOR, width: 3, size: 0.8, label: "the cursor" });
    return out;
  }
  refresh() {
    this.live.marks.editor = this.editorMarks();
    this.live.redraw();
    const [rows, cols] = this.shape;
    const q = (sel) => this.box.querySelector(sel);
    q("[data-edit=undo]").disabled = !this.undos.length;
    q("[data-edit=redo]").disabled = !this.redos.length;
    q("[data-size=rows]").textContent = rows; q("[data-size=cols]").textContent = cols;
    q("[data-edit=row-add]").disabled = (rows + 1) * cols > this.maxCells;
    q("[data-edit=col-add]").disabled = rows * (cols + 1) > this.maxCells;
    q("[data-edit=row-remove]").disabled = rows <= 1;
    q("[data-edit=col-remove]").disabled = cols <= 1;
    this.columnInputs();
    this.describeCursor();
  }
  describeCursor() {
    const [r, c] = this.cursor, ch = this.world.rows[r][c], k = kindOf(this.spec, ch);
    const own = this.world.cells[`${r},${c}`];
    const status = this.box.querySelector("#editor-cursor");
    status.textContent = `Row ${r}, column ${c}: ${k ? k.legend || k.name : ch}${own !== undefined ? `, own reward ${own}` : ""}. ` +
      `Painting: ${this.tool === "reward" ? "a cell's own reward" : this.kind.legend || this.kind.name}.`;
  }
  say(text) { this.box.querySelector("#editor-note").textContent = text; }
  // --- problems ------------------------------------------------------------------------------
  askProblems() {
    clearTimeout(this.problemTimer);
    this.problemTimer = setTimeout(() => this.fetchProblems(), 250);
  }
  fetchProblems() {
    if (!this.envParams) { this.problemTimer = setTimeout(() => this.fetchProblems(), 200); return; }  // its names first
    if (this.problemCtl) this.problemCtl.abort();
    const ctl = this.problemCtl = new AbortController();
    const names = this.envParams;
    const q = new URLSearchParams([...this.live.params].filter(([k]) => k === "env" || names.has(k)));
    fetch("/api/worlds/problems?" + q, { signal: ctl.signal }).then((r) => {
      if (r.status === 404) return { problems: null };  // no such endpoint: the run's answer says
      return r.json().then((body) => (r.ok ? body : { problems: (body.detail || []).map(fromDetail) }));
    }).then((body) => {
      if (ctl !== this.problemCtl) return;
      const was = this.live.blocked;
      this.setProblems(body.problems || []);
      if (was && !this.problems.length) this.live.set({});  // it runs again: solve (or restart) it
    }).catch(() => {});
  }
  setProblems(list) {
    this.problems = list;
    this.live.blocked = list.length > 0;
    if (list.length) { this.live.result = null; this.preview(); }  // the last answer was another world's
    const ul = this.box.querySelector("#editor-problems"), blocked = document.getElementById("run-blocked");
    const button = document.getElementById("run-button");
    ul.innerHTML = list.map((p) => `<li>${Array.isArray(p.cell) ? `<b>row ${p.cell[0]}, column ${p.cell[1]}</b>: ` : ""}${esc(p.message)}</li>`).join("");
    ul.hidden = !list.length;
    if (button) {
      button.disabled = list.length > 0;
      if (list.length) button.setAttribute("aria-describedby", "run-blocked"); else button.removeAttribute("aria-describedby");
    }
    if (blocked) {
      blocked.hidden = !list.length;
      blocked.textContent = list.length ? `Run is off: ${list.map((p) => p.message).join("; ")}` : "";
    }
    this.refresh();
  }
  // --- the controls --------------------------------------------------------------------------
  build() {
    const { kinds, html } = toolsHTML(this.spec);
    this.box.innerHTML = html;
    this.kinds = kinds;
    this.box.querySelectorAll("input[name=editor-kind]").forEach((r) => r.addEventListener("change", () => this.pick(r.value)));
    const act = { undo: () => this.undo(), redo: () => this.redo(), reset: () => this.reset(),
                  "row-add": () => this.resize(1, 0), "row-remove": () => this.resize(-1, 0),
                  "col-add": () => this.resize(0, 1), "col-remove": () => this.resize(0, -1) };
    this.box.querySelectorAll("[data-edit]").forEach((b) => b.addEventListener("click", () => act[b.dataset.edit]()));
    const drag = this.box.querySelector("#editor-reward-drag");
    if (drag) {
      drag.addEventListener("pointerdown", () => this.begin());
      drag.addEventListener("keydown", (e) => { if (!e.repeat) this.begin(); });
      drag.addEventListener("input", (e) => {
        if (!this.selected) return;
        this.changed();
        this.world.cells[this.selected.join(",")] = Number(drag.value);
        this.box.querySelector("#editor-reward").value = drag.value;
        this.commit(e.timeStamp);
      });
    }
    this.bindGrid();
  }
  pick(value) {
    this.pending = null;
    if (value === "reward") this.tool = "reward";
    else { this.tool = "paint"; this.kind = this.kinds[Number(value)]; }
    const panel = this.box.querySelector(".editor-reward");
    if (panel) panel.hidden = this.tool !== "reward";
    const radio = this.box.querySelector(`input[name=editor-kind][value="${value}"]`);
    if (radio) radio.checked = true;
    this.describeCursor();
  }
  syncRewardSlider() {
    const drag = this.box.querySelector("#editor-reward-drag");
    if (!drag || !this.selected) return;
    const v = this.world.cells[this.selected.join(",")];
    drag.disabled = false;
    drag.value = v === undefined ? 0 : v;
    drag.setAttribute("aria-label", `the own reward of row ${this.selected[0]}, column ${this.selected[1]}`);
  }
  columnInputs() {
    const holder = this.box.querySelector(".columns-inputs");
    if (!holder) return;
    const cols = this.world.columns, rows = this.shape[0];
    if (holder.children.length !== cols.length) {
      holder.innerHTML = cols.map((v, c) => `<input type="number" step="1" min="${-(rows - 1)}" max="${rows - 1}" value="${v}" data-column="${c}" aria-label="${esc(this.spec.column_title)}, column ${c}">`).join("");
      holder.querySelectorAll("input").forEach((input) => input.addEventListener("change", () => {
        const v = Math.round(Number(input.value));
        if (!Number.isFinite(v)) return;
        this.begin(); this.changed(); this.world.columns[Number(input.dataset.column)] = v; this.commit();
      }));
    } else cols.forEach((v, c) => { const i = holder.children[c]; if (document.activeElement !== i) i.value = v; });
  }
  // --- the grid as the editor's surface ------------------------------------------------------
  cellAt(e) {  // the cell under a pointer, from the plot's own axes (plot.js)
    const p = this.grid._rlcPlot;
    if (!p || !p.A) return null;
    const box = p.svg.getBoundingClientRect();
    const c = Math.round(p.A.x.inv(e.clientX - box.left)), r = Math.round(p.A.ys.yaxis.inv(e.clientY - box.top));
    const [rows, cols] = this.shape;
    return r >= 0 && c >= 0 && r < rows && c < cols ? [r, c] : null;
  }
  bindGrid() {
    const g = this.grid;
    // the explain panel does not open while painting
    g.addEventListener("plot:click", (e) => { if (this.editing) e.stopImmediatePropagation(); }, true);
    g.addEventListener("pointerdown", (e) => {
      if (!this.editing) return;
      const cell = this.cellAt(e); if (!cell) return;
      e.preventDefault();
      g.focus({ preventScroll: true });
      this.down = true; this.begin();
      try { g.setPointerCapture(e.pointerId); } catch (err) { /* a synthetic event */ }
      this.cursor = cell;
      const pairing = this.pending || this.targets.has(this.kind.name);
      if (this.paintAt(cell[0], cell[1])) this.commit(e.timeStamp); else this.refresh();
      if (pairing || this.tool === "reward") this.down = false;  // one cell a click
    });
    g.addEventListener("pointermove", (e) => {
      if (!this.editing || !this.down) return;
      const cell = this.cellAt(e); if (!cell || (cell[0] === this.cursor[0] && cell[1] === this.cursor[1])) return;
      this.cursor = cell;
      if (this.paintAt(cell[0], cell[1])) this.commit(e.timeStamp); else this.refresh();
    });
    const up = () => { this.down = false; };
    g.addEventListener("pointerup", up); g.addEventListener("pointercancel", up);
    g.addEventListener("keydown", (e) => {
      if (!this.editing) return;
      const [rows, cols] = this.shape, [r, c] = this.cursor;
      const moves = { ArrowUp: [-1, 0], ArrowDown: [1, 0], ArrowLeft: [0, -1], ArrowRight: [0, 1] };
      let done = true;
      if (moves[e.key]) {
        const [dr, dc] = moves[e.key];
        this.cursor = [Math.max(0, Math.min(rows - 1, r + dr)), Math.max(0, Math.min(cols - 1, c + dc))];
        this.refresh();
      } else if (e.key === "Enter" || e.key === " ") {
        this.begin();
        if (this.paintAt(r, c)) this.commit(e.timeStamp); else this.refresh();
      } else if ((e.ctrlKey || e.metaKey) && e.key.toLowerCase() === "z") { if (e.shiftKey) this.redo(); else this.undo(); }
      else if ((e.ctrlKey || e.metaKey) && e.key.toLowerCase() === "y") this.redo();
      else if (e.key === "$" && this.spec.cells) this.pick("reward");
      else if (e.key.length === 1 && !e.ctrlKey && !e.metaKey && !e.altKey) {
        const i = this.kinds.findIndex((k) => k.char === e.key), j = i >= 0 ? i : this.kinds.findIndex((k) => k.char.toLowerCase() === e.key.toLowerCase());
        if (j >= 0) this.pick(String(j)); else done = false;
      } else done = false;
      if (done) { e.preventDefault(); e.stopPropagation(); }
    });
  }
  open(on) {
    this.editing = on;
    const g = this.grid;
    this.box.hidden = !on;
    g.classList.toggle("editing", on);
    if (on) {
      this.role = this.role || g.getAttribute("role");
      g.tabIndex = 0;
      g.setAttribute("role", "application");
      g.setAttribute("aria-roledescription", "world editor");
      g.setAttribute("aria-label", "the world: arrow keys move the cursor, a kind's key picks it, Enter paints");
      g.setAttribute("aria-describedby", "editor-cursor");
    } else {
      g.removeAttribute("tabindex"); g.removeAttribute("aria-roledescription"); g.removeAttribute("aria-describedby");
      g.setAttribute("role", this.role || "group"); g.setAttribute("aria-label", "the values and the policy");
    }
    this.live.fragment("edit", on);
    this.refresh();
  }
}

// The Edit button appears for a run whose environment declares how its world is edited.
function initEditor(el, lab, live) {
  const button = el.querySelector("[data-action=edit]"), box = el.querySelector("#world-editor");
  if (!button || !box) return;
  let editor = null;
  el.addEventListener("run:meta", (e) => {
    const meta = e.detail, spec = meta.env.view_options && meta.env.view_options.editor;
    if (editor || !spec || !meta.env.shape) return;
    editor = new Editor(el, lab, live, meta);
    fetch("/api/environments").then((r) => r.json()).then((list) => {
      const mine = list.find((x) => x.name === meta.spec.env);
      editor.envParams = new Set(mine ? mine.params.map((p) => p.name) : []);
    }).catch(() => {});
    el.addEventListener("lab:refused", (ev) => editor.setProblems(((ev.detail || {}).detail || []).map(fromDetail)));
    el.addEventListener("lab:solved", () => { if (editor.problems.length) editor.setProblems([]); });
    button.hidden = false;
    const open = (on) => { button.setAttribute("aria-pressed", String(on)); editor.open(on); };
    button.addEventListener("click", () => open(button.getAttribute("aria-pressed") !== "true"));
    if (new Set(window.location.hash.slice(1).split("+")).has("edit")) open(true);
  });
}
// A refused run's error entries (422 detail: loc names the parameter, msg, maybe cell) as problems.
function fromDetail(d) {
  return { parameter: Array.isArray(d.loc) ? d.loc[d.loc.length - 1] : null, cell: Array.isArray(d.cell) ? d.cell : null, message: d.msg || String(d) };
}

export { initEditor };
