"""``env.obs_commands`` = N: the last N commanded ω appended to the observation (newest first,
0 at reset): the PID's state ω(t-1) and, under a loop delay, the commands still in flight."""

from pathlib import Path

import numpy as np
import pytest

from lsacpid import config
from lsacpid.errors import ConfigError
from lsacpid.experiments import testing
from lsacpid.experiments.testcache import check_test_overrides
from lsacpid.task.env import LineFollowEnv
from lsacpid.training import runner

ROOT = Path(__file__).resolve().parents[1]


def test_observation_carries_the_last_commands(short_path):
    plain = LineFollowEnv(path=str(short_path), episode={"obs_commands": 0})  # the paper's 13 entries
    env = LineFollowEnv(path=str(short_path), episode={"max_steps": 12})  # the default: 2 commands
    assert env.cfg.episode.obs_commands == 2 and env.observation_space.shape == (15,)
    a = np.array([1.0, 1.0, 0.0, 0.0, 0.0, 0.0], dtype=np.float32)  # large P and I: ω moves
    obs, _ = env.reset(seed=3)
    obs13, _ = plain.reset(seed=3)
    assert np.array_equal(obs[13:], [0.0, 0.0]) and np.array_equal(obs[:13], obs13)
    sent = []
    done = False
    while not done:
        obs, _, term, trunc, _ = env.step(a)
        plain_obs, *_ = plain.step(a)
        sent.insert(0, env.pid.omega)  # what the PID commanded this step
        assert env.observation_space.contains(obs) and np.array_equal(obs[:13], plain_obs)
        np.testing.assert_allclose(obs[13:], (sent + [0.0, 0.0])[:2], atol=1e-6)
        done = term or trunc
    assert max(abs(w) for w in sent) > 0.05  # the test saw commands, not only zeros
    env.close()
    plain.close()


def test_a_run_with_the_option_trains_tests_and_checks_its_range(tmp_path, tiny):
    cfg = config.compose([*tiny, "run.episodes=2"])  # the default: 2 commands
    run_dir = tmp_path / "cmds"
    runner.train(cfg, run_dir, progress=False)
    agent, _ = testing.load_policy(config.load_run_config(run_dir), run_dir, 15, 6)
    assert agent.obs_dim == 15
    summary, out, _ = testing.test_run(run_dir, episodes=1)
    assert out.is_file() and summary["trials"] == 1
    with pytest.raises(ConfigError, match="env.obs_commands"):
        check_test_overrides(["env.obs_commands=0"])
    with pytest.raises(ConfigError, match="env.obs_commands"):
        config.compose(["env.obs_commands=11"])
    # the idealised world (no delay) keeps the paper's 13 entries, and so do older run folders
    assert config.compose(["robot=p3at_ideal"]).env.obs_commands == 0
    assert config.PREDATED_KEYS["env"] == {"obs_commands": 0}
    assert config.load_run_config(ROOT / "models" / "ideal" / "model2").env.obs_commands == 0



def _rule_table(folder, results):
    """A cross-validate table of fake runs in ``folder``, written to ``folder/xv.csv`` and
    returned as rows; results is {(obs_commands, seed): [(successes of 20, e_m) per path]}."""
    import csv

    rows = []
    for (k, seed), per_path in results.items():
        run = folder / f"env.obs_commands={k}__seed={seed}"
        run.mkdir(parents=True)
        (run / "config.yaml").write_text(config.to_yaml(config.compose([f"env.obs_commands={k}", f"seed={seed}"])))
        rows += [{"model": run.name, "run_dir": str(run), "path": f"path{i + 1}", "trials": "20", "successes": str(s),
                  "success_rate": str(s / 20), "mean_abs_em": str(em), "mean_steps": "800", "robot": "p3at",
                  "overrides": ""} for i, (s, em) in enumerate(per_path)]
    with open(folder / "xv.csv", "w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    return rows


def test_the_observation_rule_picks_higher_success_then_lower_error(tmp_path, monkeypatch):
    import sys

    from lsacpid.experiments import seed_stats

    sys.path.insert(0, str(ROOT / "scripts"))
    import observation_rule

    monkeypatch.setattr(seed_stats, "REPS", 200)  # the rule reads point IQMs; the CIs are only printed

    better = {(0, s): [(20, 0.1), (18, 0.1), (15, 0.1)] for s in range(3)}
    better.update({(2, s): [(20, 0.2), (20, 0.2), (19, 0.2)] for s in range(3)})
    chosen, lines = observation_rule.choose(observation_rule.run_scores(_rule_table(tmp_path / "a", better)))
    assert chosen == 2 and "higher IQM success rate" in lines[-1]
    tied = {(0, s): [(20, 0.1)] * 3 for s in range(3)} | {(2, s): [(20, 0.2)] * 3 for s in range(3)}
    chosen, lines = observation_rule.choose(observation_rule.run_scores(_rule_table(tmp_path / "b", tied)))
    assert chosen == 0 and "lower IQM mean abs e_m" in lines[-1]
    out = tmp_path / "rule.md"
    assert observation_rule.main([str(tmp_path / "b" / "xv.csv"), "--out", str(out)]) == 0
    assert "**The rule's choice: env.obs_commands=0**" in out.read_text()
