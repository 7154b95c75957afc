"""Explaining one model-free update (TD or Monte Carlo) term by term, from its snapshot: the
run replayed to the update, then its terms."""

from __future__ import annotations

from types import SimpleNamespace

from rl_core import dp
from rl_core.core.explain import agreeing, fixed, fmt, state_title
from rl_core.core.mdp import TabularMDP
from rl_core.core.snapshot import Snapshot


def explain_update(alg, mdp: TabularMDP, p: SimpleNamespace, seed: int, s: int, upto: int
                   ) -> dict:
    """The last update of ``s`` up to snapshot ``upto``: target, error, step size, new value."""
    shown, u = replay_update(alg, mdp, p, seed, s, upto)
    where = f"episode {shown.iteration}" + (f", step {shown.step}" if shown.kind == "step"
                                            else "")
    out = {"heading": f"{alg.title} ({alg.book}), {where}", "state_name": state_title(mdp, s),
           "note": shown.note, "table": None,
           "lines": [], "value": None, "shown": None, "context": "", "equation": ""}
    if u is None:
        return {**out, "message": "No update of this state has happened yet in this run."}
    names = mdp.action_labels
    table = "V(S)" if u.get("table") == "V" else f"Q(S, {names[u['a']]})"
    new = u["old"] + u["alpha"] * u["error"]
    r, gamma, alpha, old, error, target = (u.get("r"), p.gamma, u["alpha"], u["old"],
                                           u["error"], u["target"])
    # one number of decimals for every term, enough for each line's sum to read right
    checks = [(lambda a, b: a - b, [target, old], error),
              (lambda a, b, c: a + b * c, [old, alpha, error], new)]
    bootstraps = "g" not in u and not u["terminated"]
    if bootstraps:
        checks.append((lambda a, b, c: a + b * c, [r, gamma, u["bootstrap"]], target))
    d = agreeing(checks)
    num = lambda x: fixed(x, d)  # noqa: E731
    par = lambda x: f"({num(x)})" if round(x, d) < 0 else num(x)  # noqa: E731
    lines = []
    if "g" in u:  # Monte Carlo: the target is the return that followed the visit
        out["equation"] = f"{table} ← {table} + α [G − {table}]"
        out["context"] = (f"In episode {u['episode']} the return from this visit of "
                          f"{mdp.state_name(s)} was G = {num(u['g'])}"
                          + (f" (visit {u['n']}; with α = 1/n this is the running average of "
                             "returns)" if u.get("n") else "") + ".")
        lines.append({"name": "return G", "expression": "G ← γG + R, backwards",
                      "value": u["g"], "text": num(u["g"])})
    else:
        a_next = f" (a′ = {names[u['a_next']]})" if u.get("a_next") is not None else ""
        out["equation"] = f"{table} ← {table} + α [R + γ {u['of_next']} − {table}]"
        out["context"] = (f"In {mdp.state_name(s)} the agent took {names[u['a']]}, got "
                          f"R = {num(r)} and landed in {mdp.state_name(u['s_next'])}"
                          + (", which ends the episode (no bootstrap)" if u["terminated"]
                             else "") + f" (episode {u['episode']:,}, step {u['step']:,}).")
        if u["terminated"]:
            expression = "R"
        else:
            expression = (f"R + γ × {u['of_next']}{a_next} = {num(r)} + {num(gamma)} × "
                          f"{par(u['bootstrap'])}")
        lines.append({"name": "TD target", "expression": expression, "value": target,
                      "text": num(target)})
    lines.append({"name": "TD error δ" if "g" not in u else "error",
                  "expression": f"target − {table} = {num(target)} − {par(old)}",
                  "value": error, "text": num(error)})
    # 1/n: the n this update was the n-th of (α = 1/n exactly)
    schedule = (f"1/n = 1/{round(1 / alpha):,}" if p.alpha_schedule == "1/n" and alpha > 0
                else "constant")
    lines.append({"name": "step size α", "expression": schedule, "value": alpha,
                  "text": num(alpha)})
    lines.append({"name": f"new {table}", "expression": f"{num(old)} + {num(alpha)} "
                  f"× {par(error)}", "value": new, "text": num(new)})
    if u.get("table") == "V" and alg.prediction and getattr(p, "policy", None):
        exact = dp.exact_values(mdp, mdp.policy(p.policy), p.gamma)  # the model's own answer
        if exact is not None:
            lines.append({"name": "exact v_π(S)", "expression": f"of {p.policy}, solving the "
                          f"model; error {fmt(new - float(exact[s]))}", "value": float(exact[s])})
    numbers = {k: float(v) for k, v in u.items() if isinstance(v, int | float)
               and not isinstance(v, bool)}
    return {**out, "lines": lines, "value": {"name": f"new {table}", "value": new,
                                             "text": num(new)},
            "numbers": numbers, "update": u}


def replay_update(alg, mdp: TabularMDP, p: SimpleNamespace, seed: int, s: int, upto: int
                   ) -> tuple[Snapshot, dict | None]:
    """Snapshot ``upto`` of the run, and the last update of state ``s`` up to it (its terms).

    At granularity ``episode`` the run is replayed step by step to the end of the episode the
    snapshot shows, so that its updates can be read one by one.
    """
    shown, last = None, None
    for i, snap in enumerate(alg.run(mdp, p, seed), 1):
        shown, last = snap, _update_of(snap, s) or last
        if i >= upto:
            break
    if p.granularity != "step":
        last = None
        for snap in alg.run(mdp, SimpleNamespace(**{**vars(p), "granularity": "step"}), seed):
            if snap.iteration > shown.iteration:
                break
            last = _update_of(snap, s) or last
    return shown, last


def _update_of(snap: Snapshot, s: int) -> dict | None:
    t = snap.terms
    if snap.kind == "step" and t is not None and t.get("s") == s and "target" in t:
        return {"episode": snap.iteration, "step": snap.step, **t}
    return None
