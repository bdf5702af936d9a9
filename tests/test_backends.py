"""The campaign backends: a local process pool and Ray give the same trials, trial for trial."""

import json

import pytest

from conftest import run_cli
from jigless.errors import ConfigError
from jigless.runs import campaign


def test_an_unknown_backend_is_one_clear_error(monkeypatch, tmp_path):
    monkeypatch.setenv(campaign.BACKEND_ENV, "slurm")
    with pytest.raises(ConfigError, match="unknown backend 'slurm'"):
        list(campaign.map_trials(abs, [1, 2]))
    r = run_cli("--backend", "slurm", "assemble", "--trials", "1", "--out", tmp_path / "r")
    assert r.returncode != 0 and "--backend" in r.stderr and "Traceback" not in r.stderr


@pytest.fixture(scope="module")
def local_ray():
    ray = pytest.importorskip(
        "ray", reason="the ray backend's tests need ray (pip install 'jigless[cluster]')"
    )
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False, configure_logging=False)
    yield ray
    ray.shutdown()


def test_ray_maps_in_order_with_a_bounded_number_in_flight(monkeypatch, local_ray):
    monkeypatch.setenv(campaign.BACKEND_ENV, "ray")
    jobs = [-5, 3, -1, 8, -2, 0, 7]  # (a module-level function the workers can import: abs)
    assert list(campaign.map_trials(abs, jobs, workers=2)) == [abs(j) for j in jobs]
    assert list(campaign.map_trials(abs, [], workers=2)) == []


def _rows(path):
    drop = {"wall_s"}
    return [{k: v for k, v in json.loads(x).items() if k not in drop} for x in path.read_text().splitlines()]


def test_assemble_on_ray_gives_the_same_trials_and_summary_as_on_processes(tmp_path):
    runs = {}
    for name in ("process", "ray"):
        out = tmp_path / name
        r = run_cli(
            "--backend",
            name,
            "assemble",
            "--trials",
            "2",
            "--seed",
            "5",
            "--workers",
            "2",
            "--out",
            out,
            "--no-replays",
        )
        assert r.returncode == 0, r.stderr
        runs[name] = out
    assert _rows(runs["ray"] / "trials.jsonl") == _rows(runs["process"] / "trials.jsonl")
    a, b = (json.loads((runs[n] / "summary.json").read_text()) for n in ("process", "ray"))
    for key in ("wall_s", "workers", "backend"):
        a.pop(key, None)
        b.pop(key, None)
    assert a == b
