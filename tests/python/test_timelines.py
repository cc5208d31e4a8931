"""The fault cases' timelines (safety_cases.timeline): drawn from a case's per-cycle truth and verdict, with
the fault's window, the detection and the stop's onset at the cycles where they happened."""
import numpy as np
from PIL import Image

from dualarm_vdc.suites import safety_cases as SC
from dualarm_vdc.verify import truth


def series(n=1000, stop_at=530):
    c = np.arange(n)
    t = c * 1e-3
    status = np.where(c >= stop_at, -30, 0).astype(np.int32)
    flags = np.where(c >= stop_at, truth.FLAG_CONTROLLED_STOP, 0).astype(np.int32)
    f_int = np.zeros((n, 2, 3))
    f_int[:, 0, 0] = 25.0 + np.where(c >= 500, 3.0, 0.0)
    return {"cycle": c, "t": t, "f_int": f_int, "f_int_d": np.full((n, 2, 3), 25.0),
            "obj_p": np.c_[np.full(n, 0.5), 1.0 + 1e-3 * np.sin(t), np.zeros(n)],
            "obj_speed": 1e-3 * np.abs(np.cos(t)),          # |d obj_p / dt| of the line above
            "f_contact": np.full(n, 10.0), "f_contact_d": np.full(n, 10.0), "status": status, "flags": flags}


def test_the_marks_are_where_the_case_happened(tmp_path):
    s = series()
    # the verdict, from the truth of every cycle, by the cases' own judge
    r = SC.judge("freeze", s, 500, {"statuses": [-30], "stop": "controlled"})
    assert r["detection_cycles"] == 30 and r["stop"] == "controlled"
    path = tmp_path / "timeline.png"
    marks = SC.timeline("freeze", s, 500, r, "freeze@500:200", path)
    assert marks.keys() == {"event_s", "event_end_s", "detected_s", "stop_s"}
    assert np.allclose([marks[k] for k in ("event_s", "event_end_s", "detected_s", "stop_s")],
                       [0.5, 0.7, 0.53, 0.53], rtol=0, atol=1e-12)
    img = Image.open(path)
    assert img.format == "PNG" and np.asarray(img.convert("L")).std() > 5


def test_a_limit_has_its_trip_and_no_window(tmp_path):
    s = series(stop_at=2000)                     # the trip at cycle 400, no stop within the run
    r = SC.judge("limit_q", s, 400, {"stop": "controlled"})
    r["detection_cycles"] = 0                    # a limit is its own detection, as run_case reports it
    assert r["stop"] == "none" and not r["pass"]
    marks = SC.timeline("limit_q", s, 400, r, None, tmp_path / "t.png")
    assert marks == {"event_s": 0.4, "event_end_s": None, "detected_s": 0.4, "stop_s": None}
