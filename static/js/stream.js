// A stream of Server-Sent Events read with fetch: a network chunk of hundreds of frames is one
// task that hands on each event's text (a frame is parsed later, in slices), not one DOM
// event per frame. Resumed after the event `after` (Last-Event-ID, as an EventSource would).
// on.events([{event, data, id}]) for each delivery of complete events; on.refused(message)
// when the server refuses the query; on.busy() when it is busy (503) or failing; on.cut()
// when the stream ends or breaks (before its last event or after it: the caller knows);
// on.signal (an AbortSignal) cuts it.

// Complete events (text ending before a blank line) as [{event, data, id}].
function parse(text) {
  const out = [];
  for (const block of text.split("\n\n")) {
    let event = "message", data = "", id = null;
    for (const line of block.split("\n")) {
      if (line.startsWith("data:")) data += (data ? "\n" : "") + line.slice(line[5] === " " ? 6 : 5);
      else if (line.startsWith("event:")) event = line.slice(6).trim();
      else if (line.startsWith("id:")) id = line.slice(3).trim();
    }
    out.push({ event, data, id });
  }
  return out;
}

function readEvents(url, after, on) {
  const headers = after ? { "Last-Event-ID": String(after) } : {};
  let ended = false;
  fetch(url, { headers, cache: "no-store", signal: on.signal }).then((res) => {
    if (!res.ok || !res.body) {
      ended = true;
      if (res.status === 503 || res.status >= 500) { on.busy(); return null; }
      return res.json().then((body) => {
        const d = body && body.detail;
        on.refused(Array.isArray(d) ? d.map((x) => x.msg).join("; ") : (d && d.message) || d || `the server answered ${res.status}`);
      }, () => on.refused(`the server answered ${res.status}`));
    }
    const reader = res.body.getReader(), decoder = new TextDecoder();
    let buf = "";
    const pump = () => reader.read().then(({ done, value }) => {
      if (value) buf += decoder.decode(value, { stream: true });
      if (buf.includes("\r")) buf = buf.replace(/\r\n?/g, "\n");
      const end = buf.lastIndexOf("\n\n");  // complete events end with a blank line
      if (end >= 0) { const text = buf.slice(0, end); buf = buf.slice(end + 2); on.events(parse(text)); }
      if (done) { ended = true; on.cut(); return null; }
      return pump();
    });
    return pump();
  }).catch(() => { if (!ended) on.cut(); });
}

export { readEvents };
