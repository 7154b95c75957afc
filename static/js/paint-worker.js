// The worker that paints a page's grids (paint.js's Painter): {id, canvas} hands one over,
// {id, traces, geom} paints it, {id, png} asks for its pixels, {id, drop} forgets it.
import { Painter } from "./paint.js";

const painters = new Map();
const patched = (list, changes) => { const out = list.slice(); for (const [i, it] of changes) out[i] = it; return out; };
self.onmessage = (e) => {
  const m = e.data;
  if (m.canvas) painters.set(m.id, new Painter(m.canvas));
  const p = painters.get(m.id);
  if (!p) return;
  // a trace comes whole, or as the last one's shapes with some changed: [[index, shape], ...]
  if (m.traces) p.paint(m.traces.map((t, k) => (t.patch ? patched(p.traces[k] || [], t.patch) : t)), m.geom);
  if (m.png !== undefined) p.canvas.convertToBlob().then((blob) => self.postMessage({ id: m.id, png: m.png, blob }));
  if (m.drop) painters.delete(m.id);
};
