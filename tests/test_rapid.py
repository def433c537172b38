"""RAPID: realistic snippets, the quaternion order, round trips, and malformed text."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from kinverify.errors import InvalidInputError, RapidSyntaxError
from kinverify.metrology.rapid import (
    parse_rapid,
    tooldata_declaration,
    wobjdata_declaration,
)
from kinverify.rotations import rapid_quaternion_from_rotation, rotation_from_rapid_quaternion

MODULE = """%%%
  VERSION:1
  LANGUAGE:ENGLISH
%%%
MODULE Measure
  ! taught with the pointer on the deboning device; "!" inside a string stays: "a!b"
  CONST robtarget p10:=[[600.5,-12.25e1,400],[0.707107,0,0.707107,0],[0,0,0,0],
                        [9E+09,9E+09,9E+09,9E+09,9E+09,9E+09]];
  LOCAL PERS robtarget p20 := [ [ 601, 2,
       399.75 ], [1, 0, 0, 0],  ! orientation on its own line
       [0,-1,0,1], [9E9,9E+09,9E+09,9E+09,9E+09,9E+09] ];
  TASK VAR robtarget pTmp;
  const robtarget arr{2}:=[[[1,2,3],[1,0,0,0],[0,0,0,0],[9E9,9E9,9E9,9E9,9E9,9E9]],
                           [[4,5,6.5E-1],[1,0,0,0],[0,0,0,0],[9E9,9E9,9E9,9E9,9E9,9E9]]];
  PERS wobjdata wobjDev:=[FALSE,TRUE,"",[[1000,200,300],[0.9238795,0,0,0.3826834]],
                          [[0,0,0],[1,0,0,0]]];
  PERS tooldata tPointer:=[TRUE,[[0.5,-1,215.25],[1,0,0,0]],[0.8,[0,0,100],[1,0,0,0],0,0,0]];
  PROC main()
    MoveL p10, v100, fine, tPointer\\WObj:=wobjDev;
    MoveJ p20, v500\\V:=1000, z10\\Z:=5, tool0;
  ENDPROC
ENDMODULE
"""


def test_realistic_module():
    m = parse_rapid(MODULE, "Measure.mod")
    names = [r.name for r in m.robtargets]
    assert names == ["p10", "p20", "arr{1}", "arr{2}"]
    p10, p20 = m.robtargets[:2]
    assert p10.trans.tolist() == [600.5, -122.5, 400.0] and p10.storage == "CONST"
    assert (p10.tool, p10.wobj) == ("tPointer", "wobjDev")
    assert (p20.tool, p20.wobj) == ("tool0", None) and p20.storage == "PERS"
    assert p20.trans.tolist() == [601.0, 2.0, 399.75] and p20.robconf.tolist() == [0, -1, 0, 1]
    assert p10.extax.tolist() == [9e9] * 6
    assert m.robtargets[3].trans.tolist() == [4.0, 5.0, 0.65]
    assert np.linalg.norm(p10.rot) == pytest.approx(1.0, abs=1e-15)  # normalized on reading
    assert p10.line == 7 and p20.line == 9
    assert m.uninitialized == (("robtarget", "pTmp", 12),)
    w = m.wobjs[0]
    assert w.uframe_trans.tolist() == [1000, 200, 300] and w.ufprog and not w.robhold
    t = m.tools[0]
    assert t.tframe_trans.tolist() == [0.5, -1.0, 215.25] and t.mass == 0.8


def test_quaternion_order_is_scalar_first():
    # a 90 deg turn about z: RAPID [cos45, 0, 0, sin45]; scipy scalar-last [0, 0, sin45, cos45]
    q = [np.sqrt(0.5), 0.0, 0.0, np.sqrt(0.5)]
    r = rotation_from_rapid_quaternion(q)
    assert r.apply([1.0, 0.0, 0.0]) == pytest.approx([0.0, 1.0, 0.0], abs=1e-15)
    assert r.as_quat() == pytest.approx([0, 0, np.sqrt(0.5), np.sqrt(0.5)])
    # read as scalar-last, the same numbers would be a 90 deg turn about x instead
    wrong = Rotation.from_quat(q)
    assert wrong.as_rotvec() == pytest.approx([np.pi / 2, 0.0, 0.0])
    assert rapid_quaternion_from_rotation(Rotation.from_euler("z", 90, degrees=True)) == \
        pytest.approx(q, abs=1e-15)
    # q and -q are one rotation; the RAPID form keeps q1 >= 0
    assert rapid_quaternion_from_rotation(Rotation.from_quat([0, 0, -0.6, -0.8]))[0] > 0
    with pytest.raises(InvalidInputError, match=r"quaternion norm 2\.000000 is not 1"):
        rotation_from_rapid_quaternion([2, 0, 0, 0])


def test_wobj_object2world_composes_uframe_and_oframe():
    text = ('PERS wobjdata w:=[FALSE,TRUE,"",[[10,0,0],[0.7071068,0,0,0.7071068]],'
            '[[1,0,0],[1,0,0,0]]];')
    w = parse_rapid(text).wobjs[0]
    # oframe origin (1, 0, 0) in the user frame, which is turned 90 deg about z at (10, 0, 0)
    assert w.object2world()[:3, 3] == pytest.approx([10, 1, 0], abs=1e-6)


def test_round_trip_of_exported_declarations():
    rng = np.random.default_rng(4)
    for _ in range(20):
        tcp = rng.uniform(-300, 300, 3)
        origin = rng.uniform(-2000, 2000, 3)
        q = rapid_quaternion_from_rotation(Rotation.random(random_state=rng))
        text = (tooldata_declaration("tX", tcp, q, mass=1.25, cog=[0, 0, 50]) + "\n"
                + wobjdata_declaration("wX", origin, q))
        m = parse_rapid(text)
        assert m.tools[0].tframe_trans == pytest.approx(tcp, abs=5e-7)
        assert m.tools[0].tframe_rot == pytest.approx(q, abs=1e-9)
        assert m.tools[0].mass == 1.25 and m.tools[0].cog.tolist() == [0, 0, 50]
        assert m.wobjs[0].uframe_trans == pytest.approx(origin, abs=5e-7)
        assert m.wobjs[0].uframe_rot == pytest.approx(q, abs=1e-9)
    with pytest.raises(InvalidInputError, match="not a RAPID identifier"):
        tooldata_declaration("1tool", [0, 0, 0])


@pytest.mark.parametrize(("text", "line", "expected"), [
    ("CONST robtarget p:=[[1,2],[1,0,0,0],[0,0,0,0],[9E9,9E9,9E9,9E9,9E9,9E9]];", 1,
     "robtarget p: expected position [x, y, z] as [3 numbers], got 2 item(s)"),
    ("\n\nCONST robtarget p:=[[1,2,3],[1,0,0,0],[0,0,0,0],[9E9,9E9,9E9,9E9,9E9]];", 3,
     "extax [eax_a, ..., eax_f] as [6 numbers]"),
    ("CONST robtarget p:=[[1,2,x],[1,0,0,0],[0,0,0,0],[9E9,9E9,9E9,9E9,9E9,9E9]];", 1,
     "expected a number, found 'x]"),
    ("\nPERS wobjdata w:=[FALSE,TRUE,\"\",[[0,0,0],[2,0,0,0]],[[0,0,0],[1,0,0,0]]];", 2,
     "uframe orientation as a unit quaternion (norm 2.000000)"),
    ("CONST robtarget p:=[[1,2,3],[1,0,0,0],[0,0,0,0],[9E9,9E9,9E9,9E9,9E9,9E9]", 1,
     "is the ';' missing?"),
    ("CONST robtarget p:=[[1,2,3] [1,0,0,0]];", 1, "expected ',' or ']'"),
    ("PERS tooldata t:=[TRUE,[[0,0,1],[1,0,0,0]]];", 1, "tooldata as [robhold, tframe, tload]"),
    ("CONST robtarget a{3}:=[[[1,2,3],[1,0,0,0],[0,0,0,0],[9E9,9E9,9E9,9E9,9E9,9E9]]];", 1,
     "an array of 3 values at dimension 1"),
])
def test_malformed_rapid_names_line_and_expectation(text, line, expected):
    with pytest.raises(RapidSyntaxError) as info:
        parse_rapid(text, "bad.mod")
    assert info.value.line == line and expected in str(info.value)
    assert str(info.value).startswith(f"bad.mod, line {line}: ")


RT = "[[{x},0,0],[1,0,0,0],[0,0,0,0],[9E9,9E9,9E9,9E9,9E9,9E9]]"


def test_arrays_of_robtargets_of_any_shape_are_read_not_dropped():
    grid = "[[" + RT.format(x=1) + "," + RT.format(x=2) + "],[" + RT.format(x=3) + "," \
        + RT.format(x=4) + "]]"
    m = parse_rapid(f"CONST robtarget grid{{2,2}}:={grid};\nVAR robtarget buf{{MAX_BUF}};\n"
                    f"PERS robtarget row{{N}}:=[{RT.format(x=7)},{RT.format(x=8)}];\n"
                    "PROC main()\n  MoveL grid{2,1}, v100, fine, tPen;\nENDPROC")
    names = {r.name: r for r in m.robtargets}
    assert list(names) == ["grid{1,1}", "grid{1,2}", "grid{2,1}", "grid{2,2}", "row{1}",
                           "row{2}"]
    assert names["grid{2,1}"].trans[0] == 3.0 and names["grid{2,1}"].tool == "tPen"
    assert names["row{2}"].trans[0] == 8.0
    assert m.uninitialized == (("robtarget", "buf{MAX_BUF}", 2),)   # listed, not dropped


@pytest.mark.parametrize(("instruction", "tool"), [
    ("MoveL \\Conc, p1, v100, fine, tPen;", "tPen"),
    ("MoveJ \\Conc, p1, v100, z10, tPen\\WObj:=wob;", "tPen"),
    ("MoveL p1, v100\\V:=1000, z10\\Z:=5, tPen;", "tPen"),
    ("MoveLDO p1, v100, fine, tPen, do1, 1;", "tPen"),
    ("MoveCDO p0, p1, v100, fine, tPen, do1, 1;", "tPen"),
    ("MoveLSync p1, v100, z10, tPen, \"proc\";", "tPen"),
    ("TriggL p1, v500, gunon, z50, tPen;", "tPen"),
    ("TriggL p1, v500, gunon \\T2:=gunoff, z50, tPen;", "tPen"),
    ("TriggC p0, p1, v500, gunon, z50, tPen;", "tPen"),
    ("SearchL \\Stop, di1, sp, p1, v100, tPen;", "tPen"),
    ("SearchC \\Stop, di1, sp, p0, p1, v100, tPen;", "tPen"),
])
def test_the_tool_of_every_moving_instruction_is_read(instruction, tool):
    m = parse_rapid(f"CONST robtarget p0:={RT.format(x=0)};\nCONST robtarget p1:="
                    f"{RT.format(x=1)};\nPROC main()\n  {instruction}\nENDPROC")
    assert m.robtarget("p1").tool == tool


def test_tcp_refuses_poses_taught_with_another_tool_behind_a_switch(tmp_path):
    from kinverify.errors import DatasetError
    from kinverify.metrology.inputs import read_poses

    mod = tmp_path / "poses.mod"
    mod.write_text("\n".join(f"CONST robtarget p{k}:={RT.format(x=k)};" for k in range(4))
                   + "\nPROC main()\n  MoveL \\Conc, p2, v100, fine, tPen;\nENDPROC\n")
    with pytest.raises(DatasetError, match="robtarget p2 is used with tool tPen, not tool0"):
        read_poses(mod)


def test_strings_may_hold_semicolons_and_numbers_must_be_finite():
    m = parse_rapid('PERS wobjdata w:=[FALSE,TRUE,"a;b!c",[[1,2,3],[1,0,0,0]],'
                    '[[0,0,0],[1,0,0,0]]];\n')
    assert m.wobjs[0].ufmec == "a;b!c"
    with pytest.raises(RapidSyntaxError, match="finite number"):
        parse_rapid("CONST robtarget p:=" + RT.format(x="1E999") + ";")
    with pytest.raises(RapidSyntaxError, match="at most 16 nested"):
        parse_rapid("CONST robtarget p:=" + "[" * 10_000 + "]" * 10_000 + ";")


def test_a_module_is_read_with_its_name_and_an_unclosed_one_refused():
    text = ("MODULE Cell1\n  CONST robtarget p1:=[[1,2,3],[1,0,0,0],[0,0,0,0],"
            "[9E9,9E9,9E9,9E9,9E9,9E9]];\nENDMODULE\n")
    assert parse_rapid(text).modules == ("Cell1",)
    with pytest.raises(RapidSyntaxError, match="MODULE line"):
        parse_rapid(text.replace("ENDMODULE\n", ""))
