"""`train_q` with validation rounds: the model written is the best round's network, chosen on validation
episodes that neither training nor the end's tests draw, and a resumed run keeps the choice."""

from __future__ import annotations

import csv
from dataclasses import replace

import torch

from jigless.cad import analyze, read_step
from jigless.learning.heightmap_dqn import Learner
from jigless.samples import sample_path
from jigless.training.q_train import QTrainRun, train_q


def test_validation_rounds_choose_the_model_and_survive_a_resume(tmp_path):
    product = read_step(sample_path("stack4-plastic"))
    plan = analyze(product)
    run = QTrainRun(kind="place", episodes=4, seed=3, eval_episodes=0, val_every=2, val_episodes=2)
    run = replace(run, place_env=replace(run.place_env, cad_prior=True))
    first = train_q(product, plan, replace(run, episodes=2), tmp_path, resume=False)
    assert first["selected"]["episode"] == 2  # the only round so far
    metrics = train_q(product, plan, run, tmp_path, resume=True)  # continues at episode 2

    rows = list(csv.DictReader((tmp_path / "validation.csv").open()))
    assert [int(r["episode"]) for r in rows] == [2, 4]
    assert all(int(r["episodes"]) == 2 and 0 <= int(r["successes"]) <= 2 for r in rows)
    best = max(rows, key=lambda r: (int(r["successes"]), -float(r["mean_error_m"]), -int(r["episode"])))
    sel = metrics["selected"]
    assert sel["episode"] == int(best["episode"]) and sel["successes"] == int(best["successes"])

    meta = Learner.load_meta(tmp_path / "place.pt")
    assert meta["selected"]["episode"] == sel["episode"] and meta["selected"]["val_episodes"] == 2
    saved = Learner.load_net(tmp_path / "place.pt").state_dict()
    kept = torch.load(tmp_path / "checkpoint.pt", weights_only=False)["best"]["net"]
    assert all(torch.equal(saved[k], kept[k]) for k in saved)  # the chosen round's network, not the last

    from jigless.report.html import write_report

    write_report(tmp_path)  # a training run's report films the greedy policy of its last checkpoint
    page = (tmp_path / "report.html").read_text()
    assert "the greedy place policy of checkpoint.pt" in page and page.count("<video") == 1
    assert "id='curves'" in page and "checkpoint.pt" in page
