"""rl_core.core.protocol's and explain's small pieces not pinned by test_core_pieces: a
study's groups, an overlay's description, a closed lower bound in a schema, the registry's
two tables, a factor's parentheses, an empty WorldProblems's words."""

from __future__ import annotations

import pytest

from rl_core.core import protocol
from rl_core.core.explain import paren
from rl_core.core.protocol import Environment, Param, WorldProblems


def test_a_study_runs_its_first_value_alone_then_groups_of_at_most_group():
    assert list(protocol.first_alone([1, 2, 3, 4, 5, 6], 2)) == [[1], [2, 3], [4, 5], [6]]
    assert list(protocol.first_alone([1, 2, 3], 3)) == [[1], [2, 3]]
    assert list(protocol.first_alone([7], 4)) == [[7]]


def test_an_overlay_describes_itself():
    o = protocol.Overlay("visits", "visits N(s, a)", "how often each action was taken")
    assert o.describe() == {"name": "visits", "label": "visits N(s, a)",
                            "help": "how often each action was taken"}


def test_a_closed_lower_bound_is_a_minimum_in_the_schema():
    assert Param("x", "float", 1.0, "h", lo=0.5).schema() == {
        "type": "number", "description": "h", "default": 1.0, "minimum": 0.5}


def test_register_puts_an_environment_and_an_algorithm_each_in_its_own_table():
    env = Environment("register_test", "T", "", "mdp", (), lambda v, limits: None)
    alg = protocol.Algorithm(**{**vars(protocol.algorithms()["td0"]), "name": "register_test"})
    try:
        assert protocol.register(env) is env and protocol.register(alg) is alg
        assert protocol.ENVIRONMENTS["register_test"] is env
        assert protocol.ALGORITHMS["register_test"] is alg
    finally:
        protocol.ENVIRONMENTS.pop("register_test", None)
        protocol.ALGORITHMS.pop("register_test", None)


def test_only_a_negative_factor_is_put_in_parentheses():
    assert [paren(x) for x in (-0.5, 0.0, 0.5, 2.0)] == ["(\u22120.5)", "0", "0.5", "2"]


def test_worldproblems_needs_a_problem():
    with pytest.raises(ValueError, match="^WorldProblems needs at least one problem$"):
        WorldProblems([])


def test_the_algorithms_are_listed_in_the_books_section_order_then_the_rest():
    assert list(protocol.algorithms()) == [
        "epsilon_greedy", "ucb", "gradient_bandit",  # 2.3, 2.7, 2.8
        "policy_evaluation", "policy_iteration", "value_iteration",  # 4.1, 4.3, 4.4
        "modified_policy_iteration", "mc_prediction", "mc_control_es", "mc_control",  # 4.6-5.4
        "mc_off_policy_prediction", "mc_off_policy_control", "td0", "sarsa",  # 5.6-6.4
        "q_learning", "expected_sarsa", "double_q_learning",  # 6.5, 6.6, 6.7
        "thompson"]  # beyond the book


def test_the_algorithms_order_follows_the_registry_as_it_changes():
    # kept between calls, sorted again when an algorithm comes or goes (or is replaced)
    first = protocol.algorithms()
    first.pop("td0")  # a copy: the caller's to change
    assert "td0" in protocol.algorithms()
    td0 = protocol.algorithms()["td0"]
    extra = protocol.Algorithm(**{**vars(td0), "name": "zz_test", "book": "S&B 1.1"})
    try:
        protocol.register(extra)
        assert list(protocol.algorithms())[0] == "zz_test"
        protocol.ALGORITHMS["zz_test"] = protocol.Algorithm(
            **{**vars(td0), "name": "zz_test", "book": ""})
        assert list(protocol.algorithms())[-1] == "zz_test"  # no section: last
    finally:
        protocol.ALGORITHMS.pop("zz_test", None)
    assert "zz_test" not in protocol.algorithms()


def test_load_imports_every_environment_and_algorithm_module(monkeypatch):
    before = (dict(protocol.ENVIRONMENTS), dict(protocol.ALGORITHMS))
    monkeypatch.setattr(protocol, "_loaded", False)
    protocol.load()
    assert protocol._loaded is True
    assert (protocol.ENVIRONMENTS, protocol.ALGORITHMS) == before


def test_a_curves_unknown_live_rule_is_refused_by_name():
    with pytest.raises(ValueError) as e:
        protocol.Curve("delta", "change", "sweep", live="guess")
    assert str(e.value) == "Curve delta: live='guess' is none of ('max_abs_change',)"


def test_a_number_far_from_1_keeps_three_significant_digits():
    assert protocol.number(1.23456e-5) == "1.23e-05" and protocol.number(0.123456) == "0.123456"
    assert protocol.number(2.5e16) == "2.5e+16"
