// Main-thread busy time of /lab while it plays a run, read through the Chrome DevTools
// protocol (Performance.getMetrics: TaskDuration, ScriptDuration, LayoutDuration).
// Called by benchmarks/playback.py; needs puppeteer-core (NODE_PATH) and a Chromium.
// usage: node playback.js URL SECONDS [WIDTHxHEIGHT]
"use strict";
const { open } = require("./chromium.js");

// CPU seconds so far of the browser's processes (Linux /proc): all of them, and the page's
// renderer (its main thread, the worker that paints its grids, its raster and compositor
// threads), to say what a playing run costs the whole machine, not only the main thread.
function cpu(root) {
  const fs = require("fs"), tick = 100;  // USER_HZ
  const kids = (pid) => {
    let out = [];
    try { for (const t of fs.readdirSync(`/proc/${pid}/task`)) out = out.concat(fs.readFileSync(`/proc/${pid}/task/${t}/children`, "utf8").split(" ").filter(Boolean).map(Number)); } catch (e) { /* gone */ }
    return out;
  };
  const all = [], todo = [root];
  while (todo.length) { const p = todo.pop(); all.push(p); todo.push(...kids(p)); }
  const sum = { all: 0, renderer: 0 };
  for (const p of all) {
    try {
      const stat = fs.readFileSync(`/proc/${p}/stat`, "utf8"), f = stat.slice(stat.lastIndexOf(")") + 2).split(" ");
      const s = (Number(f[11]) + Number(f[12])) / tick;  // utime + stime
      sum.all += s;
      if (fs.readFileSync(`/proc/${p}/cmdline`, "utf8").includes("--type=renderer")) sum.renderer += s;
    } catch (e) { /* gone */ }
  }
  return sum;
}

(async () => {
  const [url, seconds = "10", size = "1280x800"] = process.argv.slice(2);
  const { browser, page } = await open(size);
  try {
    const cdp = await page.createCDPSession();
    await cdp.send("Performance.enable", { timeDomain: "threadTicks" });
    await page.goto(url, { waitUntil: "load" });
    // wait until the whole run has arrived: the counter loses its trailing "…"
    await page.waitForFunction(() => {
      const c = document.querySelector("#frame-number");
      return c && c.textContent && !c.textContent.includes("…") && !c.textContent.startsWith("frame 0");
    }, { timeout: 120000, polling: 200 });
    // replay from the first frame at 20 frames/s
    await page.evaluate(() => {
      const speed = document.querySelector("#speed"); speed.value = "20";
      speed.dispatchEvent(new Event("change"));
      const scrub = document.querySelector("#scrub"); scrub.value = "0";
      scrub.dispatchEvent(new Event("input"));
      document.querySelector("[data-action=play]").click();
    });
    await new Promise((r) => setTimeout(r, 1500));  // settle
    const read = async () => Object.fromEntries((await cdp.send("Performance.getMetrics")).metrics.map((m) => [m.name, m.value]));
    const a = await read(), t0 = Date.now(), f0 = await page.evaluate(() => document.querySelector("#scrub").value);
    const ca = cpu(browser.process().pid);
    await new Promise((r) => setTimeout(r, Number(seconds) * 1000));
    const b = await read(), t1 = Date.now(), f1 = await page.evaluate(() => document.querySelector("#scrub").value);
    const cb = cpu(browser.process().pid);
    const wall = (t1 - t0) / 1000;
    const per = (k) => (b[k] - a[k]) / wall;
    const cpuPer = (kind) => (cb[kind] - ca[kind]) / wall;
    console.log(JSON.stringify({ wall_s: wall, frames_advanced: Number(f1) - Number(f0),
                                 task_per_s: per("TaskDuration"), script_per_s: per("ScriptDuration"),
                                 layout_per_s: per("LayoutDuration"), style_per_s: per("RecalcStyleDuration"),
                                 renderer_cpu_per_s: cpuPer("renderer"), browser_cpu_per_s: cpuPer("all") }));
  } finally {
    await browser.close();
  }
})().catch((e) => { console.error(e); process.exit(1); });
