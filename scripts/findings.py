"""The README's "What it finds" figures: the budget of every shipped scene, as JSON.

Run from the repository root: ``python scripts/findings.py 64 16`` writes ``findings_64_16.json``;
``python scripts/findings_table.py findings_64_16.json`` prints the README's table.
"""
import glob, json, os, sys, time
import phongvsphys
phongvsphys.set_variant()
size, spp = int(sys.argv[1]), int(sys.argv[2])
out = {}
for path in sorted(glob.glob('scenes/*.xml')):
    name = os.path.basename(path)[:-4]
    t = time.time()
    try:
        r = phongvsphys.budget(path, size=size, spp=spp, shapley_spp=min(spp, 16), albedo_samples=1024)
    except Exception as e:
        out[name] = {"error": str(e)}; continue
    d = r.as_dict()
    found = []
    for c in d["chain"]:
        m = (c.get("matched") or {}).get("ciede2000") or {}
        found.append({"step": c["step"], "raw": [c["estimate"], c["low"], c["high"]], "resolved": c["resolved"],
                      "perceptible": c["perceptible"], "matched": [m.get("value"), m.get("low"), m.get("high")],
                      "matched_rp": [m.get("resolved"), m.get("perceptible")]})
    sh = d["shapley_detail"]["matched"]
    out[name] = {"seconds": time.time() - t, "validation": d["validation"]["passed"],
                 "tests": {k: (v["p_value"], v["detectable"], v["tested"]) for k, v in d["validation"]["tests"].items()},
                 "total": [d["total"]["estimate"], d["total"]["low"], d["total"]["high"]],
                 "total_matched": [d["total"]["matched_verdict"][k] for k in ("estimate", "low", "high")],
                 "chain": found, "shapley_matched": {k: [sh["shares"][k], sh["low"][k], sh["high"][k]] for k in sh["shares"]},
                 "sentence": d["sentence"], "notes": d["notes"]}
    json.dump(out, open(f'findings_{size}_{spp}.json', 'w'), indent=1)
    print(name, round(time.time() - t, 1), d["validation"]["passed"], flush=True)
