// /compare: two to four runs side by side on the same environment and seeds (each run's
// frames thinned to one in ten, run.js), their curves overlaid (curves.js). A clicked cell
// opens its run in the lab. Nothing here swaps with htmx: the page does not load it.
import { OKABE_ITO } from "./colour.js";
import { curveFigure } from "./curves.js";
import { show, sized, sizeOf } from "./figure.js";
import { RunView } from "./run.js";

function initCompare(el) {
  const runs = Array.from(el.querySelectorAll("[data-run-view]")).map((x) => new RunView(x, { small: true, every: 10 }));
  const curvesEl = el.querySelector("#compare-curves");
  let dirty = true, curvesKey = null;
  el.addEventListener("run:changed", () => { dirty = true; });
  window.addEventListener("resize", () => { dirty = true; });  // a phone that turns redraws
  el.addEventListener("plot:resized", () => { dirty = true; });
  el.addEventListener("run:cell", (e) => {
    const fig = e.target.closest("[data-run-view]");
    if (fig) window.location.href = fig.querySelector("figcaption a").href;
  });
  // One drawing per animation frame (a run's grid, or the curves): short tasks, not one long one.
  (function tick() {
    let more = false;
    if (dirty) {
      // each run's newest frame parsed so far (the rest is parsed in slices, see digest);
      // a run or the curves drawn again only when they changed
      const keyOf = (r) => {
        const box = r.gridEl ? sizeOf(r.gridEl) : {};
        return [r.timeline.frames.length, r.timeline.lo, r.timeline.hi, box.width, box.height, r.done, r.failure, r.busy, r.ready].join();
      };
      const ready = runs.filter((r) => r.meta);
      const box = sizeOf(curvesEl);
      const key = ready.map((r) => (r.fullPoints || r.timeline.points).length + (r.fullPoints ? "f" : "")).join() + ":" + box.width + "x" + box.height;
      const stale = runs.filter((r) => keyOf(r) !== r.drawnKey);
      if (stale.length) {
        const r = stale[0];
        r.drawnKey = keyOf(r); r.render(r.timeline.frames.length, { values: false, q: false });
      } else if (ready.length && key !== curvesKey && !(curvesKey && runs.some((r) => r.fetching))) {
        // whole curves coming for some runs: drawn once when they have all come, not once each
        curvesKey = key;
        const fig = curveFigure(ready.map((r) => ({
          name: r.el.dataset.title, color: OKABE_ITO[Number(r.el.dataset.index) % OKABE_ITO.length],
          points: r.fullPoints || r.timeline.points, meta: r.meta })));
        show(curvesEl, { data: fig.data, layout: sized(fig.layout, curvesEl) });
      }
      more = stale.length > 1 || (stale.length === 1 && ready.length && key !== curvesKey);
      dirty = more;
    }
    // while runs arrive (the server may compute them for many seconds), a round of drawing
    // every 2 s is enough to follow them
    const arriving = runs.some((r) => !r.done || r.digesting);
    if (more) requestAnimationFrame(tick);
    else setTimeout(() => requestAnimationFrame(tick), arriving ? 2000 : 100);
  })();
}

// a module runs once the page is parsed
document.querySelectorAll("[data-compare]").forEach(initCompare);
