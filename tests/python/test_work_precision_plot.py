"""bench/work_precision_plot.py: the work-precision PNG from work_precision's
CSV rows, and exit 2 (with the file named) on input it cannot read."""
import os
import subprocess
import sys

SRC = os.environ.get("SLUNG_SOURCE_DIR", os.path.abspath(os.path.join(os.path.dirname(__file__), "..", "..")))
SCRIPT = os.path.join(SRC, "bench", "work_precision_plot.py")
PY = os.environ.get("SLUNG_PYTHON", sys.executable)

HEADER = ("t_end,stiffness,series,setting,evaluations,rejected,cpu_ms,position_error,worst_metric,"
          "worst_rel_error,meets\n")
ROWS = ["40,1,dopri5,1e-06,26339,553,18.2,9.8e-10,attitude_rms_uav2,0.00019,1\n",
        "40,1,dopri5,1e-05,20055,569,14.5,7.6e-09,chi_final_uav2,0.0042,0\n",
        "40,1,dopri5 rates x10,1e-06,21132,644,14.4,6e-09,attitude_rms_uav2,0.00031,1\n",
        "40,1,ark4,1e-06,20758,393,20.1,2.6e-10,attitude_rms_uav2,0,1\n"]  # 0: an exact match


def run(*args):
    return subprocess.run([PY, SCRIPT, *args], capture_output=True, text=True)


def test_writes_a_png_per_call(tmp_path):
    csv = tmp_path / "t40.csv"
    csv.write_text(HEADER + "".join(ROWS))
    out = tmp_path / "wp.png"
    r = run(str(out), str(csv), str(csv))
    assert r.returncode == 0, r.stderr
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    from PIL import Image
    with Image.open(out) as im:  # a panel a row, 7 in wide: printed at a paper's width, fonts >= 8 pt
        assert im.size[0] / im.info["dpi"][0] <= 7.0 + 1e-3 and im.size[1] / im.info["dpi"][1] <= 9.0 + 1e-3


def test_bad_input_exits_2_naming_the_file(tmp_path):
    missing = tmp_path / "none.csv"
    r = run(str(tmp_path / "wp.png"), str(missing))
    assert r.returncode == 2 and str(missing) in r.stderr
    wrong = tmp_path / "wrong.csv"
    wrong.write_text("a,b\n1,2\n")
    r = run(str(tmp_path / "wp.png"), str(wrong))
    assert r.returncode == 2 and str(wrong) in r.stderr and "work_precision" in r.stderr
    assert not (tmp_path / "wp.png").exists()
