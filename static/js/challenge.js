// A challenge on the lab: #challenge=<id> in the URL fragment shows its goal beside the run
// and whether the run shown meets it, as the server checks it from the exact model
// (GET /api/challenges/<id>/check?<the run's query>). It is checked again whenever the
// run's query changes (a submitted form, an edit that rewrites the URL).
const FLAG = "challenge=";

function flagged() {
  const flag = window.location.hash.slice(1).split("+").find((f) => f.startsWith(FLAG));
  return flag ? decodeURIComponent(flag.slice(FLAG.length)) : null;
}

function runQuery() {
  return new URLSearchParams(window.location.search).toString();
}

function firstError(body) {
  const d = body && body.detail;
  if (Array.isArray(d) && d[0] && d[0].msg) return d[0].msg;
  return typeof d === "string" ? d : "This run cannot be checked.";
}

async function initChallenge(panel) {
  const id = flagged();
  if (!id) return;
  let listed;
  try {
    listed = await (await fetch("/api/challenges")).json();
  } catch (e) {
    return;
  }
  const challenge = listed.find((c) => c.id === id);
  if (!challenge) return;
  const part = (role) => panel.querySelector(`[data-role=${role}]`);
  for (const key of ["title", "goal"]) part(key).textContent = challenge[key];
  part("restart").href = challenge.lab;
  const verdict = part("verdict");
  panel.hidden = false;
  // The form's submissions keep the fragment (and so the challenge): a GET form keeps its
  // action's fragment, and the redirect to the run's short URL keeps the request's.
  const form = document.getElementById("run-form");
  if (form) form.setAttribute("action", form.getAttribute("action").split("#")[0] + window.location.hash);
  let asked = null, sent = 0;
  async function check() {
    const query = runQuery();
    if (query === asked) return;
    asked = query;
    const mine = ++sent;
    verdict.textContent = "Checking\u2026";
    panel.classList.remove("met", "missed");
    let text = "This run cannot be checked.", met = false;
    try {
      const r = await fetch(`/api/challenges/${encodeURIComponent(id)}/check?${query}`);
      const body = await r.json();
      if (r.ok) { met = body.met; text = body.why; } else text = firstError(body);
    } catch (e) { text = "The server did not answer; try again."; }
    if (mine !== sent) return;  // a newer check is on its way
    verdict.textContent = text;
    panel.classList.add(met ? "met" : "missed");
  }
  check();
  window.addEventListener("popstate", check);
  document.addEventListener("drawn", check, true);  // after an edit redraws the grid
}

function boot(root) {
  root.querySelectorAll("[data-challenge-panel]").forEach((el) => {
    if (!el.dataset.started) { el.dataset.started = "1"; initChallenge(el); }
  });
}
if (window.htmx) window.htmx.onLoad(boot);
else boot(document);
