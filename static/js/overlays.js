// The overlays a run's frames may carry, drawn over a grid on request (its algorithm declares
// them; the lab shows one toggle each): how often each action was taken and the moves of the
// episode shown (visits), each state's last error |δ| (td_error), the greedy policy of an
// evaluation's values (greedy), the path the greedy policy takes from the start (rollout).
// Each toggle's state lives in the URL fragment (#visits+td_error), as the Q triangles' does,
// and carries data-overlay so a class relays it. The timeline's marks (the book's moments a
// lesson declares) are here too. No environment or algorithm is named: only frame fields.
import { thousands } from "./curves.js";
import { fmt } from "./plot-basics.js";

const DIRS = { up: [0, -1], right: [1, 0], down: [0, 1], left: [-1, 0] };
// Okabe-Ito: the visits orange, the episode's moves blue, the errors reddish purple, the
// roll-out bluish green
const VISITS = [230, 159, 0], MOVES = "#0072B2", ERROR = [204, 121, 167], ROLLOUT = "#009E73";
const rgba = ([r, g, b], a) => `rgba(${r},${g},${b},${a.toFixed(2)})`;
const cellOf = (s, cols) => [s % cols, Math.floor(s / cols)];

// The roll-out travels on a planning run's result; its frames carry it whole or in results.
function rolloutOf(st) { return st.rollout || (st.results && st.results.rollout) || null; }
function has(st, name) {
  if (name === "rollout") return Boolean(rolloutOf(st));
  return Boolean(st && st[name]);
}
function maxOf(list) { let m = 0; for (const x of list) if (x > m) m = x; return m; }

// A translucent square per cell, darker where value/max is larger (the heat of one overlay);
// as an outline, thicker where it is larger (readable over the values' own colours).
function heat(values, cols, cell, colour, outline) {
  const top = maxOf(values), x = [], y = [], c = [], w = [];
  if (!(top > 0)) return null;
  values.forEach((v, s) => {
    if (!(v > 0)) return;
    const [cx, cy] = cellOf(s, cols), k = Math.sqrt(v / top);
    x.push(cx); y.push(cy); c.push(rgba(colour, outline ? 0.35 + 0.65 * k : 0.12 + 0.6 * k));
    w.push(Math.max(1, k * Math.min(10, cell / 9)));
  });
  const marker = outline ? { symbol: "square-open", size: cell * 0.84, color: c, line: { color: c, width: w } }
    : { symbol: "square", size: cell * 0.92, color: c };
  return { type: "scatter", mode: "markers", x, y, hoverinfo: "skip", marker };
}

// The moves of the episode shown: step by step, its path so far (each step's transition, from
// the frames of this episode); frame by frame, each action taken since the previous frame as
// a stroke from its cell towards the action's direction, thicker the more often.
function moves(env, st, timeline, cell) {
  const [, cols] = env.shape, labels = env.actions, out = [];
  if (st.kind === "step" && timeline && timeline.frames) {
    const pts = [];
    for (let i = st.id - 1; i >= 0; i--) {
      const f = timeline.frames[i];
      if (!f || f.iteration !== st.iteration || f.kind !== "step") break;
      if (f.tr && f.tr.s_next !== undefined) pts.push(f.tr);
    }
    pts.reverse();
    if (!pts.length) return out;
    // a step to a neighbouring cell is a stroke; a jump elsewhere (back to the start) dashed
    const x = [], y = [], jx = [], jy = [];
    for (const tr of pts) {
      const [ax, ay] = cellOf(tr.s, cols), [bx, by] = cellOf(tr.s_next, cols);
      const near = Math.abs(ax - bx) + Math.abs(ay - by) <= 1;
      (near ? x : jx).push(ax, bx, null); (near ? y : jy).push(ay, by, null);
    }
    const width = Math.max(2, Math.min(6, cell / 16));
    out.push({ type: "scatter", mode: "lines", x, y, hoverinfo: "skip", opacity: 0.8,
               line: { color: MOVES, width } });
    if (jx.length) out.push({ type: "scatter", mode: "lines", x: jx, y: jy, hoverinfo: "skip", opacity: 0.6,
                              line: { color: MOVES, width: Math.max(1, width / 2), dash: "dash" } });
    return out;
  }
  const now = st.visits, was = st.before && st.before.visits;
  if (!now || !was) return out;
  const x = [], y = [], size = [];
  now.forEach((row, s) => {
    const old = was[s] || [];
    row.forEach((n, a) => {
      const d = n - (old[a] || 0), dir = DIRS[labels[a]];
      if (!(d > 0) || !dir) return;
      const [cx, cy] = cellOf(s, cols);
      x.push(cx, cx + dir[0] * 0.42, null); y.push(cy, cy + dir[1] * 0.42, null);
      size.push(0, Math.max(6, Math.min(16, cell / 6)), 0);
    });
  });
  if (x.length) {
    out.push({ type: "scatter", mode: "lines+markers", x, y, hoverinfo: "skip", opacity: 0.85,
               line: { color: MOVES, width: Math.max(2, Math.min(5, cell / 18)) },
               marker: { symbol: "arrow", angleref: "previous", size, color: MOVES } });
  }
  return out;
}

// Each cell's visits as a number in its lower right corner, where there is room.
function counts(visits, cols, cell) {
  if (cell < 40) return null;
  const x = [], y = [], t = [];
  visits.forEach((row, s) => {
    const n = row.reduce((a, b) => a + b, 0);
    if (!n) return;
    const [cx, cy] = cellOf(s, cols);
    x.push(cx + 0.3); y.push(cy - 0.36); t.push(thousands(n));
  });
  return { type: "scatter", mode: "text", x, y, text: t, hoverinfo: "skip",
           textfont: { size: Math.max(10, Math.min(14, Math.round(cell / 6))), color: "#000" } };
}

function rolloutPath(path, cols, cell) {
  const x = [], y = [];
  for (const s of path) { const [cx, cy] = cellOf(s, cols); x.push(cx); y.push(cy); }
  return { type: "scatter", mode: "lines+markers", x, y, hoverinfo: "skip",
           line: { color: ROLLOUT, width: Math.max(3, Math.min(8, cell / 10)) },
           marker: { symbol: "circle", size: Math.max(6, cell * 0.14), color: ROLLOUT } };
}

// What the grid draws for the overlays that are on (opts.overlays: their names): the state to
// draw (an evaluation's greedy policy in place of the policy evaluated), traces below the
// arrows (heats) and above them (paths, counts).
function overlaid(env, st, opts, timeline, cell) {
  const on = new Set((opts && opts.overlays) || []), below = [], above = [];
  if (!env.shape || !st) return { st, below, above };
  const [, cols] = env.shape;
  if (on.has("greedy") && st.greedy) st = Object.assign({}, st, { pi: st.greedy });
  if (on.has("td_error") && st.td_error) {
    const t = heat(st.td_error, cols, cell, ERROR, true);
    if (t) below.push(t);
  }
  if (on.has("visits") && st.visits) {
    const t = heat(st.visits.map((row) => row.reduce((a, b) => a + b, 0)), cols, cell, VISITS);
    if (t) below.push(t);
    above.push(...moves(env, st, timeline, cell));
    const c = counts(st.visits, cols, cell);
    if (c) above.push(c);
  }
  const roll = on.has("rollout") && rolloutOf(st);
  if (roll && roll.path && roll.path.length) above.push(rolloutPath(roll.path, cols, cell));
  return { st, below, above };
}

const stateName = (env, s) => {
  const x = env.states && env.states[s];
  return Array.isArray(x) ? `(${x.join(", ")})` : String(x === undefined ? s : x);
};
const swatch = (colour) => `<span class="swatch" aria-hidden="true" style="background: ${colour}; width: 1em"></span>`;

// The legend's lines for the overlays that are on.
function overlayLegend(env, st, opts) {
  const on = new Set((opts && opts.overlays) || []), items = [];
  if (!st) return items;
  if (on.has("greedy") && st.greedy) items.push('<b aria-hidden="true">→</b> greedy policy: the arrows act greedily on these values (ties as several arrows), not the policy evaluated');
  if (on.has("visits") && st.visits) {
    const total = st.visits.reduce((a, row) => a + row.reduce((x, y) => x + y, 0), 0);
    const path = st.kind === "step" ? "the blue line: this episode's path so far (dashed: a jump back to the start)" : "blue strokes: the actions taken since the previous frame (the episode shown)";
    items.push(`${swatch(rgba(VISITS, 0.7))}visits: darker where the agent has been more often (${thousands(total)} steps in all; the small number: a cell's visits); ${path}`);
  }
  if (on.has("td_error") && st.td_error) {
    const top = maxOf(st.td_error);
    items.push(`<span class="swatch" aria-hidden="true" style="border: 3px solid ${rgba(ERROR, 1)}; width: 1em"></span>|δ|: a thicker, darker frame where a state's last |δ| was larger (largest now ${fmt(top, 3)}): where learning still happens`);
  }
  const roll = on.has("rollout") && rolloutOf(st);
  if (roll) {
    const reach = (roll.reach || []).map(([s, p]) => `${stateName(env, s)} with probability ${Number(p).toPrecision(3)}`).join(", ");
    const steps = roll.expected_steps === null || roll.expected_steps === undefined ? "" : `, ${fmt(roll.expected_steps, 3)} steps expected`;
    items.push(`${swatch(ROLLOUT)}greedy roll-out: the path from the start${reach ? "; it ends in " + reach : ""}${steps}${roll.note ? " (" + roll.note + ")" : ""}`);
  }
  return items;
}

// --- the toggles ----------------------------------------------------------------------------
// Each toggle (input[data-overlay]) is on when the URL fragment names it and writes it there
// when changed (other flags, #play or #live, are kept). Values and Q triangles share the cells'
// room: while Q is ticked the values box is unticked and disabled, and comes back as it was.
// An overlay's toggle appears once a frame carries its table (a run of many runs carries none).
function initOverlays(el, run) {
  const toggles = [...el.querySelectorAll("input[data-overlay]")];
  const byName = new Map(toggles.map((t) => [t.dataset.overlay, t]));
  const values = byName.get("values"), q = byName.get("q");
  const flags = new Set(window.location.hash.slice(1).split("+").filter(Boolean));
  for (const [name, t] of byName) if (name !== "values" && flags.has(name)) t.checked = true;
  let kept = values ? values.checked : false;
  function share() {
    if (!values || !q) return;
    if (q.checked && !values.disabled) { kept = values.checked; values.checked = false; values.disabled = true; }
    else if (!q.checked && values.disabled) { values.disabled = false; values.checked = kept; }
    values.title = q.checked ? "the Q triangles take the numbers' place" : "";
  }
  function writeHash() {
    const names = new Set(byName.keys());
    const keep = [...flags].filter((f) => !names.has(f));
    const on = toggles.filter((t) => t.checked && t.dataset.overlay !== "values").map((t) => t.dataset.overlay);
    const hash = [...keep, ...on].join("+");
    history.replaceState(null, "", window.location.pathname + window.location.search + (hash ? "#" + hash : ""));
  }
  share();
  toggles.forEach((t) => t.addEventListener("change", () => { share(); writeHash(); }));
  el.addEventListener("lab:seek", () => share());  // a class's overlays set the boxes
  const hidden = [...el.querySelectorAll("[data-overlay-toggle]")];
  const carries = (f, name) => f && (f[name] || f["d" + name] || (f.results && f.results[name]));
  let looked = 0;  // frames looked at (parsed ones, as run.js parses them, and the newest)
  el.addEventListener("run:changed", () => {
    if (!hidden.length) return;
    const frames = run.timeline.frames, newest = run.timeline.newest();
    for (let i = hidden.length - 1; i >= 0; i--) {
      const name = hidden[i].querySelector("input[data-overlay]").dataset.overlay;
      let found = carries(newest, name);
      for (let k = looked; !found && k < frames.length; k++) found = carries(frames[k], name);
      if (found) { hidden[i].classList.remove("pending"); hidden.splice(i, 1); }
    }
    looked = frames.length;
  });
  initMarks(el, run);
}

// --- the timeline's marks -------------------------------------------------------------------
// A lesson's moments (data-marks: [{label, iteration}], iteration null: the run's end), each a
// button that moves the timeline to the last frame of that iteration, and a tick on the scrub.
function initMarks(el, run) {
  const box = el.querySelector("#timeline-marks"), scrub = el.querySelector("#scrub");
  if (!box || !scrub) return;
  const marks = JSON.parse(box.dataset.marks || "[]");
  const list = document.createElement("datalist");
  list.id = "scrub-marks"; box.appendChild(list); scrub.setAttribute("list", list.id);
  const buttons = marks.map((m) => {
    const b = document.createElement("button");
    b.type = "button"; b.className = "button mark"; b.textContent = m.label; b.disabled = true;
    b.addEventListener("click", () => {
      if (!b.dataset.frame) return;
      scrub.value = b.dataset.frame;
      scrub.dispatchEvent(new Event("input", { bubbles: true }));  // as if the scrub moved
    });
    box.appendChild(b);
    return b;
  });
  const last = new Map();  // iteration -> its last frame (1-based)
  let seen = 0;
  el.addEventListener("run:changed", () => {
    const t = run.timeline;  // the frames parsed so far (run.js parses them in slices)
    for (; seen < t.frames.length; seen++) last.set(t.frames[seen].iteration, seen + 1);
    let ticks = "";
    marks.forEach((m, i) => {
      const at = m.iteration === null ? (run.done ? t.count : undefined) : last.get(m.iteration);
      // a sweep's last frame is known once the next sweep's first is here (or the run ended)
      const settled = at !== undefined && (m.iteration === null || run.done || last.has(m.iteration + 1));
      const b = buttons[i];
      if (settled && b.dataset.frame !== String(at)) { b.dataset.frame = String(at); b.disabled = false; }
      if (b.dataset.frame) ticks += `<option value="${b.dataset.frame}" label="${m.label}"></option>`;
    });
    if (list.innerHTML !== ticks) list.innerHTML = ticks;
  });
}

export { initOverlays, overlaid, overlayLegend };
