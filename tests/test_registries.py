"""Every registry entry meets its registry's contract, so a new entry is covered the day it is added
(dm_control's manipulation_test is the model). Registries with tests of their own: ``ROBOTS``
(tests/test_robots.py), ``STRATEGIES`` (tests/test_insertion_skill.py), Gymnasium ids (tests/test_envs.py).
"""

from __future__ import annotations

import dataclasses
import json

import mujoco
import numpy as np
import pytest
from typer.testing import CliRunner

from jigless.bench import BENCHES, bench
from jigless.cad import analyze, read_step
from jigless.errors import UnknownNameError
from jigless.samples import SAMPLES, export_sample
from jigless.sim.config import CellConfig, precision_cell
from jigless.sim.world import build_world
from jigless.skills.registry import SKILL_SETS, skill_set


@pytest.mark.parametrize("name", sorted(SAMPLES))
def test_every_sample_reads_plans_and_builds_a_scene_that_steps_without_warnings(name, tmp_path):
    product = read_step(export_sample(name, tmp_path / f"{name}.step"))
    plan = analyze(product)
    assert plan.steps[0].part == plan.base
    assert {s.part for s in plan.steps} == set(product.names)
    cfg = precision_cell() if name.startswith("peghole") else CellConfig()
    world = build_world(product, plan, cfg)
    for _ in range(200):
        mujoco.mj_step(world.model, world.data)
    assert not any(w.number for w in world.data.warning), name
    assert np.all(np.isfinite(world.data.qpos))


@pytest.mark.parametrize("name", sorted(SKILL_SETS))
def test_every_skill_set_gives_a_grasp_and_a_place_skill(name):
    grasp, place = skill_set(name)
    for skill in (grasp, place):
        assert isinstance(skill.name, str) and skill.name
        assert callable(skill.run)
    assert grasp.name != place.name


def test_an_unknown_registry_name_is_one_clear_error():
    with pytest.raises(UnknownNameError, match=r"valid: .*baseline"):
        skill_set("nope")
    with pytest.raises(UnknownNameError, match=r"valid: .*seed000"):
        bench("nope")


@pytest.mark.parametrize("name", sorted(BENCHES))
def test_every_bench_loads_documents_its_options_and_has_a_command(name):
    from jigless.cli import app

    b = bench(name)
    assert b.name == name
    fields = dataclasses.fields(b.options)
    assert fields, name
    for f in fields:
        assert f.default is not dataclasses.MISSING, f"{name}.{f.name} has no default"
        assert f.metadata.get("help"), f"{name}.{f.name} has no help"
    opts = b.options()
    total = b.total(opts)
    assert total is None or total > 0
    r = CliRunner().invoke(app, ["bench", name, "--help"])
    assert r.exit_code == 0, r.output
    for f in fields:
        flag = f.name.replace("_", "-")
        assert f"--{flag}" in r.output or f"[{flag}]" in r.output.lower()


def test_a_bench_runs_through_the_generic_command_and_prints_its_summary_as_json():
    from conftest import run_cli

    r = run_cli("bench", "inference", "--repeats", "1", "--json")  # (it pins its process to one core)
    assert r.returncode == 0, r.stderr
    res = json.loads(r.stdout)
    assert res["decision_ms"] > 0


@pytest.mark.parametrize("name", sorted(BENCHES))
def test_every_bench_defaults_to_a_held_out_seed(name):
    from jigless.bench.seeds import FIRST_HELD_OUT, USED_IN_DEVELOPMENT, is_development

    fields = {f.name: f for f in dataclasses.fields(bench(name).options)}
    assert all(is_development(s) for s in USED_IN_DEVELOPMENT)
    for key in ("seed", "test_seed"):
        if key in fields:
            assert fields[key].default >= FIRST_HELD_OUT, f"{name}.{key} defaults to a development seed"


def test_every_replayable_trial_kind_is_documented():
    """`jigless replay` re-runs these kinds (runs/replay.py:KINDS); each is named in the architecture page."""
    from pathlib import Path

    from jigless.runs.replay import KINDS

    doc = (Path(__file__).parents[1] / "docs" / "architecture.md").read_text()
    kinds = doc[doc.index("Trial kinds (`KINDS`)") :][:2000]
    assert [k for k in KINDS if f"`{k}`" not in kinds] == []
