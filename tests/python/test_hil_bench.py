"""make hil-bench's goals and its results document: each goal's bound from the run's own floor, and every
figure of the document taken from bench.json."""
from dualarm_vdc.perf import hil_bench as H


def bench(misses100k, floor100k, p999, floor_p999, lockstep, pingpong):
    rt = {"cycles": 60000, "deadline_misses": int(misses100k * 0.6), "misses_per_100k": misses100k,
          "floor_deadline_misses": 3, "floor_cycles": 30000, "floor_misses_per_100k": floor100k,
          "latency_us_p50": 40.0, "latency_us_p99": 300.0, "latency_us_p999": p999, "latency_us_max": 5000.0,
          "floor_latency_us_p999": floor_p999, "sched_fifo": True, "mlockall": True,
          "hypervisor_steal": {"steal_ms": 12.5, "steal_ms_per_s": 0.2, "steal_share": 0.001}}
    side = {"lockstep_cycles_per_s": lockstep, "realtime": rt}
    return {"lcm": dict(side, transport_floor={"round_trips_per_s": pingpong, "message_bytes": 300}),
            "can": dict(side), "seconds": 250.0, "machine": {"uname": "Linux", "cpus": 2}}


def test_each_goal_is_met_at_its_bound_and_missed_past_it():
    g = {x["goal"]: x for x in H.goals(bench(30.0, 10.0, 1500.0, 1000.0, 9000.0, 10000.0))}
    assert len(g) == 5
    assert g["lcm: real-time misses per 100k <= 2 x floor + 10"]["met"]          # 30 <= 2 * 10 + 10
    assert g["can: latency p99.9 [us] <= 1.5 x floor"]["met"]                     # 1500 <= 1.5 * 1000
    assert g["lcm: lockstep cycles/s >= 0.9 x liblcm ping-pong"]["met"]           # 9000 >= 0.9 * 10000
    g = {x["goal"]: x for x in H.goals(bench(30.1, 10.0, 1500.1, 1000.0, 8999.0, 10000.0))}
    assert not any(x["met"] for x in g.values())
    assert g["can: real-time misses per 100k <= 2 x floor + 10"]["bound"] == 30.0


def test_the_document_shows_the_runs_figures():
    res = bench(57.5, 12.25, 1234.0, 987.0, 4321.0, 7654.0)
    doc = H.results_doc(res, "runs/hil-bench/bench.json")
    for figure in ("4,321", "7,654", "1,234", "987", "57.5", "12.2", "12.5", "0.10 %"):
        assert figure in doc, figure
    assert doc.count("**no**") == 5 - sum(g["met"] for g in H.goals(res))


def test_the_latency_histogram_holds_every_cycle_of_the_trace(tmp_path):
    """latency_figure draws the cycle trace's latency and wake-up lateness (every cycle but the start) with
    the floor's percentiles beside them; no trace, no figure."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np
    from PIL import Image
    rng = np.random.default_rng(3)
    n = 2000
    lat = rng.gamma(4.0, 10.0, n)
    wake = rng.gamma(3.0, 8.0, n)
    rows = np.c_[np.arange(n), wake, lat * 0.4, lat, np.zeros(n), lat * 0.5, np.arange(n), np.zeros(n),
                 np.arange(n) * 10 ** 6, np.zeros(n)]
    trace = tmp_path / "cycles.txt"
    np.savetxt(trace, rows, fmt="%.1f")
    r = {"latency_us_p999": float(np.percentile(lat, 99.9)), "floor_cycles": 1000,
         "floor_lateness_us": {"n": 1000, "p50": 20.0, "p99": 50.0, "p999": 90.0, "max": 400.0}}
    real_close, kept = plt.close, []
    plt.close = lambda fig=None: kept.append(fig)
    try:
        path = H.latency_figure("lcm", trace, r, tmp_path / "latency.png")
    finally:
        plt.close = real_close
    assert Image.open(path).format == "PNG"
    ax_lat, ax_wake = kept[0].axes
    assert sum(p.get_height() for p in ax_lat.patches) == n - 1          # every cycle but the first
    assert sum(p.get_height() for p in ax_wake.patches) == n - 1
    floor_x = sorted(round(line.get_xdata()[0], 1) for line in ax_lat.lines)
    assert floor_x == [20.0, 50.0, 90.0, 400.0]
    real_close(kept[0])
    assert H.latency_figure("lcm", tmp_path / "none.txt", r, tmp_path / "x.png") is None
