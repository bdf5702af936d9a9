import math
import subprocess
import sys

import cadquery as cq
import numpy as np
import pytest

from jigless.cad import JointType, analyze, read_step
from jigless.errors import NoSolidsError, PlanError, StepReadError
from jigless.samples.stack4 import STACK4_METAL, STACK4_PLASTIC


@pytest.mark.parametrize("name,params", [("stack4-plastic", STACK4_PLASTIC), ("stack4-metal", STACK4_METAL)])
def test_samples_analyse_to_the_seed_plan(sample_dir, name, params):
    product = read_step(sample_dir / f"{name}.step")
    assert sorted(product.names) == ["bottom", "shaft", "spring", "top"]
    plan = analyze(product)
    assert [s.part for s in plan.steps] == ["bottom", "shaft", "spring", "top"]
    assert [s.joint.type for s in plan.steps] == [
        JointType.BASE,
        JointType.SNAP_FIT,
        JointType.PEG_IN_HOLE,
        JointType.SNAP_FIT,
    ]
    cl = [s.joint.clearance for s in plan.steps[1:]]
    assert cl[0] == pytest.approx(-params.interference * 1e-3, abs=1e-5)
    assert cl[1] == pytest.approx(params.clearance * 1e-3, abs=1e-5)
    assert cl[2] == pytest.approx(-params.interference * 1e-3, abs=1e-5)
    assert plan.steps[1].joint.receiving == "bottom" and plan.steps[3].joint.receiving == "shaft"
    assert all(s.joint.required_force > 0 for s in plan.steps if s.joint.type == JointType.SNAP_FIT)
    assert {p.material.name for p in product.parts} == {params.material}


def _export(assy: cq.Assembly, path, unit: str = "MM", schema: str = "AP214CD") -> None:
    from OCP.Interface import Interface_Static
    from OCP.STEPControl import STEPControl_Controller

    STEPControl_Controller.Init_s()  # registers the write.* parameters, else setting them is ignored
    assert Interface_Static.SetCVal_s("write.step.schema", schema)
    try:
        assy.export(str(path), exportType="STEP", unit=unit)  # model values are in `unit`, and so is the file
    finally:
        Interface_Static.SetCVal_s("write.step.schema", "AP214CD")


def test_mass_properties_match_closed_forms(tmp_path):
    r, h, ri = 10.0, 30.0, 4.0  # mm
    assy = cq.Assembly(name="solids")
    assy.add(
        cq.Workplane("XY").circle(r).extrude(h),
        name="cyl",
        material=cq.Material("steel", description="a", density=7.85, densityUnit="g/cm^3"),
    )
    assy.add(
        cq.Workplane("XY").circle(r).circle(ri).extrude(h),
        name="tube",
        loc=cq.Location((50, 0, 0)),
        material=cq.Material("steel", description="b", density=7.85, densityUnit="g/cm^3"),
    )
    _export(assy, tmp_path / "s.step")
    prod = read_step(tmp_path / "s.step")
    rm, hm, rim = r * 1e-3, h * 1e-3, ri * 1e-3
    cyl, tube = prod.part("cyl"), prod.part("tube")
    m = 7850 * math.pi * rm**2 * hm
    assert cyl.mass == pytest.approx(m, rel=1e-6)
    assert cyl.inertia[2, 2] == pytest.approx(0.5 * m * rm**2, rel=1e-6)
    assert cyl.inertia[0, 0] == pytest.approx(m * (3 * rm**2 + hm**2) / 12, rel=1e-6)
    mt = 7850 * math.pi * (rm**2 - rim**2) * hm
    assert tube.mass == pytest.approx(mt, rel=1e-6)
    assert tube.inertia[2, 2] == pytest.approx(0.5 * mt * (rm**2 + rim**2), rel=1e-6)
    assert tube.inertia[0, 0] == pytest.approx(mt * (3 * (rm**2 + rim**2) + hm**2) / 12, rel=1e-6)
    assert np.allclose(tube.center_of_mass, (0.05, 0, hm / 2), atol=1e-9)
    holes = [c for c in tube.cylinders if c.inward]
    assert len(holes) == 1 and holes[0].radius == pytest.approx(rim)


def test_inch_ap203_nested_assembly_with_fasteners(tmp_path):
    """A plate on a block held by two bolts entering from below, in a nested sub-assembly, in inches."""
    block = (
        cq.Workplane("XY")
        .box(4, 2, 1, centered=(True, True, False))
        .faces(">Z")
        .workplane()
        .pushPoints([(-1, 0), (1, 0)])
        .hole(0.26)
    )
    plate = (
        cq.Workplane("XY")
        .box(4, 2, 0.25, centered=(True, True, False))
        .faces(">Z")
        .workplane()
        .pushPoints([(-1, 0), (1, 0)])
        .hole(0.26)
    )
    bolt = cq.Workplane("XY").circle(0.2).extrude(0.2).faces(">Z").workplane().circle(0.125).extrude(1.4)
    path = tmp_path / "bracket.step"
    sub2 = cq.Assembly(name="fasteners")
    sub2.add(bolt, name="bolt_a", loc=cq.Location((-1, 0, -0.2)))
    sub2.add(bolt, name="bolt_b", loc=cq.Location((1, 0, -0.2)))
    assy = cq.Assembly(name="bracket")
    assy.add(block, name="block")
    assy.add(plate, name="plate", loc=cq.Location((0, 0, 1)))
    assy.add(sub2, name="fasteners")
    _export(assy, path, unit="INCH", schema="AP203")
    assert b"INCH" in path.read_bytes().upper()
    assert b"CONFIG_CONTROL_DESIGN" in path.read_bytes().upper()  # the AP203 schema
    prod = read_step(path)
    assert prod.file_units == "inch"
    assert sorted(prod.names) == ["block", "bolt_a", "bolt_b", "plate"]
    block_p = prod.part("block")
    # CadQuery works in file units here (inches); jigless reports metres
    assert block_p.size == pytest.approx([4 * 0.0254, 2 * 0.0254, 1 * 0.0254], rel=1e-6)
    assert prod.part("bolt_a").bbox_min[2] == pytest.approx(-0.2 * 0.0254, abs=1e-7)
    with pytest.raises(PlanError, match="bolt_b"):
        analyze(prod)


def _write(path, data: bytes):
    path.write_bytes(data)
    return path


def test_bad_inputs_raise_typed_errors(tmp_path, sample_dir):
    with pytest.raises(StepReadError, match="no such file"):
        read_step(tmp_path / "missing.step")
    with pytest.raises(StepReadError, match="directory"):
        read_step(tmp_path)
    with pytest.raises(StepReadError, match="empty"):
        read_step(_write(tmp_path / "e.step", b""))
    png = b"\x89PNG\r\n\x1a\n" + bytes(200)
    with pytest.raises(StepReadError, match="not a STEP"):
        read_step(_write(tmp_path / "img.step", png))
    whole = (sample_dir / "stack4-plastic.step").read_bytes()
    with pytest.raises(StepReadError, match="truncated"):
        read_step(_write(tmp_path / "t.step", whole[: len(whole) // 2]))
    wire = cq.Workplane("XY").circle(5).val()
    cq.exporters.export(cq.Workplane().add(wire), str(tmp_path / "wire.step"))
    with pytest.raises(NoSolidsError):
        read_step(tmp_path / "wire.step")


def test_cli_bad_input_is_one_line_and_nonzero(tmp_path):
    (tmp_path / "img.step").write_bytes(b"\x89PNG\r\n\x1a\n" + bytes(64))
    for arg in (str(tmp_path / "img.step"), str(tmp_path), str(tmp_path / "nope.step")):
        r = subprocess.run(
            [sys.executable, "-m", "jigless.cli", "analyze", arg], capture_output=True, text=True
        )
        assert r.returncode != 0
        assert "Traceback" not in r.stderr
        assert len(r.stderr.strip().splitlines()) == 1 and r.stderr.startswith("error:")


def test_cli_analyze_json(sample_dir):
    import json

    r = subprocess.run(
        [sys.executable, "-m", "jigless.cli", "analyze", str(sample_dir / "stack4-metal.step"), "--json"],
        capture_output=True,
        text=True,
        check=True,
    )
    obj = json.loads(r.stdout)
    assert obj["schema"] == 1 and obj["units"] == "m" and obj["plan_error"] is None
    assert [s["joint"] for s in obj["plan"]["steps"]] == ["base", "snap_fit", "peg_in_hole", "snap_fit"]
    assert {"name", "bbox_min", "bbox_max", "volume", "mass", "center_of_mass"} <= set(obj["parts"][0])


def test_ap242_in_mm_and_cli_lists_parts_without_a_plan(tmp_path):
    import json

    plate = cq.Workplane("XY").box(40, 40, 5, centered=(True, True, False))
    assy = cq.Assembly(name="two_plates")
    assy.add(plate, name="left")
    assy.add(plate, name="right", loc=cq.Location((50, 0, 0)))
    path = tmp_path / "plates.step"
    _export(assy, path, schema="AP242DIS")
    assert b"AP242" in path.read_bytes().upper()
    prod = read_step(path)
    assert sorted(prod.names) == ["left", "right"]
    assert prod.part("right").bbox_min[0] == pytest.approx(0.030, abs=1e-7)
    r = subprocess.run(
        [sys.executable, "-m", "jigless.cli", "analyze", str(path), "--json"], capture_output=True, text=True
    )
    assert r.returncode == 0
    obj = json.loads(r.stdout)
    assert obj["plan"] is None and "right" in obj["plan_error"] and len(obj["parts"]) == 2
