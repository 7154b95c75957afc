// The "arms" view: k arms, run 0's estimates (or preferences) as bars,
// the true values q* as marks, each arm's reward distribution as a box, the last action.
export default function armsFigure(env, st, opts) {
  const box = opts.box;
  const a = st.arms || null;
  const k = (env.view_options || {}).k || (a && a.q_star ? a.q_star.length : 0);
  const arms = Array.from({ length: k }, (_, i) => i + 1);
  const data = [];
  let ticktext = arms.map(String);
  // a narrow plot names the second tick line once, in the axis title, so labels stay level
  const narrow = box.width < 480, size = 12;
  let tight = false;  // arms narrower than "0.00": pi in percent
  if (a && a.reward_sd && Array.isArray(a.q_star) && !Array.isArray(a.q_star[0])) {
    // Figure 2.1: each arm's reward distribution N(q*(a), sd^2) as a box: quartiles at
    // +-0.674 sd, whiskers at +-1.96 sd (95% of rewards), drawn behind the estimates
    const sd = a.reward_sd, q = a.q_star;
    data.push({ type: "box", x: arms, q1: q.map((m) => m - 0.674 * sd), median: q,
                q3: q.map((m) => m + 0.674 * sd), lowerfence: q.map((m) => m - 1.96 * sd),
                upperfence: q.map((m) => m + 1.96 * sd), name: "reward distribution (95%)",
                fillcolor: "rgba(150,150,150,0.18)", line: { color: "#888", width: 1 },
                hoverinfo: "skip" });
  }
  if (a && a.H) {  // preferences, with the soft-max probabilities
    data.push({ type: "bar", x: arms, y: a.H, name: "preference H (run 0)", marker: { color: "#56B4E9" } });
    // under arms narrower than "0.00" (a compare's panel), pi in percent: "5", "100"
    tight = (box.width - 70) / k < 34;
    ticktext = arms.map((i) => `${i}<br><span style="font-size:${size}px">${narrow ? "" : "\u03c0 "}${tight ? Math.round(100 * a.pi[i - 1]) : a.pi[i - 1].toFixed(2)}</span>`);
  } else if (a && a.Q) {
    const bar = { type: "bar", x: arms, y: a.Q, name: "estimate Q (run 0)", marker: { color: "#56B4E9" } };
    if (a.bonus) {  // an exploration bonus on top of each estimate
      bar.error_y = { type: "data", symmetric: false, array: a.bonus.map((b) => (b === null ? 0 : b)),
                      arrayminus: a.bonus.map(() => 0), color: "#0072B2", thickness: 2 };
      bar.name = "estimate Q + bonus (run 0)";
    }
    data.push(bar);
    ticktext = arms.map((i) => `${i}<br><span style="font-size:${size}px">${narrow ? "" : "N "}${a.N[i - 1]}</span>`);
  }
  if (a) {
    data.push({ type: "scatter", mode: "markers", x: arms, y: a.q_star, name: "true q* (run 0)",
                marker: { symbol: "line-ew-open", size: Math.min(28, (box.width - 70) / k * 0.6),
                          line: { width: 4, color: "#D55E00" } } });
    data.push({ type: "scatter", mode: "markers", x: [a.action + 1], y: [a.reward], name: "last action and reward",
                marker: { symbol: "star", size: 16, color: "#000" } });
  }
  const legendRows = box.width >= 720 ? 1 : box.width >= 480 ? 2 : 3;
  return { data, layout: { width: box.width || undefined, height: box.height || undefined,
                           margin: { l: 52, r: 10, t: 34, b: 46 + 22 * legendRows + (narrow ? 18 : 0) }, font: { size: 14 },
                           legend: { orientation: "h", yref: "container", y: 0, yanchor: "bottom", x: 0 },
                           barmode: "overlay",
                           xaxis: { range: [0.5, k + 0.5], tickvals: arms, ticktext, fixedrange: true, tickangle: 0,
                                    title: (narrow || tight) && a ? { text: a.H ? (tight ? "arm (\u03c0 below, in %)" : "arm (\u03c0 below)") : "arm (N: times pulled)",
                                                            font: { size: 12 } } : undefined },
                           yaxis: { title: { text: "value" }, tickformat: ",~r", hoverformat: ",.4~r" }, paper_bgcolor: "rgba(0,0,0,0)" } };
}
