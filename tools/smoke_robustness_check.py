#!/usr/bin/env python3
"""make smoke's check of a short `make robustness`: every case passed, and the soak ran on both
transports and has a verdict (printed; over 3 s it depends on the machine's timing)."""
import json
import sys

r = json.load(open(sys.argv[1]))
bad = [f"{tr} {c}" for tr, cases in r["faults"].items() for c, v in cases.items() if not v["pass"]]
bad += [n for n in ("random_faults", "sigkill", "scenario_fuzz", "fuzz") if not r[n]["pass"]]
for tr in ("lcm", "can"):
    s = r["soak"][tr]
    if "fails" not in s or not s.get("cycles"):
        bad.append(f"soak {tr}: no verdict")
    else:
        print(f"soak {tr}: {'pass' if s['pass'] else 'fail: ' + '; '.join(s['fails'])} ({s['cycles']} cycles)")
if bad:
    print("robustness cases failing:", ", ".join(bad))
    sys.exit(1)
