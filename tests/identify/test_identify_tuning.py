"""Closing the loop: gains tuned on the *identified* robot, run on the true robot, score within 1 %
of gains tuned on the true robot (the study's objective, tuning/tiny_2dof.toml), and gains tuned on
the prior guess (no identification) do not."""

from __future__ import annotations

import pytest
from identify_helpers import DATA, excitation_log
from repo_paths import TUNING

from fjr_symbolic.gains import paper_gains
from fjr_symbolic.identify import identify
from fjr_symbolic.robot import load_robot
from fjr_symbolic.tune import load_study, vector_from_gains
from fjr_symbolic.tune.objective import TuneProblem
from fjr_symbolic.tune.run import tune


@pytest.mark.slow
def test_gains_tuned_on_the_identified_robot(tmp_path):
    true = load_robot(DATA / "heldout_2dof.toml")
    prior = load_robot(DATA / "heldout_2dof_prior.toml")
    identified = identify(prior, [excitation_log(prior, true, tmp_path / "fit.csv", seed=0)]).robot
    study = load_study(TUNING / "tiny_2dof.toml")
    start = paper_gains(2).pbc_lse
    tuned = {name: tune(robot, study, start, progress=False).tuned for name, robot in
             (("true", true), ("identified", identified), ("prior", prior))}
    on_true = TuneProblem(true, study, start, (true,))
    score = {name: float(on_true.evaluate(vector_from_gains(study, g)[None]).objective[0])
             for name, g in tuned.items()}
    start_score = float(on_true.evaluate(vector_from_gains(study, start)[None]).objective[0])
    print(f"objective on the true robot: start {start_score:.4g}, tuned on true {score['true']:.4g}, "
          f"tuned on identified {score['identified']:.4g}, tuned on the prior guess {score['prior']:.4g}")
    gap = {k: (score[k] - score["true"]) / score["true"] for k in ("identified", "prior")}
    print(f"relative gap to tuned on true: identified {gap['identified']:.3%}, prior {gap['prior']:.3%}")
    assert score["true"] < start_score  # the tuning did something
    # measured: identified 0.00 %, prior +2.30 %; a 10 % bound passed the prior, i.e. no identification at all
    assert abs(gap["identified"]) <= 0.01
    assert gap["prior"] > 0.01
