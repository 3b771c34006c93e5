"""The HTML report: units as labelled (cm columns print centimetres), n/a for undefined values,
and ``report --results metrics.json`` (no size x yaw grid) works."""

import json
import re
from pathlib import Path

from bench.cli import main
from bench.reports.report import write_report


def _rows():
    base = {"status": "ok", "clip": "/data/c.bvh", "pair": "/p/office", "size": 0.0,
            "user_penetration_furniture_max_m": 0.0, "user_contact_recall": None}
    return [dict(base, cell_id=f"c{i}", method="tps", yaw_deg=y,
                 penetration_furniture_max_m=p, contact_recall=None)
            for i, (y, p) in enumerate([(0.0, 0.012), (30.0, 0.034)])]


def test_cm_columns_print_centimetres_and_undefined_reads_na(tmp_path: Path) -> None:
    html = write_report(_rows(), tmp_path / "r").read_text()
    head = html.split("Per method: median / max over the ok cells</h2>")[1].split("</table>")[0]
    assert "furniture penetration max (cm)" in head
    cells = re.findall(r"<td[^>]*>([^<]*)</td>", head)
    assert "3.4 / 3.4" in cells  # (upper) median / max of 0.012, 0.034 m, in cm
    assert "n/a / n/a" in cells  # recall undefined in every cell
    assert ">nan<" not in html


def test_report_of_a_metrics_json(tmp_path: Path, capsys) -> None:
    m = tmp_path / "metrics.json"
    m.write_text(json.dumps({"method": "tps", "clip": "c", "pair": "office", "frames": 10,
                             "avatar": {"penetration_furniture_max_m": 0.02,
                                        "contact_recall": None},
                             "user": {"penetration_furniture_max_m": 0.0}}))
    assert main(["report", "--results", str(m), "--out", str(tmp_path / "rep")]) == 0
    html = (tmp_path / "rep" / "index.html").read_text()
    assert "tps" in html and "2 / 2" in html  # 0.02 m in the cm column
