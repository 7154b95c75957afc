"""The explain panel's arithmetic reads right: every term is shown with the digits that make
its sum come out as shown (no "−7 − (−7) = −9.669e−05")."""

import re
from decimal import Decimal

import pytest
from fastapi.testclient import TestClient

from app.main import app

client = TestClient(app)
NUM = r"\(?(−?[\d,]+(?:\.\d+)?)\)?"


def number(text: str) -> Decimal:
    return Decimal(text.replace("\u2212", "-").replace(",", ""))


def places(text: str) -> int:
    return len(text.split(".")[1]) if "." in text else 0


def agrees(value: Decimal, shown: str) -> bool:
    """value, computed from the shown terms, reads as ``shown`` to its last digit."""
    d = places(shown)
    return abs(value - number(shown)) <= Decimal(5) * Decimal(10) ** (-d - 1) * Decimal("1.000001")


def lines(html: str) -> dict[str, str]:
    return {dt: re.sub("<[^>]+>", "", dd) for dt, dd in re.findall(
        r"<dt>(.*?)</dt><dd>(.*?)</dd>", html)}


@pytest.mark.parametrize("frame,state", [(5, 36), (100, 24), (190, 35), (199, 30), (150, 12)])
def test_a_td_update_adds_up_as_shown(frame, state):
    html = client.get("/lab/explain", params={"env": "gridworld", "preset": "cliff",
                                              "algorithm": "q_learning", "frame": frame,
                                              "state": state}).text
    got = lines(html)
    assert not re.search(r"\de[\u2212+-]?\d", html)  # no exponents
    error = re.search(rf"= {NUM} − {NUM} = {NUM}$", got["TD error δ"])
    a, b, c = error.groups()
    assert agrees(number(a) - number(b), c), got["TD error δ"]
    new = next(v for k, v in got.items() if k.startswith("new Q"))
    old, alpha, delta, result = re.search(rf"^{NUM} \+ {NUM} × {NUM} = {NUM}$", new).groups()
    assert agrees(number(old) + number(alpha) * number(delta), result), new
    assert delta == c and old == b  # the same digits on every line
    target = got["TD target"]
    if "×" in target:
        r, g, boot, t = re.search(rf"= {NUM} \+ {NUM} × {NUM} = {NUM}$", target).groups()
        assert agrees(number(r) + number(g) * number(boot), t) and t == a, target
    assert f'id="explain-value">{result}<' in html


def test_a_tiny_td_error_is_written_out_in_full():
    # frame 190 of the cliff's Q-learning: Q(S, down) is within 3e-9 of its target -1
    got = lines(client.get("/lab/explain", params={
        "env": "gridworld", "preset": "cliff", "algorithm": "q_learning", "frame": 190,
        "state": 35}).text)
    a, b, c = re.search(rf"= {NUM} − {NUM} = {NUM}$", got["TD error δ"]).groups()
    assert a == "−1" and b != "−1" and number(c) != 0


@pytest.mark.parametrize("query", [
    {"env": "gridworld", "preset": "cliff", "algorithm": "value_iteration", "slip": 0.1,
     "gamma": 0.9, "frame": 4, "state": 13},
    {"env": "car_rental", "algorithm": "policy_iteration", "gamma": 0.9, "frame": 3,
     "state": 30},
    {"env": "gridworld", "preset": "sb-4x4", "algorithm": "policy_evaluation", "gamma": 1,
     "frame": 2, "state": 1}])
def test_a_bellman_backup_table_adds_up_row_by_row(query):
    html = client.get("/lab/explain", params=query).text
    gamma = number(re.search(r"γ = ([\d.]+)", html).group(1))
    rows = [[re.sub("<[^>]+>", "", c) for c in re.findall(r"<td>(.*?)</td>", tr)]
            for tr in re.findall(r"<tr[^>]*>(.*?)</tr>", html, re.S)[1:]]
    head = [re.sub("<[^>]+>", "", c) for c in re.findall(r"<th>(.*?)</th>", html)]
    col = {name: head.index(name) for name in head}
    qs, products = [], []
    for row in rows:
        r, v, target = row[col["r"]], row[col["V(s′)"]], row[col["r + γV(s′)"]]
        r, v = r.replace("E[r] = ", ""), v.replace("E[V] = ", "")
        if v != "—":
            assert agrees(number(r) + gamma * number(v), target), row
        if row[col["a"]] and products:
            assert agrees(sum(products), qs[-1][1])
            products = []
        if row[col["q(s,a)"]]:
            pi = number(row[col["π(a|s)"]]) if "π(a|s)" in col else None
            qs.append((pi, row[col["q(s,a)"]]))
        p = row[col["p"]]
        products.append(number(target) * (Decimal(1) if p == "Σ = 1" else number(p)))
    assert agrees(sum(products), qs[-1][1])
    value = re.search(r'id="explain-value">([^<]+)<', html).group(1)
    if "π(a|s)" in col:
        assert agrees(sum(pi * number(q) for pi, q in qs), value)
    else:
        assert max(number(q) for _, q in qs) == number(value)
