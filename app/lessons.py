"""The lessons on the front page: the book's examples, each one click from running."""

from __future__ import annotations

from dataclasses import dataclass
from urllib.parse import parse_qsl, urlencode


@dataclass(frozen=True)
class Link:
    label: str
    page: str  # lab, compare or study
    query: tuple[tuple[str, object], ...]
    names: tuple[str, ...] = ()  # the runs' (or studies') names as the book's figure has them
    # moments the book shows, marked on the lab's timeline: (label, iteration; None: the
    # run's end), under a title ("Figure 4.1")
    marks: tuple[tuple[str, int | None], ...] = ()
    marks_title: str = ""

    @property
    def url(self) -> str:
        return f"/{self.page}?" + urlencode([(k, str(v).lower() if isinstance(v, bool) else v)
                                             for k, v in self.query])


@dataclass(frozen=True)
class Lesson:
    id: str
    book: str
    title: str
    sentence: str
    links: tuple[Link, ...]


def lesson_of(page: str, items: list[tuple[str, str]]) -> tuple[Lesson, Link] | None:
    """The lesson whose link opens exactly this page with these query items (the page then
    names its figure, and its runs as the figure does), or None."""
    for lesson in LESSONS:
        for link in lesson.links:
            if link.page == page and parse_qsl(link.url.split("?", 1)[1],
                                               keep_blank_values=True) == list(items):
                return lesson, link
    return None


def _q(**kw: object) -> tuple[tuple[str, object], ...]:
    return tuple(kw.items())


GRID_55 = _q(env="gridworld", preset="sb-5x5", gamma=0.9)
CLIFF = (("env", "gridworld"), ("preset", "cliff"), ("algorithm", "sarsa"),
         ("algorithm", "q_learning"), ("alpha", 0.5), ("epsilon", 0.1), ("episodes", 500),
         ("runs", 20))
BLACKJACK = _q(env="blackjack", algorithm="mc_prediction", policy="stick_20")
TESTBED = (("env", "bandit"), ("runs", 2000), ("steps", 1000), ("every", 5))

# the rows of Figure 4.1: the values and greedy policies after k = 0, 1, 2, 3, 10 sweeps and
# at convergence
FIGURE_4_1 = (("k = 0", 0), ("k = 1", 1), ("k = 2", 2), ("k = 3", 3), ("k = 10", 10),
              ("k = ∞", None))

LESSONS: tuple[Lesson, ...] = (
    Lesson("example-3-5", "Example 3.5", "The 5x5 gridworld: v_π and v*",
           "Jumps from A and B pay off, so even the random policy values the cells near A; "
           "the optimal values show where it pays to head.",
           (Link("v_π of the random policy", "lab", GRID_55 + _q(algorithm="policy_evaluation")),
            Link("v* by value iteration", "lab", GRID_55 + _q(algorithm="value_iteration")))),
    Lesson("example-4-1", "Example 4.1", "Policy evaluation, sweep by sweep",
           "Watch −1 per step spread out from the two terminal corners until v_π settles at "
           "−14, −18, −20, −22; tick the greedy policy: its arrows are optimal long before the "
           "values are.",
           (Link("every state backup", "lab", _q(env="gridworld", preset="sb-4x4",
                                                  algorithm="policy_evaluation", gamma=1,
                                                  granularity="state", max_sweeps=10),
                 marks=FIGURE_4_1[:-1], marks_title="Figure 4.1"),
            Link("sweep by sweep", "lab", _q(env="gridworld", preset="sb-4x4",
                                             algorithm="policy_evaluation", gamma=1),
                 marks=FIGURE_4_1, marks_title="Figure 4.1"))),
    Lesson("example-4-2", "Example 4.2, Figure 4.2", "Jack's car rental: policy iteration",
           "From moving no cars (π₀), four improvements reach the stable π₄: move cars to "
           "the second location when the first is full, and back when it is empty.",
           (Link("policy iteration", "lab", _q(env="car_rental", algorithm="policy_iteration",
                                               gamma=0.9)),
            Link("Exercise 4.7: free shuttle, parking", "lab", _q(
                env="car_rental", algorithm="policy_iteration", gamma=0.9,
                exercise_4_7=True)))),
    Lesson("example-4-3", "Example 4.3, Figure 4.3", "The gambler's problem: value iteration",
           "With pₕ = 0.4 the values after sweeps 1, 2 and 3 climb towards v*; the optimal "
           "stakes are not unique, and the dots show every one of them (Exercise 4.8).",
           (Link("value iteration, pₕ = 0.4", "lab", _q(env="gambler", p_h=0.4,
                                                        algorithm="value_iteration",
                                                        theta=1e-9)),
            Link("pₕ = 0.25", "lab", _q(env="gambler", p_h=0.25, algorithm="value_iteration",
                                       theta=1e-9)))),
    Lesson("frozenlake-4x4", "Gymnasium FrozenLake", "FrozenLake 4x4: planning, then learning",
           "Value iteration knows the slippery ice exactly; Q-learning has to find the same "
           "careful route by falling into holes.",
           (Link("value iteration", "lab", _q(env="frozenlake", preset="4x4",
                                              algorithm="value_iteration", gamma=0.99)),
            Link("Q-learning", "lab", _q(env="frozenlake", preset="4x4", algorithm="q_learning",
                                         gamma=0.99, episodes=3000, every=10)))),
    Lesson("frozenlake-8x8", "Gymnasium FrozenLake", "FrozenLake 8x8: a longer way round",
           "On the big lake the safest path hugs the edges; value iteration shows it at once, "
           "Q-learning needs thousands of episodes.",
           (Link("value iteration", "lab", _q(env="frozenlake", preset="8x8",
                                              algorithm="value_iteration", gamma=0.99)),
            Link("Q-learning", "lab", _q(env="frozenlake", preset="8x8", algorithm="q_learning",
                                         gamma=0.99, episodes=10000, every=50)))),
    Lesson("example-5-1", "Example 5.1, Figure 5.1", "Blackjack: Monte Carlo prediction",
           "The value of sticking only on 20 or 21, learned from returns: after 10,000 "
           "episodes the estimates are noisy, after 500,000 they match the exact values "
           "(the RMS error curve is measured against them).",
           (Link("10,000 episodes", "lab", BLACKJACK + _q(episodes=10000, every=10)),
            Link("500,000 episodes", "lab", BLACKJACK + _q(episodes=500000, every=1000)))),
    Lesson("figure-5-2", "Example 5.3, Figure 5.2", "Blackjack: Monte Carlo ES finds the "
           "optimal policy",
           "Exploring starts try every state and action; the greedy policy converges to the "
           "book's strategy (value iteration on the exact model gives it at once).",
           (Link("Monte Carlo ES, 500,000 episodes", "lab", _q(
               env="blackjack", algorithm="mc_control_es", episodes=500000, every=1000)),
            Link("v* and π* by value iteration", "lab", _q(env="blackjack",
                                                             algorithm="value_iteration")))),
    Lesson("figure-5-3", "Example 5.4, Figure 5.3", "Ordinary against weighted importance "
           "sampling",
           "Player 13, dealer 2, usable ace: the random policy's episodes estimate the value "
           "(−0.27726) of sticking on 20; weighted importance sampling has far lower error early.",
           (Link("compare, 100 runs", "compare", (
               ("env", "blackjack"), ("player_sum", 13), ("dealer", 2), ("usable_ace", True),
               ("algorithm", "mc_off_policy_prediction"), ("sampling", "ordinary"),
               ("sampling", "weighted"), ("episodes", 10000), ("runs", 100), ("every", 10)),
                 names=("Ordinary importance sampling", "Weighted importance sampling")),)),
    Lesson("figure-5-4", "Example 5.5, Figure 5.4", "Infinite variance: ordinary importance "
           "sampling on one state",
           "Always going left is worth 1; ten runs of ordinary importance sampling from random "
           "behaviour jump about and have not settled after 10,000 episodes.",
           (Link("ten runs", "lab", _q(env="one_state", algorithm="mc_off_policy_prediction",
                                       sampling="ordinary", episodes=10000, runs=10,
                                       every=10)),)),
    Lesson("example-6-6", "Example 6.6", "Cliff walking: Sarsa against Q-learning",
           "Q-learning learns the optimal path along the edge but falls while exploring; "
           "Sarsa takes the safe road and earns more online.",
           (Link("compare, 20 runs", "compare", CLIFF),)),
    Lesson("example-6-5", "Example 6.5", "Windy gridworld with Sarsa",
           "The wind pushes up; Sarsa's episodes get shorter until it finds the 15-step path.",
           (Link("Sarsa", "lab", _q(env="gridworld", preset="windy", algorithm="sarsa",
                                    alpha=0.5, epsilon=0.1, episodes=170)),)),
    Lesson("example-6-2", "Example 6.2", "The random walk: TD(0) against Monte Carlo",
           "Both approach the true values 1/6 ... 5/6; TD's RMS error falls faster at these "
           "step sizes.",
           (Link("compare, 100 runs", "compare", (
               ("env", "randomwalk"), ("algorithm", "td0"), ("algorithm", "mc_prediction"),
               ("alpha", 0.1), ("alpha", 0.02), ("alpha_schedule", "constant"), ("q0", 0.5),
               ("episodes", 100), ("runs", 100))),
            Link("TD(0) step by step", "lab", _q(env="randomwalk", algorithm="td0", alpha=0.1,
                                                 q0=0.5, episodes=100, granularity="step")))),
    Lesson("figure-2-2", "Figure 2.2", "The 10-armed testbed: greedy against ε-greedy",
           "Greedy locks onto a good-looking arm and finds the best one in about a third of the "
           "runs; a little exploration wins in the long run.",
           (Link("compare, 2000 runs", "compare", TESTBED + (
               ("algorithm", "epsilon_greedy"), ("epsilon", 0), ("epsilon", 0.01),
               ("epsilon", 0.1))),)),
    Lesson("figure-2-3", "Figure 2.3", "Optimistic initial values",
           "Q₁ = 5 makes a greedy learner try every arm; it starts badly and ends better than "
           "realistic ε-greedy.",
           (Link("compare", "compare", TESTBED + (
               ("algorithm", "epsilon_greedy"), ("q0", 5), ("q0", 0), ("epsilon", 0),
               ("epsilon", 0.1), ("alpha", 0.1))),)),
    Lesson("figure-2-4", "Figure 2.4", "Upper-confidence-bound action selection",
           "UCB spikes at step 11, when every arm has been tried once, and then beats "
           "ε-greedy.",
           (Link("compare", "compare", TESTBED + (
               ("algorithm", "ucb"), ("algorithm", "epsilon_greedy"), ("c", 2),
               ("epsilon", 0.1))),)),
    Lesson("exercise-2-5", "Exercise 2.5", "Non-stationary bandits",
           "When the true values drift, sample averages forget too slowly; a constant step "
           "size keeps up.",
           (Link("compare, 10,000 steps", "compare", (
               ("env", "bandit"), ("testbed", "nonstationary"), ("runs", 500),
               ("steps", 10000), ("every", 50), ("algorithm", "epsilon_greedy"),
               ("alpha", ""), ("alpha", 0.1), ("epsilon", 0.1))),)),
    Lesson("figure-2-1", "Figure 2.1", "The 10-armed testbed's reward distributions",
           "Each arm pays a reward from N(q*(a), 1): the boxes around the true values show how "
           "much one pull can mislead.",
           (Link("the arms, one run", "lab", _q(env="bandit", runs=1, steps=200,
                                                 algorithm="epsilon_greedy")),)),
    Lesson("figure-2-5", "Figure 2.5", "Gradient bandit with and without a baseline",
           "On a testbed with q*(a) ~ N(4, 1) the average-reward baseline matters: without it, "
           "every reward looks good and the preferences learn far more slowly.",
           (Link("compare", "compare", (
               ("env", "bandit"), ("mean", 4), ("runs", 2000), ("steps", 1000), ("every", 5),
               ("algorithm", "gradient_bandit"), ("alpha", 0.1), ("alpha", 0.4),
               ("alpha", 0.1), ("alpha", 0.4), ("baseline", True), ("baseline", True),
               ("baseline", False), ("baseline", False))),)),
    Lesson("figure-2-6", "Figure 2.6", "A parameter study of the bandit methods",
           "Average reward over the first 1000 steps against each method's parameter: every "
           "method has an inverted U, best in the middle; UCB does best on this testbed.",
           (Link("study, 2000 runs", "study", (
               ("env", "bandit"), ("runs", 2000), ("steps", 1000),
               ("metric", "average_reward"),
               ("algorithm", "epsilon_greedy"), ("algorithm", "gradient_bandit"),
               ("algorithm", "ucb"), ("algorithm", "epsilon_greedy"),
               ("sweep", "epsilon"), ("sweep", "alpha"), ("sweep", "c"), ("sweep", "q0"),
               ("values", "2^-7..2^-2"), ("values", "2^-5..2^2"), ("values", "2^-4..2^2"),
               ("values", "2^-2..2^2"),
               ("epsilon", ""), ("epsilon", ""), ("epsilon", ""), ("epsilon", 0),
               ("alpha", ""), ("alpha", ""), ("alpha", ""), ("alpha", 0.1)),
                 names=("ε-greedy", "gradient bandit", "UCB",
                        "greedy with optimistic initialization α = 0.1")),)),
    Lesson("contextual-bandits", "Section 2.9, Exercise 2.10", "Contextual bandits",
           "Two 2-armed tasks, A (0.1, 0.2) and B (0.9, 0.8), one per step at random. Not told "
           "which, every arm is worth 0.5 on average, so 0.5 per step is the best there is; "
           "told which, the best is (0.2 + 0.9) / 2 = 0.55.",
           (Link("compare shown and hidden", "compare", (
               ("env", "contextual_bandit"), ("preset", "exercise-2.10"), ("runs", 2000),
               ("steps", 1000), ("every", 5), ("algorithm", "epsilon_greedy"),
               ("show_context", True), ("show_context", False))),
            Link("10-armed tasks", "compare", (
                ("env", "contextual_bandit"), ("preset", "testbed"), ("contexts", 4),
                ("runs", 500), ("steps", 2000), ("every", 10), ("algorithm", "ucb"),
                ("show_context", True), ("show_context", False))))),
    Lesson("figure-6-2", "Figure 6.2, Example 6.3", "Batch updating: TD against Monte Carlo",
           "After each episode both sweep every episode so far until their values settle; "
           "batch TD(0), which fits a model of the walk, ends below batch Monte Carlo.",
           (Link("compare, 100 runs", "compare", (
               ("env", "randomwalk"), ("algorithm", "td0"), ("algorithm", "mc_prediction"),
               ("batch", True), ("alpha", 0.001), ("alpha_schedule", "constant"),
               ("q0", 0.5), ("episodes", 100), ("runs", 100))),)),
    Lesson("figure-6-3", "Figure 6.3", "Sarsa, Expected Sarsa and Q-learning over α",
           "Cliff walking: the return per episode over the first 100 episodes (interim) and "
           "over a long run (asymptotic); Expected Sarsa keeps its performance at every α.",
           (Link("study", "study", (
               ("env", "gridworld"), ("preset", "cliff"), ("metric", "episode_return"),
               ("sweep", "alpha"), ("values", "0.1,0.2,0.3,0.4,0.5,0.6,0.7,0.8,0.9,1.0"),
               ("algorithm", "sarsa"), ("algorithm", "expected_sarsa"),
               ("algorithm", "q_learning"), ("algorithm", "sarsa"),
               ("algorithm", "expected_sarsa"), ("algorithm", "q_learning"),
               ("episodes", 100), ("episodes", 100), ("episodes", 100),
               ("episodes", 1000), ("episodes", 1000), ("episodes", 1000),
               ("runs", 50), ("runs", 50), ("runs", 50), ("runs", 5), ("runs", 5),
               ("runs", 5))),)),
    Lesson("figure-6-5", "Figure 6.5, Example 6.7", "Maximization bias: Q-learning against "
           "Double Q-learning",
           "Some of B's noisy actions look good early, so Q-learning goes left from A far more "
           "often than the 5% an ε-greedy optimal policy would; Double Q-learning is "
           "hardly fooled.",
           (Link("compare, 1000 runs", "compare", (
               ("env", "maximization_bias"), ("algorithm", "q_learning"),
               ("algorithm", "double_q_learning"), ("epsilon", 0.1), ("alpha", 0.1),
               ("episodes", 300), ("runs", 1000))),)),
)
