// What-if latency on /lab: from a slider's input event to the redrawn grid (its "drawn" event,
// then the next animation frame, when the pixels are on screen), for a planning run.
// Called by benchmarks/whatif.py; needs puppeteer-core (NODE_PATH) and a Chromium.
// usage: node whatif.js URL [WIDTHxHEIGHT]   (URL: a lab page whose run plans, e.g. the maze)
// Two drags: "steady" waits for each answer before the next input (a slow drag: every input
// answered); "fast" sends an input every 16 ms, as a quick drag does (stale requests are
// cancelled; the latency of an input is until the first redraw showing it or a later one).
"use strict";
const { open } = require("./chromium.js");

(async () => {
  const [url, size = "1280x800"] = process.argv.slice(2);
  const { browser, page } = await open(size);
  try {
    const errors = [];
    page.on("pageerror", (e) => errors.push(e.message));
    await page.goto(url, { waitUntil: "load" });
    await page.waitForFunction(() => document.querySelectorAll("#what-if input[type=range]").length > 0, { timeout: 60000 });
    await new Promise((r) => setTimeout(r, 1500));  // the run's own stream has come
    const out = await page.evaluate(async () => {
      const grid = document.querySelector("#grid-plot");
      const sliders = [...document.querySelectorAll("#what-if input[type=range]")];
      const byName = (n) => sliders.find((s) => s.dataset.param === n);
      const frame = () => new Promise((r) => requestAnimationFrame(() => r(performance.now())));
      const server = [], entries = [];
      new PerformanceObserver((list) => {
        for (const e of list.getEntries()) if (e.name.includes("/api/runs/result")) server.push(e.duration), entries.push(e);
      }).observe({ type: "resource", buffered: false });
      // The page's round trip for nothing (GET /healthz): what the browser and the machine
      // cost before any run is computed.
      const empty = [];
      for (let i = 0; i < 20; i++) {
        const t0 = performance.now(); await (await fetch("/healthz", { cache: "no-store" })).text();
        empty.push(performance.now() - t0);
      }
      // The values dragged: every input a new query (no answer from a cache).
      const moves = [];
      for (let i = 0; i < 50; i++) moves.push(["gamma", (0.5 + i / 100).toFixed(2)]);
      for (let i = 1; i <= 50; i++) moves.push(["slip", (i / 100).toFixed(2)]);
      const input = (name, v) => {  // the slider's own value back (it snaps to its step)
        const s = byName(name); s.value = v; s.dispatchEvent(new Event("input", { bubbles: true })); return s.value;
      };
      const drawnAfter = () => new Promise((r) => grid.addEventListener("drawn", function on(e) {
        if (e.detail && e.detail.whatif) { grid.removeEventListener("drawn", on); r(e.detail); }
      }));
      const steady = [], drawing = [], answered = [], split = [];
      for (const [name, v] of moves) {
        const wait = drawnAfter();
        const t0 = performance.now();
        const value = input(name, v);
        const d = await wait;
        const t1 = performance.now(), t2 = await frame();
        if (new URLSearchParams(d.whatif).get(name) !== value) throw new Error(`drew ${d.whatif}, wanted ${name}=${value}`);
        steady.push(t2 - t0); drawing.push(t1 - t0); answered.push(d.answered - t0);
        await new Promise((r) => setTimeout(r, 0));
        const e = entries.find((x) => new URLSearchParams(x.name.split("?")[1]).get(name) === value);
        if (e) split.push([e.startTime - t0, e.responseEnd - e.startTime, d.answered - e.responseEnd]);
      }
      // fast: an input every 16 ms, gamma 0.99 down to 0.60; each input's latency is until
      // the first redraw of it or of a later input
      const fast = [], sent = [];
      const seen = (e) => {
        if (!e.detail || !e.detail.whatif) return;
        const now = performance.now(), g = new URLSearchParams(e.detail.whatif).get("gamma");
        const upto = sent.findIndex((x) => x.value === g);
        for (let i = 0; i <= upto; i++) if (!sent[i].done) { sent[i].done = true; fast.push(now - sent[i].t0); }
      };
      grid.addEventListener("drawn", seen);
      for (let i = 0; i < 40; i++) {
        const t0 = performance.now();
        sent.push({ t0, value: input("gamma", (0.99 - i / 100).toFixed(2)) });
        await new Promise((r) => setTimeout(r, 16));
      }
      await new Promise((r) => setTimeout(r, 3000));
      grid.removeEventListener("drawn", seen);
      return { steady, drawing, answered, split, empty, server, fast, fast_sent: sent.length, fast_answered: fast.length };
    });
    out.errors = errors;
    console.log(JSON.stringify(out));
  } finally {
    await browser.close();
  }
})().catch((e) => { console.error(e); process.exit(1); });
