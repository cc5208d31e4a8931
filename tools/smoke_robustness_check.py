#!/usr/bin/env python3
"""make smoke's check of a short `make robustness`: every case passed (the fault cases, the safety
safety cases with their fields, the A/B store's kill test), and the soak ran on both
transports and has a verdict, and each safety case drew its timeline (printed; over 3 s it depends on the machine's timing)."""
import json
import pathlib
import sys

r = json.load(open(sys.argv[1]))
bad = [f"{tr} {c}" for tr, cases in r["faults"].items() for c, v in cases.items() if not v["pass"]]
bad += [n for n in ("random_faults", "sigkill", "scenario_fuzz", "fuzz", "persistence") if not r[n]["pass"]]
need = {"name", "pass", "detected", "detection_cycles", "stop", "object_held"}
for n, v in r["safety_cases"].items():
    if not need <= set(v):
        bad.append(f"safety case {n}: missing {sorted(need - set(v))}")
    elif not v["pass"]:
        bad.append(f"safety case {n}")
for n in ("bias", "drift", "freeze", "spike", "restart_persisted", "limit_q", "limit_qd", "limit_f_int",
          "limit_f_contact"):
    if n not in r["safety_cases"]:
        bad.append(f"safety case {n}: not run")
# every case run by safety_cases.run_case draws its timeline beside its log
out = pathlib.Path(sys.argv[1]).parent
for n in r["safety_cases"]:
    if n != "restart_persisted" and not (out / f"safety-{n}" / "timeline.png").is_file():
        bad.append(f"safety case {n}: no timeline.png")
if r["persistence"]["kills"] < 1 or r["persistence"]["corrupt_loads"] != 0:
    bad.append("persistence")
for tr in ("lcm", "can"):
    s = r["soak"][tr]
    if "fails" not in s or not s.get("cycles"):
        bad.append(f"soak {tr}: no verdict")
    else:
        print(f"soak {tr}: {'pass' if s['pass'] else 'fail: ' + '; '.join(s['fails'])} ({s['cycles']} cycles)")
if bad:
    print("robustness cases failing:", ", ".join(bad))
    sys.exit(1)
