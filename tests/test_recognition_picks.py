"""Picks driven by CA-Recognition (seed 004 §5.2, §6.1): the recognised pose, not the truth, drives the
grasp."""

from __future__ import annotations

import dataclasses
import math

import pytest

from jigless.bench.recognition_picks import IN_HAND_YAW_TOL_DEG, recognition_picks
from jigless.samples.peg004 import SHAPES
from jigless.skills.recognition import Recognition, ShapeRecogniser

DEV_SEED = 7
"""A development seed (the picks' figures are reported on others)."""


def test_each_peg_is_lifted_centred_by_its_flats_from_its_recognised_pose():
    """One pick per shape: recognised, lifted 14 cm, its axis within 2 mm of the TCP, a prism held by two
    flats at the yaw the plan expected (the tool turned onto flats of the peg's true yaw)."""
    res = recognition_picks(len(SHAPES), DEV_SEED, shapes=SHAPES)
    assert [t["shape"] for t in res["trials"]] == list(SHAPES)
    for t in res["trials"]:
        assert t["recognised_right"] and t["attempted"] and t["claimed"], t
        assert t["lifted"] and t["rise_mm"] > 100.0, t
        assert t["offset_mm"] < 2.0, t
        if t["shape"] != "circle":
            assert t["yaw_error_deg"] < IN_HAND_YAW_TOL_DEG, t
            assert t["off_flats_deg"] < IN_HAND_YAW_TOL_DEG, t
            off_flats = (t["tool_yaw_deg"] - math.degrees(t["true_pose"][2])) % 90.0
            assert min(off_flats, 90.0 - off_flats) < 1.0, t
        assert t["success"] and t["reason"] == "", t
    assert res["success_rate"] == 1.0 and res["failures"] == []
    assert res["in_hand_offset_mm"]["max"] < 2.0


def test_a_blinded_camera_attempts_no_pick_and_the_trial_fails():
    res = recognition_picks(1, DEV_SEED, blind=True)
    (t,) = res["trials"]
    assert not t["attempted"] and not t["lifted"] and not t["success"]
    assert res["success_rate"] == 0.0
    reason = "not recognised: no whole object brighter than the table in view"
    assert res["failures"] == [{"trial": 0, "shape": t["shape"], "reason": reason}]


def test_the_grasp_goes_where_the_recognition_says(monkeypatch):
    """A recognition 3 mm off along the fingers (the circle is taken at tool yaw 0: fingers along world y)
    puts the peg 3 mm off-centre in the jaws: the pick follows the recognised pose, not the truth."""
    recognise = ShapeRecogniser.recognise

    def off_by_3_mm(self, image, camera):
        got = recognise(self, image, camera)
        return dataclasses.replace(got, y_m=got.y_m + 0.003) if isinstance(got, Recognition) else got

    monkeypatch.setattr(ShapeRecogniser, "recognise", off_by_3_mm)
    (t,) = recognition_picks(1, DEV_SEED, shapes=["circle"])["trials"]
    assert t["lifted"] and not t["success"], t
    assert t["position_error_mm"] == pytest.approx(3.0, abs=0.2)
    # (the peg also creeps along the pads while carried: 0.30 mm measured under the time-optimal profile)
    assert abs(t["offset_along_mm"]) == pytest.approx(3.0, abs=0.5), t
    assert t["reason"].startswith("off-centre in the jaws by"), t
