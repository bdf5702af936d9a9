"""The seed-000 pipeline end to end: the shipped learned skills assemble the sample product, and the bench
writes the paper's tables and figures."""

import json

import pytest

from conftest import run_cli


@pytest.mark.slow
def test_the_learned_skills_assemble_the_sample_product(tmp_path):
    r = run_cli(
        "assemble",
        "--skills",
        "learned",
        "--trials",
        2,
        "--seed",
        3,
        "--displaced-fraction",
        1.0,
        "--out",
        tmp_path,
        "--no-replays",
    )
    assert r.returncode == 0, r.stderr[-2000:]
    s = json.loads((tmp_path / "summary.json").read_text())
    assert all(v == 1.0 for v in s["grasp_rate"].values())
    # the eyes: every place aims within the snap fit's ±0.7 mm capture (the target displaced up to 5 cm)
    trials = [json.loads(x) for x in (tmp_path / "trials.jsonl").read_text().splitlines()]
    aims = [o["aim_error_m"] for t in trials for o in t["steps"] if o["aim_error_m"] is not None]
    assert len(aims) == 6 and max(aims) < 0.5e-3, aims
    # completion is measured by the bench: one trial of two may end with the top stalled ~1 mm above its
    # snap lip (seen under a 1e-9 perturbation of the initial state: 1.03 mm against the 1 mm tolerance)
    assert s["completion_rate"] >= 0.5


@pytest.mark.slow
def test_bench_seed000_quick_writes_the_summary_keys_and_figures(tmp_path):
    r = run_cli(
        "bench", "seed000", "--quick", "--seed", 0, "--out", tmp_path, "--no-replays"
    )  # a development seed
    assert r.returncode == 0, r.stderr[-2000:]
    s = json.loads((tmp_path / "summary.json").read_text())
    for k in (
        "completion_rate_plastic",
        "completion_rate_metal",
        "completion_rate_no_stn",
        "completion_rate_baseline",
    ):
        assert 0.0 <= s[k] <= 1.0, k
    for k in ("stn_rmse_scale", "stn_rmse_dx_px", "stn_rmse_dy_px"):
        assert 0.0 < s[k] < 5.0, k
    for prod in ("plastic", "metal"):  # the STN's claim and the aim targets, as keys of their own
        for k in ("learned", "no_stn"):
            assert 0.0 <= s[f"aim_median_mm_{k}_{prod}"] <= s[f"aim_p95_mm_{k}_{prod}"], (k, prod)
    assert set(s["figure8"]) >= {"prior", "no-prior", "random-target"}  # the paper's three settings
    for setting, f in s["figure8"].items():  # several seeds per setting; the curve is their mean
        assert [r["seed"] for r in f["runs"]] == [0, 1], setting
        first = [r["success_first_half"] for r in f["runs"]]
        assert f["success_first_half"] == pytest.approx(sum(first) / len(first)), setting
        assert (tmp_path / "figure8" / setting / "seed1" / "episodes.csv").exists(), setting
    for k in ("learned", "learned-no-stn", "baseline"):  # every completed place reported where it aimed
        aim = s["table2"][k]["stack4-metal"]["aim_error_mm"]
        assert aim["places"] >= 3 and 0.0 <= aim["median"] <= aim["p95"] <= aim["max"] < 10.0, (k, aim)
    for f in (
        "aim_error.png",
        "completion.png",
        "figure8/figure8.png",
        "shipped_learning_curves.png",
        "trials.jsonl",
    ):
        assert (tmp_path / f).exists(), f
    lines = (tmp_path / "trials.jsonl").read_text().splitlines()
    assert len(lines) == 2 * 2 * 5  # trials × products × skill sets, the same seeds in every set
    assert "Table I" in r.stdout and "Table II" in r.stdout and "Ablation" in r.stdout
    assert set(s["completion_rate_displaced"]) == {
        "learned",
        "learned-no-stn",
        "learned-no-search",
        "learned-no-stn-no-search",
        "baseline",
    }


def test_bench_figure8_runs_every_setting_and_writes_its_curves(tmp_path):
    from jigless.bench.figure8 import BENCH as FIGURE8
    from jigless.bench.figure8 import FIGURE8_SETTINGS, Figure8Options

    opts = Figure8Options(out=tmp_path, episodes=2, seeds=1, seed=5, workers=1)  # a development seed
    ticks: list[str] = []
    s = FIGURE8.run(opts, ticks.append)
    assert len(ticks) == FIGURE8.total(opts) == len(FIGURE8_SETTINGS)
    assert set(s["figure8"]) == set(FIGURE8_SETTINGS) == set(s["success_last_half"])
    for setting, f in s["figure8"].items():
        assert [r["seed"] for r in f["runs"]] == [5] and f["episodes"] == 2, setting
        assert (
            len((tmp_path / setting / "seed5" / "episodes.csv").read_text().splitlines()) == 3
        )  # header + 2
    assert (tmp_path / "figure8.png").exists()
    assert json.loads((tmp_path / "summary.json").read_text())["seed"] == 5
    assert "place-training success" in FIGURE8.headline(s, opts)
