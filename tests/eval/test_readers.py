from __future__ import annotations

from pathlib import Path

import pytest
from flowsentry_eval.datasets import read_caviar, read_ground_truth, read_mot

CAVIAR = """<?xml version="1.0"?>
<dataset name="t">
 <frame number="0"><objectlist>
  <object id="1"><orientation>0</orientation><box h="40" w="20" xc="50" yc="60"/>
   <hypothesislist><hypothesis evaluation="1.0" id="1" prev="1.0">
    <movement evaluation="1.0">walking</movement></hypothesis></hypothesislist></object>
  <object id="2"><box h="10" w="10" xc="5" yc="5"/>
   <hypothesislist><hypothesis><movement>inactive</movement></hypothesis></hypothesislist>
  </object>
 </objectlist>
 <grouplist><group id="0"><box h="99" w="99" xc="50" yc="50"/><members>1,2</members>
 </group></grouplist>
 </frame>
 <frame number="1"><objectlist/></frame>
</dataset>
"""


def test_mot_is_one_based_ltwh(tmp_path: Path) -> None:
    p = tmp_path / "gt.txt"
    p.write_text("1,9,499,158,31,75,1,-4.1,-7.3,0\n2,9,497,158,31,75,0,-4.1,-7.3,0\n")
    gt = read_mot(p)
    assert sorted(gt) == [0, 1]
    assert gt[0][0].box == (499.0, 158.0, 530.0, 233.0)
    assert gt[0][0].track_id == 9 and not gt[0][0].ignore
    assert gt[1][0].ignore


@pytest.mark.parametrize(
    ("line", "match"),
    [
        ("1,2,3", "at least 6"),
        ("1,2,a,4,5,6", "non-numeric"),
        ("0,2,3,4,5,6", "1-based"),
        ("1.5,2,3,4,5,6", "integer"),
        ("1,2,3,4,0,6", "width and height"),
        ("1,2,3,4,nan,6", "non-finite"),
    ],
)
def test_mot_rejects_malformed_lines_with_their_number(
    tmp_path: Path, line: str, match: str
) -> None:
    p = tmp_path / "gt.txt"
    p.write_text("1,1,1,1,5,5,1,0,0,0\n" + line + "\n")
    with pytest.raises(ValueError, match=match) as exc:
        read_mot(p)
    assert f"{p}:2:" in str(exc.value)


def test_caviar_centre_size_zero_based_groups_skipped(tmp_path: Path) -> None:
    p = tmp_path / "x.xml"
    p.write_text(CAVIAR)
    gt = read_caviar(p)
    assert sorted(gt) == [0, 1]
    assert [g.track_id for g in gt[0]] == [1, 2]  # the group box is not a target
    assert gt[0][0].box == (40.0, 40.0, 60.0, 80.0)
    assert [g.movement for g in gt[0]] == ["walking", "inactive"]
    assert gt[1] == []
    assert read_ground_truth(p) == gt  # .xml -> caviar


@pytest.mark.parametrize(
    ("xml", "match"),
    [
        ("<dataset><frame number='x'/></dataset>", "frame number"),
        (
            "<dataset><frame number='0'><objectlist><object id='1'/></objectlist></frame>"
            "</dataset>",
            "missing <box>",
        ),
        (
            "<dataset><frame number='0'><objectlist><object id='1'><box xc='1' yc='1' w='0' h='3'/>"
            "</object></objectlist></frame></dataset>",
            "w, h > 0",
        ),
        (
            "<dataset><frame number='0'><objectlist><object id='1'><box xc='a' yc='1' w='2' h='3'/>"
            "</object></objectlist></frame></dataset>",
            "must be numbers",
        ),
        ("<notdataset/>", "<dataset>"),
        ("<dataset><frame", "not well-formed"),
    ],
)
def test_caviar_rejects_malformed_elements(tmp_path: Path, xml: str, match: str) -> None:
    p = tmp_path / "x.xml"
    p.write_text(xml)
    with pytest.raises(ValueError, match=match):
        read_caviar(p)


def test_real_files_parse(data_root: Path) -> None:
    mot = read_mot(data_root / "PETS2009/S2L1_View001/gt.txt")
    assert sum(len(v) for v in mot.values()) == 4650
    assert min(mot) == 0 and max(mot) == 794
    bww = read_caviar(data_root / "CAVIAR/Browse_WhileWaiting1/bww1gt.xml")
    assert sum(len(v) for v in bww.values()) == 1306
    assert min(bww) == 0 and max(bww) == 790
    wk = read_caviar(data_root / "CAVIAR/Walk1/wk1gt.xml")
    assert sum(len(v) for v in wk.values()) == 1559  # 548 group boxes excluded
