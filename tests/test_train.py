"""``mjworm train``: a tiny PPO training and its evaluation against the paper's policy.

Needs the optional extra ``mjworm[rl]`` (Stable-Baselines3, torch); skipped without it. The
command's input errors are checked either way.
"""

from __future__ import annotations

import json

import pytest

from mjworm.cli import main


def test_train_names_bad_input(tmp_path, capsys):
    assert main(["train", "walk", "--out", str(tmp_path)]) == 2
    assert "walk" in capsys.readouterr().err
    assert main(["train", "gait", "--seeds", "0", "--out", str(tmp_path)]) == 2
    assert main(["train", "gait", "--evaluate-only", "--out", str(tmp_path)]) == 2
    assert "model.zip" in capsys.readouterr().err


@pytest.mark.slow
def test_a_short_training_is_saved_and_evaluated_against_the_paper(tmp_path, capsys):
    pytest.importorskip("stable_baselines3")
    out = tmp_path / "train"
    code = main(["train", "gait", "--timesteps", "1024", "--envs", "2", "--time-limit", "0.4",
                 "--seeds", "2", "--out", str(out)])
    assert code == 0
    for name in ("model.zip", "normalization.pkl", "learning_curve.json",
                 "learning_curve.png", "evaluation.json"):
        assert (out / name).is_file(), name
    result = json.loads((out / "evaluation.json").read_text())
    assert result["seeds"] == [1000, 1001]
    assert set(result["summary"]) == {"trained PPO", "paper's TransitionPolicy"}
    paper = result["episodes"]["paper's TransitionPolicy"]
    assert all(0 <= e["episode_return"] <= 20 for e in paper)  # 20 steps of reward <= 1
    assert all(e["distance"] > 0 for e in paper)
    assert "| trained PPO |" in capsys.readouterr().out
    assert main(["train", "gait", "--timesteps", "1024", "--out", str(out)]) == 2  # no --force


@pytest.mark.slow
def test_an_egocentric_training_is_evaluated_on_its_observations_and_scheme(tmp_path):
    pytest.importorskip("stable_baselines3")
    out = tmp_path / "train"
    assert main(["train", "gait", "--timesteps", "1024", "--envs", "2", "--time-limit", "0.4",
                 "--seeds", "1", "--egocentric", "--out", str(out)]) == 0
    saved = json.loads((out / "learning_curve.json").read_text())
    result = json.loads((out / "evaluation.json").read_text())
    assert saved["task_kwargs"]["egocentric"] is True
    assert result["task_kwargs"]["egocentric"] is True
    assert result["integration"] == result["trained_integration"] == saved["integration"]


def test_comparison_plot_draws_each_curve(tmp_path):
    from matplotlib.image import imread

    from mjworm.suite import train

    curve = [{"steps": 1000 * k, "episode_return": float(k), "mean_reward": 0.1}
             for k in range(1, 6)]
    path = tmp_path / "compare.png"
    train.plot_comparison({"-v0": curve, "-v1": [dict(p, episode_return=None) for p in curve]},
                          path, title="t")
    assert imread(path).std() > 0.01
    assert "egocentric, -v1" in train.curve_title("gait", {"egocentric": True})
    assert "absolute, -v0" in train.curve_title("gait", {})
