"""rl_core.core's small pieces exactly: a parameter's checks, words and schema, the registry's
order, snapshots (lazy fields, blocks, replace, finished), the study window's sums, the
explanations' number formatting and a backup's common mistakes, and the library's settle and
result (rl_core.api).
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

import rl_core
from rl_core import api
from rl_core.core import explain, mistakes, protocol
from rl_core.core.protocol import Curve, Param, ParamError, WorldProblems
from rl_core.core.snapshot import Snapshot, WindowSums, readonly, units


def test_a_parameter_says_what_it_allows_in_words():
    """Kills: a bound's sign or openness wrong in the words, a whole number called a number,
    the nullable note dropped."""
    assert Param("a", "int", 1, "", lo=1, hi=10).allowed() == "a whole number >= 1 and <= 10"
    assert Param("a", "float", 1, "", lo=0, hi=1, lo_open=True, hi_open=True,
                 nullable=True).allowed() == "a number > 0 and < 1 (or empty for the default)"
    assert Param("a", "float", 1, "", hi=1e-6).allowed() == "a number <= 1e-06"
    assert Param("a", "float", 1, "").allowed() == "a number"
    assert Param("a", "choice", "x", "", choices=("x", 2)).allowed() == "one of x, 2"
    assert Param("a", "bool", True, "").allowed() == "true or false"
    assert Param("a", "text", "", "").allowed() == "text"


@pytest.mark.parametrize("param, good, bad", [
    (Param("n", "int", 1, "", lo=1, hi=3), [1, 2, 3, np.int64(2)], [0, 4, 1.5, True, "2"]),
    (Param("x", "float", 0.5, "", lo=0, hi=1, lo_open=True), [1e-9, 1.0, 1, 0.5],
     [0.0, 1.0000001, math.nan, math.inf, False, None]),
    (Param("x", "float", 0.5, "", lo=0, hi=1, hi_open=True), [0.0, 0.999], [1.0, -1e-9]),
    (Param("x", "float", None, "", nullable=True), [None, -1e300], [math.inf, "1"]),
    (Param("c", "choice", "a", "", choices=("a", "b")), ["a", "b"], ["c", None]),
    (Param("b", "bool", True, ""), [True, False], [1, "true"]),
    (Param("t", "text", "", ""), ["", "x"], [1, None]),
])
def test_a_parameter_checks_its_values(param, good, bad):
    """Kills: a bound off by its openness, a bool taken for a number, NaN or infinity let in,
    None let into a parameter that is not nullable, the error naming another parameter."""
    for value in good:
        assert param.check(value) is value
    for value in bad:
        with pytest.raises(ParamError) as e:
            param.check(value)
        assert e.value.param == param.name and e.value.value is value
        assert str(e.value) == f"{param.name} must be {param.allowed()}; got {value!r}"


def test_a_parameters_schema_and_description():
    """Kills: a schema's bound inclusive where the parameter's is open, the default or the
    choices left out, a description's field from another attribute."""
    p = Param("x", "float", 0.5, "help", lo=0, hi=1, lo_open=True, nullable=True,
              limit="max_sweeps", names=True, overrides=("y",), example="0.5")
    assert p.schema() == {"type": "number", "description": "help", "default": 0.5,
                          "exclusiveMinimum": 0, "maximum": 1, "nullable": True}
    assert Param("c", "choice", None, "h", choices=("a",), hi=3, hi_open=True).schema() == {
        "type": "string", "description": "h", "enum": ["a"], "exclusiveMaximum": 3}
    assert [Param("k", kind, None, "").schema()["type"] for kind in (
        "int", "bool", "text")] == ["integer", "boolean", "string"]
    assert p.describe() == {"name": "x", "kind": "float", "default": 0.5, "help": "help",
                            "min": 0, "max": 1, "choices": None, "nullable": True,
                            "allowed": p.allowed(), "limit": "max_sweeps", "names": True,
                            "overrides": ["y"], "example": "0.5"}  # worldapi's example
    assert Param("k", "int", 1, "").describe()["example"] is None
    assert Param("c", "choice", "a", "", choices=("a",)).describe()["choices"] == ["a"]
    assert p.but(default=0.25).default == 0.25 and p.but(default=0.25).lo == 0


def test_options_check_given_values_over_the_defaults_and_keep_the_rest():
    params = (Param("a", "int", 1, "", lo=0), Param("b", "float", 0.5, ""))
    p = protocol.options(params, {"a": 2, "extra": "x"}, b=1.5)
    assert vars(p) == {"a": 2, "b": 1.5, "extra": "x"}
    assert vars(protocol.options(params)) == {"a": 1, "b": 0.5}
    with pytest.raises(ParamError):
        protocol.options(params, a=-1)


def test_a_study_window_reads_first_and_last():
    """Kills: the window's last taken as its first, an open end read as 0."""
    assert protocol.per_run_window(SimpleNamespace(per_run_window="3:8")) == (3, 8)
    assert protocol.per_run_window(SimpleNamespace(per_run_window="5:")) == (5, None)
    assert protocol.per_run_window(SimpleNamespace(per_run_window=None)) is None
    assert protocol.per_run_window(SimpleNamespace()) is None


def test_a_number_as_a_person_writes_it():
    assert [protocol.number(x) for x in (4294967295, 0.001, 1e-06, 2.5, 1e16, -3.0)] == [
        "4294967295", "0.001", "1e-06", "2.5", "1e+16", "-3"]
    assert protocol.number(0.0001) == "0.0001" and protocol.number(123456.5) == "123456"


def test_errors_in_the_shape_of_a_validation_error_and_as_a_worlds_problems():
    """Kills: an error's location, message, input or cell from another field, one problem of
    several lost."""
    e = ParamError("map", "bad cell", "S.", cell=(np.int64(1), 2))
    assert e.cell == (1, 2) and isinstance(e.cell[0], int)
    assert e.detail() == [{"type": "value_error", "loc": ["query", "map"], "msg": "bad cell",
                           "input": "S.", "cell": [1, 2]}]
    assert e.problems() == [{"parameter": "map", "cell": [1, 2], "message": "bad cell"}]
    plain = ParamError("gamma", "too big", 2.0)
    assert plain.detail() == [{"type": "value_error", "loc": ["query", "gamma"],
                               "msg": "too big", "input": 2.0}]
    assert plain.problems() == [{"parameter": "gamma", "cell": None, "message": "too big"}]
    both = WorldProblems([e, plain])
    assert (both.param, both.value, both.cell, str(both)) == ("map", "S.", (1, 2),
                                                              "bad cell; too big")
    assert both.detail() == [{**e.detail()[0]}, {**plain.detail()[0], "cell": None}]
    assert both.problems() == e.problems() + plain.problems()
    with pytest.raises(ValueError, match="at least one problem"):
        WorldProblems([])


def test_a_curve_and_an_environment_describe_themselves():
    c = Curve("delta", "largest change", "sweep", panel="p", log=True, percent=True,
              smooth=True, log_x=True, reference=0.5, runs=True, live="max_abs_change")
    assert c.describe() == {"name": "delta", "label": "largest change", "x": "sweep",
                            "panel": "p", "log": True, "percent": True, "smooth": True,
                            "log_x": True, "reference": 0.5, "runs": True,
                            "live": "max_abs_change"}
    grid = protocol.environments()["gridworld"]
    assert grid.world({"preset": "cliff", "map": None}) == "GridWorld cliff"
    assert grid.world({"preset": "cliff", "map": "S.G"}) == "GridWorld"


def test_the_registry_lists_environments_and_algorithms_in_the_books_order():
    """Kills: the order's keys, the default algorithm not first, a name registered twice."""
    envs = list(protocol.environments())
    assert envs[0] == "gridworld" and envs.index("frozenlake") < envs.index("bandit")
    algs = list(protocol.algorithms())
    assert algs.index("epsilon_greedy") < algs.index("policy_evaluation") < algs.index("td0")
    fits = protocol.algorithms_for(protocol.environments()["randomwalk"])
    assert fits[0].name == "td0" and "epsilon_greedy" not in [a.name for a in fits]
    alg = protocol.algorithms()["td0"]
    assert protocol.register(alg) is alg
    with pytest.raises(ValueError, match="'td0' is registered twice"):
        protocol.register(protocol.Algorithm(**{**vars(alg)}))
    assert protocol.rng(3).random() == np.random.default_rng(3).random()


def test_a_snapshot_is_immutable_and_its_lazy_fields_are_computed_once():
    """Kills: a lazy field computed on every read or never, a mapping left mutable, an unknown
    field accepted, replace losing a field or computing a lazy one."""
    calls = []

    def v():
        calls.append(1)
        return readonly([1.0, 2.0])

    snap = Snapshot("sweep", 3, lambda: "note", v=v, metrics={"delta": 0.5}, terms=None,
                    arms={"Q": [1]}, updated=(1,), step=4, status=None)
    assert calls == [] and snap.note == "note"
    assert snap.v.tolist() == [1.0, 2.0] and snap.v is snap.v and calls == [1]
    assert snap.metrics == {"delta": 0.5} and snap.arms == {"Q": [1]} and snap.terms is None
    assert (snap.updated, snap.step, snap.status, snap.span) == ((1,), 4, None, 1)
    assert repr(snap) == "Snapshot('sweep', 3, 'note')"
    with pytest.raises(TypeError):
        snap.metrics["delta"] = 1.0
    with pytest.raises(AttributeError, match="a Snapshot is immutable"):
        snap.kind = "x"
    with pytest.raises((AttributeError, TypeError)):  # deleting is refused too
        del snap.kind
    with pytest.raises(TypeError, match="Snapshot has no field 'value'"):
        Snapshot("sweep", 1, value=2)
    lazy = Snapshot("sweep", 1, q=lambda: calls.append(2) or readonly([[0.0]]))
    moved = lazy.replace(iteration=2, status="converged")
    assert calls == [1] and (moved.iteration, moved.status, moved.kind) == (2, "converged",
                                                                            "sweep")
    assert moved.q.tolist() == [[0.0]] and calls == [1, 2]
    done = snap.finished("converged", "Converged.", pi=readonly([[1.0]]))
    assert done.note == "note. Converged." and done.results == {"outcome": "Converged."}
    assert done.status == "converged" and done.pi.tolist() == [[1.0]] and done.step == 4
    a = readonly(np.array([1, 2]))
    assert a.dtype == np.float64 and not a.flags.writeable and readonly(None) is None


def test_episode_and_backup_snapshots_are_made_as_documented():
    ep = Snapshot.episode(5, "ep", 40, {"episode_return": 1.0}, {"v": lambda: readonly([3.0])})
    assert (ep.kind, ep.iteration, ep.note, ep.step) == ("episode", 5, "ep", 40)
    assert ep.metrics == {"episode_return": 1.0} and ep.v.tolist() == [3.0]
    b = Snapshot.backup(2, 7, -1.5, None, "b")
    assert (b.kind, b.iteration, b.note, b.updated, dict(b.v_rows), b.v) == (
        "backup", 2, "b", (7,), {7: -1.5}, None)
    assert Snapshot.backup(1, 0, 0.0, readonly([0.0]), "").v.tolist() == [0.0]


def test_a_block_stands_for_its_moments_in_order():
    """Kills: a block's moment i made for another i, its last moment not the given one,
    curves of unequal lengths accepted, a block replaced whole."""
    last = Snapshot("episode", 3, "last", status="budget_exhausted")
    made = []

    def unit(i):
        made.append(i)
        return Snapshot("episode", i + 1, f"moment {i}")

    block = Snapshot.block(last, {"r": [1.0, 2.0, 3.0]}, unit)
    assert block.span == 3 and block.metrics == {"r": [1.0, 2.0, 3.0]}
    assert block.status == "budget_exhausted" and block.iteration == 3
    assert block.at(2) is last and made == []
    assert [s.note for s in units([Snapshot("sweep", 0), block])] == [
        "", "moment 0", "moment 1", "last"]
    assert made == [0, 1]
    for i in (-1, 3):
        with pytest.raises(IndexError, match=f"a snapshot of 3 moments has no moment {i}"):
            block.at(i)
    with pytest.raises(TypeError, match="a block's moments are its own"):
        block.replace(status=None)
    with pytest.raises(ValueError, match="as many points each"):
        Snapshot.block(last, {"r": [1.0], "s": [1.0, 2.0]}, unit)
    plain = Snapshot("sweep", 1)
    assert plain.at(0) is plain and list(plain.units()) == [plain]
    with pytest.raises(IndexError):
        plain.at(1)


def test_window_sums_are_each_runs_mean_over_the_window():
    """Kills: the window's ends off by one, an open end cut short, the sums shared with the
    values given (a run's array changed later), the count wrong."""
    sums = WindowSums((2, 3))
    given = [np.array([1.0, 10.0]), np.array([2.0, 20.0]), np.array([4.0, 40.0]),
             np.array([8.0, 80.0])]
    for x, v in enumerate(given, 1):
        sums.add(x, {"r": v})
    given[1][:] = 0.0
    assert sums.count == 2 and {k: v.tolist() for k, v in sums.means().items()} == {
        "r": [3.0, 30.0]}
    open_end = WindowSums((3, None))
    for x in range(1, 6):
        open_end.add(x, {"r": [float(x)]})
    assert open_end.means()["r"].tolist() == [4.0]
    assert WindowSums((9, None)).means() == {}


def test_numbers_for_a_sentence():
    """Kills: the digits, the exponent's threshold, the minus sign, infinities."""
    assert [explain.fmt(x) for x in (None, 0.0, -1.75, 12345.0, 1e6, 9.99999e5, 1e-4,
                                     9.9e-5, math.inf, -math.inf, 2 / 3)] == [
        "—", "0", "−1.75", "12345", "10⁶", "999999", "0.0001", "9.9 × 10⁻⁵", "∞",
        "−∞", "0.6667"]
    assert explain.fmt(2 / 3, 2) == "0.67" and explain.fmt(-2e-5, 2) == "−2 × 10⁻⁵"
    # as the book writes them (issue 20): a mantissa's digits, an exact power alone
    assert [explain.fmt(x, 3) for x in (9.49e-7, 1e-6, -1e-9, 1.5e7, 123456789.0, 9.99999e-5)] == [
        "9.49 × 10⁻⁷", "10⁻⁶", "−10⁻⁹", "1.5 × 10⁷", "1.23 × 10⁸", "10⁻⁴"]
    assert explain.fmt(-3.2e-12) == "−3.2 × 10⁻¹²" and explain.fmt(2.5e10) == "2.5 × 10¹⁰"
    assert explain.paren(-2.0) == "(−2)" and explain.paren(2.0) == "2"
    assert explain.count(1, "episode") == "1 episode"
    assert explain.count(2000, "episode") == "2,000 episodes"
    assert explain.count(0, "sweep") == "0 sweeps"


def test_a_backups_common_mistakes():
    """Kills: the forgotten discount kept in, a terminated outcome bootstrapped, the other
    combination of the actions wrong, the values read listed wrong."""
    outcomes = [{"p": 0.5, "r": 1.0, "terminated": False, "v_next": 4.0},
                {"p": 0.5, "r": 2.0, "terminated": True, "v_next": 8.0}]
    terms = {"mode": "expectation", "absorbing": False, "value": 1.5, "actions": [
        {"pi": 0.25, "q": 3.0, "outcomes": outcomes},
        {"pi": 0.75, "q": 1.0, "outcomes": [{"p": 1.0, "r": 1.0, "terminated": False,
                                               "v_next": 0.0}]}]}
    out = mistakes.of_update({"terms": terms})
    assert out == {"table": "V", "action": None, "new": 1.5, "read": [4.0, 8.0, 0.0],
                   "mistakes": [{"name": "forgot gamma", "value": 0.25 * 3.5 + 0.75 * 1.0},
                                {"name": "took the max instead of the expectation",
                                 "value": 3.0}]}
    out = mistakes.of_update({"terms": {**terms, "mode": "max", "value": 3.0}})
    assert out["mistakes"] == [{"name": "forgot gamma", "value": 3.5},
                               {"name": "took the expectation instead of the max",
                                "value": 2.0}]
    assert mistakes.of_update({"terms": {**terms, "absorbing": True}}) is None
    assert mistakes.of_update({"terms": {**terms, "actions": []}}) is None
    assert mistakes.of_update({}) is None and mistakes.of_update({"update": {}}) is None


def test_a_sampled_updates_common_mistakes():
    u = {"old": 1.0, "alpha": 0.5, "error": 2.0, "r": 1.0, "bootstrap": 3.0,
         "terminated": False, "table": "Q", "a": 2}
    assert mistakes.of_update({"update": u}) == {
        "table": "Q", "action": 2, "new": 2.0, "read": [1.0, 3.0],
        "mistakes": [{"name": "forgot gamma", "value": 1.0 + 0.5 * (1.0 + 3.0 - 1.0)}]}
    end = mistakes.of_update({"update": {**u, "terminated": True, "table": "V"}})
    assert end["mistakes"] == [] and end["table"] == "V"
    mc = mistakes.of_update({"update": {"old": 0.0, "alpha": 1.0, "error": 5.0, "g": 5.0,
                                        "terminated": False}})
    assert mc == {"table": "Q", "action": None, "new": 5.0, "read": [0.0], "mistakes": []}


def test_settle_checks_every_value_within_its_limit():
    """Kills: a limit not applied or applied to the default only, a misspelt name's guess or
    its list of valid names wrong, a checked number not of its declared type."""
    params = (Param("max_sweeps", "int", 1000, "", lo=1, hi=100_000, limit="max_sweeps"),
              Param("gamma", "float", 1.0, "", lo=0, hi=1))
    limits = protocol.Limits(max_sweeps=50)
    assert api.capped(params[0], limits).hi == 50 and api.capped(params[0], limits).default == 50
    assert api.capped(params[1], limits) is params[1]
    assert api.capped(params[0].but(hi=None, default=None), limits).hi == 50
    got = api.settle(params, {"gamma": 1}, limits, whose="x")
    assert got == {"max_sweeps": 50, "gamma": 1.0} and isinstance(got["gamma"], float)
    with pytest.raises(ParamError):
        api.settle(params, {"max_sweeps": 51}, limits, whose="x")
    with pytest.raises(api.UnknownParam) as e:
        api.settle(params, {"gama": 0.5}, limits, whose="value_iteration")
    assert str(e.value) == ("'gama' is not a parameter of value_iteration; did you mean "
                            "gamma? (its parameters: max_sweeps, gamma)")
    assert isinstance(e.value, TypeError) and e.value.param == "gama"
    with pytest.raises(api.UnknownParam) as e:
        api.settle((), {"seed": 1}, limits, whose="x", elsewhere={"seed": "give it to run"})
    assert str(e.value) == "'seed' is not a parameter of x; give it to run (its parameters: none)"


def test_a_result_is_the_last_moment_of_the_run():
    """Kills: the result from a block's first moment, curves' points out of order or missing
    their standard errors, a counter read from another attribute."""
    world = rl_core.make("gridworld", preset="sb-4x4")
    result = rl_core.run("value_iteration", world, gamma=1.0)
    assert result.status == "converged" and result.iterations == result.snapshot.iteration
    assert result.counters == {"iterations": result.snapshot.iteration}
    assert len(result.curves["delta"]) == result.iterations
    assert repr(result).startswith("Result('converged', iterations=")
    with pytest.raises(AttributeError, match="a Result has no 'episodes'"):
        result.episodes  # noqa: B018 - the look-up is what raises
    curves = api.Curves((Curve("r", "r", "episode"),))
    curves.add(Snapshot("episode", 1, metrics={"r": 1.0, "r_se": 0.1, "other": 5.0}))
    last = Snapshot("episode", 3, "end", status="budget_exhausted")
    curves.add(Snapshot.block(last, {"r": [2.0, 3.0], "r_se": [0.2, 0.3]},
                              lambda i: Snapshot("episode", i + 2)))
    assert curves.points() == {"r": [1.0, 2.0, 3.0], "r_se": [0.1, 0.2, 0.3]}
    assert repr(world) == "World('GridWorld sb-4x4')" and world.describe()["n_states"] == 16


def test_unknown_names_are_errors_listing_the_valid_ones():
    """Kills: the message or the value of an unknown env or algorithm lost."""
    with pytest.raises(ParamError) as e:
        api.environment_of("gridwrld")
    assert (e.value.param, e.value.value) == ("env", "gridwrld")
    assert str(e.value) == (f"env must be one of {', '.join(protocol.environments())}; got "
                            "'gridwrld'")
    grid = protocol.environments()["gridworld"]
    with pytest.raises(ParamError) as e:
        api.algorithm_of("sarsaa", grid)
    assert (e.value.param, e.value.value) == ("algorithm", "sarsaa")
    assert str(e.value) == (f"algorithm must be one of {', '.join(protocol.algorithms())}; "
                            "got 'sarsaa'")


def test_a_build_goes_through_the_builder_and_checks_the_rules():
    """Kills: the builder given other arguments or its problem dropped, the rules checked on
    other values."""
    env = protocol.environments()["gridworld"]
    values = rl_core.make("gridworld", preset="cliff").values
    seen = []

    def builder(environment, given, limits):
        seen.append((environment, given, limits))
        return "built"

    limits = protocol.Limits()
    assert api.build(env, values, limits, builder=builder) == "built"
    assert seen == [(env, values, limits)]
    checked = []
    ruled = protocol.Environment(**{**vars(env), "check": lambda v, lim: checked.append(
        (v, lim))})
    api.build(ruled, values, limits, builder=builder)
    assert checked == [(values, limits)]


def test_a_run_and_a_stream_start_from_seed_0_and_a_result_reads_its_problems_curves():
    """Kills: the default seed, blocks given to a stream that asked for none, a problem's own
    curves (Example 6.7's % left from A) left out of the result."""
    world = rl_core.make("maximization_bias")
    default = rl_core.run("q_learning", world, episodes=20)
    assert default.curves == rl_core.run("q_learning", world, seed=0, episodes=20).curves
    assert default.curves != rl_core.run("q_learning", world, seed=1, episodes=20).curves
    assert "left_from_a" in default.curves and len(default.curves["left_from_a"]) == 20
    snaps = list(rl_core.stream("q_learning", world, episodes=20))
    assert all(s.span == 1 for s in snaps) and len(snaps) == 20
    assert [s.metrics for s in snaps] == [s.metrics for s in rl_core.stream(
        "q_learning", world, seed=0, episodes=20)]
    assert repr(default) == ("Result('budget_exhausted', episodes=20, steps="
                             f"{default.steps}, runs=1, curves: {', '.join(default.curves)})")
