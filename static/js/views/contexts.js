// The "contexts" view: several k-armed tasks, one row of arms per task (estimates of run 0
// as bars, the true values q* as marks), the task of the current step highlighted. When the
// agent does not see the task it keeps one set of estimates, drawn in every row.
// A run's page draws it when the run's env says view "contexts".
const LETTERS = "ABCDEFGHIJKLMNOPQRSTUVWXYZ";

export default function (env, st, opts) {
  const box = opts.box || { width: 600, height: 500 };
  const n = (env.view_options && env.view_options.contexts) || 1;
  const k = env.view_options && env.view_options.k;
  const a = st.arms || null;
  const arms = Array.from({ length: k }, (_, i) => i + 1);
  // each task at least 90 px tall, 36 px between two (its title): a box too short for
  // them asks for the height they need; a narrow one keeps room for a two-row legend
  const bottom = box.width < 560 ? 104 : 70, between = 36;
  const height = Math.max(box.height || 0, n * 90 + (n - 1) * between + 30 + bottom);
  const data = [], layout = {
    width: box.width || undefined, height, font: { size: 14 },
    margin: { l: 56, r: 12, t: 30, b: bottom }, showlegend: true, barmode: "overlay",
    legend: { orientation: "h", yref: "container", y: 0, yanchor: "bottom", x: 0 },
    paper_bgcolor: "rgba(0,0,0,0)", annotations: [],
  };
  const gap = between / (height - 30 - bottom), h = (1 - gap * (n - 1)) / n;
  for (let c = 0; c < n; c++) {
    const axis = c === 0 ? "" : String(c + 1);
    const top = 1 - c * (h + gap);
    const here = a && a.context === c;
    layout["yaxis" + axis] = { domain: [top - h, top], title: { text: "value", font: { size: 12 } },
                               zeroline: true };
    layout["xaxis" + axis] = { anchor: "y" + axis, range: [0.5, k + 0.5], tickvals: arms,
                               fixedrange: true, showticklabels: c === n - 1,
                               title: c === n - 1 ? { text: "arm", font: { size: 12 } } : undefined };
    layout.annotations.push({ xref: "paper", yref: "paper", x: 0, y: top, yanchor: "bottom",
                              xanchor: "left", showarrow: false,
                              text: `task ${LETTERS[c] || c + 1}${here ? " (this step)" : ""}`,
                              font: { size: 13, color: here ? "#000" : "#555" },
                              bgcolor: here ? "#E69F00" : "rgba(0,0,0,0)" });
    if (!a) continue;
    const task = a.tasks ? a.tasks[c] : a;  // hidden task: one set of estimates for all
    data.push({ type: "bar", x: arms, y: task.Q || task.H, xaxis: "x" + axis, yaxis: "y" + axis,
                name: "estimate (run 0)", showlegend: c === 0,
                marker: { color: here ? "#0072B2" : "#56B4E9" } });
    const q = Array.isArray(a.q_star[0]) ? a.q_star[c] : a.q_star;
    data.push({ type: "scatter", mode: "markers", x: arms, y: q, xaxis: "x" + axis, yaxis: "y" + axis,
                name: "true q* (run 0)", showlegend: c === 0,
                marker: { symbol: "line-ew-open", size: Math.min(40, (box.width - 70) / k * 0.6),
                          line: { width: 4, color: "#D55E00" } } });
    if (here) {
      data.push({ type: "scatter", mode: "markers", x: [a.action + 1], y: [a.reward],
                  xaxis: "x" + axis, yaxis: "y" + axis, name: "last action and reward", cliponaxis: false,
                  marker: { symbol: "star", size: 16, color: "#000" } });
    }
  }
  return { data, layout, height };  // the page resizes the box when it differs
}
