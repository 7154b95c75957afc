import json

from app.cli import main


def test_run_prints_values_and_arrows(capsys):
    assert main(["run", "--env", "gridworld", "--preset", "sb-4x4", "--algorithm",
                 "value_iteration", "--gamma", "1"]) == 0
    out = capsys.readouterr().out
    assert "converged" in out and "-3.00" in out and "\u2190" in out and "G" in out


def test_run_json_and_frames(capsys):
    assert main(["run", "--algorithm", "policy_evaluation", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["status"] == "converged"
    assert main(["run", "--max-sweeps", "2", "--frames"]) == 0
    lines = [json.loads(x) for x in capsys.readouterr().out.splitlines()]
    assert lines[0]["event"] == "meta" and lines[-1]["event"] == "done" and len(lines) == 4


def test_run_bad_parameter_says_which(capsys):
    assert main(["run", "--gamma", "3"]) == 2
    assert "gamma must be" in capsys.readouterr().err


def test_run_help_lists_the_algorithms_options(capsys):
    assert main(["run", "--env", "gridworld", "--algorithm", "sarsa", "--help"]) == 0
    assert "--alpha" in capsys.readouterr().out
