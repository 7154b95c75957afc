// Classroom mode in the browser: the class bar of a student's, the teacher's or the projector's
// page (templates/class_bar.html) over the page's own run view. One event stream per page
// (/api/classes/CODE/events, read with fetch so its pings are seen: no ping for 30 s and it
// reconnects, resuming with Last-Event-ID). Only the cursor travels: the page plays its run
// from its own stream; this module moves the lab's timeline through DOM events (lab:seek in,
// lab:frame out; run:cell when a cell is clicked). The teacher's key stays in this browser's
// localStorage under the class's code: it is never in a URL or in the HTML the server sends.
// Every text from a student or a question is set with textContent (never as HTML).

const WATCHDOG_MS = 30000;
const KEY = (code) => `rlc-class-key:${code}`;
const STUDENT = (code) => `rlc-class-student:${code}`;

function el(tag, attrs, ...children) {
  const node = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs || {})) {
    if (k === "class") node.className = v;
    else if (k.startsWith("on")) node.addEventListener(k.slice(2), v);
    else if (v !== null && v !== undefined && v !== false) node.setAttribute(k, v === true ? "" : v);
  }
  for (const c of children.flat()) if (c !== null && c !== undefined) node.append(c);
  return node;
}

// Complete SSE blocks as {event, data, id}; comment-only blocks (pings) as {event: null}.
function parseBlocks(text) {
  return text.split("\n\n").map((block) => {
    let event = null, data = "", id = null;
    for (const line of block.split("\n")) {
      if (line.startsWith("data:")) data += (data ? "\n" : "") + line.slice(line[5] === " " ? 6 : 5);
      else if (line.startsWith("event:")) event = line.slice(6).trim();
      else if (line.startsWith("id:")) id = Number(line.slice(3).trim());
    }
    return { event, data, id };
  });
}

// The class's events, for ever: reconnects when the stream ends, breaks or goes quiet.
function follow(code, student, onEvent, onStatus) {
  let last = null, controller = null, watchdog = null, stopped = false;
  const query = student ? `?student=${encodeURIComponent(student)}` : "";
  const quiet = () => { if (controller) controller.abort(); };
  const again = (ms) => { if (!stopped) setTimeout(open, ms); };
  function open() {
    if (stopped) return;
    controller = new AbortController();
    const headers = last !== null ? { "Last-Event-ID": String(last) } : {};
    clearTimeout(watchdog); watchdog = setTimeout(quiet, WATCHDOG_MS);
    fetch(`/api/classes/${code}/events${query}`, { headers, cache: "no-store", signal: controller.signal })
      .then((res) => {
        if (res.status === 404) { onStatus("gone"); return null; }
        if (!res.ok || !res.body) { onStatus("retrying"); again(3000); return null; }
        onStatus("live");
        const reader = res.body.getReader(), decoder = new TextDecoder();
        let buf = "";
        const pump = () => reader.read().then(({ done, value }) => {
          clearTimeout(watchdog); watchdog = setTimeout(quiet, WATCHDOG_MS);  // a ping counts
          if (value) buf += decoder.decode(value, { stream: true }).replace(/\r\n?/g, "\n");
          const end = buf.lastIndexOf("\n\n");
          if (end >= 0) {
            const text = buf.slice(0, end); buf = buf.slice(end + 2);
            for (const e of parseBlocks(text)) {
              if (!e.event) continue;
              if (e.id !== null) last = e.id;
              onEvent(e.event, JSON.parse(e.data));
            }
          }
          if (done) { onStatus("retrying"); again(1000); return null; }
          return pump();
        });
        return pump();
      })
      .catch(() => { if (!stopped) { onStatus("retrying"); again(2000); } });
  }
  open();
  return () => { stopped = true; clearTimeout(watchdog); if (controller) controller.abort(); };
}

function api(path, { method = "GET", body, key } = {}) {
  const headers = { "Content-Type": "application/json" };
  if (key) headers["X-Teacher-Key"] = key;
  return fetch(path, { method, headers, body: body === undefined ? undefined : JSON.stringify(body), cache: "no-store" })
    .then((res) => res.json().then((data) => ({ ok: res.ok, status: res.status, data }), () => ({ ok: res.ok, status: res.status, data: null })));
}

function problem(data) {
  const d = data && data.detail;
  return Array.isArray(d) ? d.map((x) => x.msg).join("; ") : (d || "something went wrong");
}

const KIND_NAMES = { value: "V(s) after the next backup", action: "the greedy action", yes_no: "reaches the goal?", choice: "multiple choice" };

// The class's answers as bars: one per distinct answer, the right ones marked.
function histogram(box, q) {
  box.replaceChildren();
  if (!q || !q.counts) return;
  const total = q.counts.reduce((n, c) => n + c.count, 0);
  const most = Math.max(1, ...q.counts.map((c) => c.count));
  box.append(el("p", { class: "class-hist-title" }, `${total} answer${total === 1 ? "" : "s"}` +
    (q.answer && q.answer.value !== null && q.answer.value !== undefined ? ` · ${q.correct} right` : "")));
  const list = el("ol", { class: "class-hist", "aria-label": "the class's answers" });
  for (const c of q.counts) {
    const mark = c.correct === true ? "right" : c.correct === false ? "wrong" : "open";
    list.append(el("li", { class: `class-bar-row ${mark}` },
      el("span", { class: "class-bar-label" }, c.answer),
      el("span", { class: "class-bar-track" }, el("span", { class: "class-bar-fill", style: `width:${(100 * c.count / most).toFixed(1)}%` })),
      el("span", { class: "class-bar-count" }, String(c.count)),
      c.mistake ? el("span", { class: "class-bar-mistake" }, c.mistake) : null,
      c.correct === true ? el("span", { class: "class-bar-mistake" }, "right") : null));
  }
  box.append(list);
}

function truthText(q) {
  const a = q.answer;
  if (!a || a.value === null || a.value === undefined) return "This question has no single right answer.";
  if (q.kind === "value") return `V(s) for s = ${q.state_name} at frame ${a.frame} is ${Number(a.value).toFixed(4).replace(/0+$/, "").replace(/\.$/, "")} (answers within ±${a.tolerance} count).`;
  if (q.kind === "action") return `The greedy policy in ${q.state_name} takes ${a.value}.`;
  if (q.kind === "yes_no") return `Episode ${a.episode} ${a.value === "yes" ? "reaches the goal" : "does not reach the goal"}${a.ends_in ? ` (it ends in ${a.ends_in})` : ""}.`;
  return `The answer is ${a.value}.`;
}

function initClass(bar) {
  const code = bar.dataset.classCode, role = bar.dataset.classRole;
  const runView = document.querySelector("#run-view[data-run-view]");
  const key = localStorage.getItem(KEY(code));
  const teacher = (role === "teacher" || role === "projector") && key;
  const $ = (sel) => bar.querySelector(sel);
  const statusEl = $("[data-class=status]"), questionEl = $("[data-class=question]");
  const histEl = $("[data-class=histogram]"), followBtn = $("[data-class=follow]");
  let cursor = null, following = true, question = null, selected = null, seeking = false;
  let student = localStorage.getItem(STUDENT(code));
  let lastPosted = null, postTimer = null, pollTimer = null, here = null;

  if ((role === "teacher") && !key) {
    $("[data-class=nokey]").hidden = false;
  }
  function say(text) { if (statusEl) statusEl.textContent = text; }
  function seek(c) {
    if (!runView || !c) return;
    seeking = true;
    runView.dispatchEvent(new CustomEvent("lab:seek", { detail: { frame: c.frame, playing: c.playing, speed: c.speed, overlays: c.overlays } }));
    seeking = false;
  }
  function setFollowing(on) {
    if (following === on) return;
    following = on;
    if (followBtn) followBtn.hidden = on;
    if (on) seek(cursor);
    if (student) api(`/api/classes/${code}/presence`, { method: "POST", body: { student, following: on } });
  }
  if (followBtn) followBtn.addEventListener("click", () => setFollowing(true));

  // -- the teacher's cursor ------------------------------------------------------------------
  let postedAt = 0;
  const cursorText = (c) => JSON.stringify({ frame: c.frame, playing: c.playing, speed: c.speed, overlays: c.overlays || [] });
  function postCursor(c) {
    const text = cursorText(c);
    if (text === lastPosted) return;
    lastPosted = text; postedAt = Date.now();
    api(`/api/classes/${code}/cursor`, { method: "POST", body: JSON.parse(text), key });
  }
  if (runView) runView.addEventListener("lab:frame", (e) => {
    here = e.detail;
    if (seeking) return;
    if (teacher) {
      // a move of the teacher's goes at once (at most 6 a second); playing, the frame every
      // second, so a student's page that plays on its own does not drift
      const send = () => { postTimer = null; postCursor(here); };
      if (e.detail.user) { clearTimeout(postTimer); postTimer = setTimeout(send, 150); }
      else if (!postTimer) postTimer = setTimeout(send, 1000);
    } else if (e.detail.user && cursor && cursor.pacing !== "free") setFollowing(false);
  });
  if (runView) runView.addEventListener("run:cell", (e) => {
    selected = e.detail.state;
    const s = $("[data-class=selected]");
    if (s) s.textContent = `cell ${selected}`;
  });

  // -- questions -----------------------------------------------------------------------------
  function ensureStudent() {
    if (student) return Promise.resolve(student);
    return api(`/api/classes/${code}/students`, { method: "POST", body: {} }).then((r) => {
      if (!r.ok) throw new Error(problem(r.data));
      student = r.data.student;
      localStorage.setItem(STUDENT(code), student);
      return student;
    });
  }
  function answer(value) {
    const note = questionEl.querySelector("[data-class=sent]");
    ensureStudent().then((s) => api(`/api/classes/${code}/questions/${question.id}/answers`, { method: "POST", body: { student: s, answer: value } }))
      .then((r) => { note.textContent = r.ok ? `Sent: ${r.data.answer}. You may change it until the question closes.` : problem(r.data); })
      .catch((err) => { note.textContent = err.message; });
  }
  function showQuestion(q) {
    question = q;
    questionEl.replaceChildren();
    if (!q) { questionEl.hidden = true; histEl.replaceChildren(); return; }
    questionEl.hidden = false;
    questionEl.append(el("h2", { class: "class-prompt" }, q.prompt),
      el("p", { class: "hint" }, `About frame ${q.frame}` + (q.status === "open" ? "" : q.status === "closed" ? " · closed" : " · revealed")));
    const open = q.status === "open";
    if (!teacher && open) {
      if (q.kind === "value") {
        const input = el("input", { type: "number", step: "any", "aria-label": "your answer", class: "class-number" });
        questionEl.append(el("form", { class: "class-answer", onsubmit: (e) => { e.preventDefault(); if (input.value !== "") answer(Number(input.value)); } },
          input, el("button", { class: "button primary", type: "submit" }, "Answer")));
      } else {
        questionEl.append(el("div", { class: "class-choices", role: "group", "aria-label": "answers" },
          (q.choices || []).map((c) => el("button", { type: "button", class: "button", onclick: () => answer(c) }, c))));
      }
      questionEl.append(el("p", { class: "hint", "data-class": "sent", "aria-live": "polite" }));
    }
    if (q.status === "revealed") {
      questionEl.append(el("p", { class: "class-truth" }, truthText(q)));
      if (!teacher && student) api(`/api/classes/${code}/questions/${q.id}?student=${encodeURIComponent(student)}`).then((r) => {
        const mine = r.ok && r.data.mine;
        questionEl.append(el("p", { class: `class-mine ${mine && mine.correct ? "right" : "wrong"}` },
          !mine ? "You did not answer." : `You answered ${mine.answer}: ${mine.correct === true ? "right" : mine.correct === false ? "not right" : "noted"}.`));
      });
      if (q.answer && q.answer.wrong && q.answer.wrong.length) {
        questionEl.append(el("p", { class: "hint" }, "Common mistakes: " + q.answer.wrong.map((w) => `${w.name} gives ${w.value}`).join("; ") + "."));
      }
      histogram(histEl, q);
    } else if (!teacher) histEl.replaceChildren();
    if (teacher) {
      questionEl.append(el("div", { class: "class-actions" },
        open ? el("button", { type: "button", class: "button", onclick: () => api(`/api/classes/${code}/questions/${q.id}/close`, { method: "POST", key }) }, "Close") : null,
        q.status !== "revealed" ? el("button", { type: "button", class: "button primary", onclick: () => api(`/api/classes/${code}/questions/${q.id}/reveal`, { method: "POST", key }) }, "Reveal") : null));
      poll();
    }
  }
  function poll() {  // the teacher sees the answers live (the students' events carry none)
    clearTimeout(pollTimer);
    if (!teacher || !question) return;
    api(`/api/classes/${code}/questions/${question.id}`, { key }).then((r) => {
      if (r.ok && question && r.data.id === question.id) histogram(histEl, r.data);
      if (question && question.status !== "revealed") pollTimer = setTimeout(poll, 500);
    });
  }
  function ask(kind) {
    const body = { kind };
    if (kind === "value" || kind === "action") {
      if (selected === null) { say("Click a cell first: the question is about the selected cell."); return; }
      body.state = selected;
    }
    if (kind === "choice") {
      const box = $("[data-class=choices]");
      const choices = (box ? box.value : "").split("\n").map((x) => x.trim()).filter(Boolean);
      const right = $("[data-class=correct]");
      body.choices = choices;
      if (right && right.value !== "") body.correct = Number(right.value) - 1;
      const prompt = $("[data-class=prompt]");
      if (prompt && prompt.value.trim()) body.prompt = prompt.value.trim();
    }
    if (here) postCursor(here);  // the question is about the frame the teacher shows
    setTimeout(() => api(`/api/classes/${code}/questions`, { method: "POST", body, key }).then((r) => { if (!r.ok) say(problem(r.data)); }), here ? 150 : 0);
  }
  bar.querySelectorAll("[data-ask]").forEach((b) => b.addEventListener("click", () => ask(b.dataset.ask)));
  const pacing = $("[data-class=pacing]");
  if (pacing) pacing.addEventListener("change", () => api(`/api/classes/${code}/cursor`, { method: "POST", body: { pacing: pacing.value }, key }));
  bar.querySelectorAll("[data-export]").forEach((a) => a.addEventListener("click", (e) => {
    e.preventDefault();  // the key goes in a header, so the download is fetched here
    fetch(`/api/classes/${code}/export?format=${a.dataset.export}`, { headers: { "X-Teacher-Key": key } })
      .then((res) => res.blob()).then((blob) => {
        const url = URL.createObjectURL(blob);
        const link = el("a", { href: url, download: `class-${code}.${a.dataset.export}` });
        document.body.append(link); link.click(); link.remove(); URL.revokeObjectURL(url);
      });
  }));
  const join = $("[data-class=join]");
  if (join) join.addEventListener("submit", (e) => {  // a name, given or changed at any time
    e.preventDefault();
    const name = $("[data-class=name]").value;
    ensureStudent().then((s) => api(`/api/classes/${code}/presence`, { method: "POST", body: { student: s, name } }))
      .then((r) => { $("[data-class=named]").textContent = r.ok ? (r.data.name ? `You are ${r.data.name}.` : "You are anonymous.") : problem(r.data); });
  });

  // -- the projector's keys ------------------------------------------------------------------
  if (role === "projector" && teacher) document.addEventListener("keydown", (e) => {
    if (e.target.closest("input, select, textarea") || e.key.toLowerCase() !== "q") return;
    if (!question || question.status === "revealed") ask(selected === null ? "yes_no" : "value");
    else if (question.status === "open") api(`/api/classes/${code}/questions/${question.id}/close`, { method: "POST", key });
    else api(`/api/classes/${code}/questions/${question.id}/reveal`, { method: "POST", key });
  });

  // -- the stream ----------------------------------------------------------------------------
  let counts = null;
  function showCounts(state) {
    if (!counts) counts = $("[data-class=counts]");
    if (counts) counts.textContent = `${state.students} connected · ${state.following} following`;
  }
  function onEvent(kind, data) {
    if (kind === "state") {
      cursor = data.cursor;
      if (pacing && pacing.value !== cursor.pacing) pacing.value = cursor.pacing;
      showCounts(data);
      if (!teacher && following && cursor.pacing !== "free") seek(cursor);
      if (!teacher && cursor.pacing === "free" && followBtn) followBtn.hidden = true;
      // The teacher's other page (the projector beside the teacher's tab, or a tab reopened)
      // follows the class too; its own moves' echoes, the last 1.5 s, are not followed.
      if (teacher && cursorText(cursor) !== lastPosted && Date.now() - postedAt > 1500 &&
          cursor.frame > 0) { lastPosted = cursorText(cursor); seek(cursor); }
      if (data.question && (!question || data.question.id !== question.id || data.question.status !== question.status)) showQuestion(data.question);
    } else if (kind === "question" || kind === "reveal") showQuestion(data);
  }
  let stop = null;
  function restart() { if (stop) stop(); stop = follow(code, student, onEvent, status); }
  function status(s) {
    if (s === "gone") say("This class has ended.");
    else if (s === "retrying") say("Reconnecting…");
    else say(role === "student" ? "Following the teacher." : "Live.");
  }
  if (teacher) setInterval(() => api(`/api/classes/${code}`).then((r) => r.ok && showCounts(r.data)), 3000);
  if (role === "student") {  // joined at once (anonymous), so the teacher counts this page
    const named = $("[data-class=name]");
    ensureStudent().then(restart, (err) => { say(err.message); restart(); });
    if (named) named.value = "";
  } else restart();
}

// "Teach this": a class on this page's run; the key is kept in this browser only.
function initTeach(button) {
  button.addEventListener("click", () => {
    button.disabled = true;
    api("/api/classes", { method: "POST", body: { page: button.dataset.teach, query: window.location.search.slice(1) } }).then((r) => {
      button.disabled = false;
      if (!r.ok) { button.title = problem(r.data); return; }
      localStorage.setItem(KEY(r.data.code), r.data.teacher_key);
      window.location.assign(r.data.teacher_url);
    });
  });
}

function boot(root) {
  root.querySelectorAll("[data-class-code]").forEach((b) => { if (!b.dataset.started) { b.dataset.started = "1"; initClass(b); } });
  root.querySelectorAll("button[data-teach]").forEach((b) => { if (!b.dataset.started) { b.dataset.started = "1"; initTeach(b); } });
}
if (window.htmx) window.htmx.onLoad(boot);
else boot(document);
