"""The README's findings table from the JSON of ``scripts/findings.py``."""
import json, sys
data = json.load(open(sys.argv[1]))
UNITS = {"lambert_pi", "light_colour", "area_units", "inverse_square"}
rows = []
def fmt(v): return f"{v[0]:.1f} [{v[1]:.1f}, {v[2]:.1f}]"
for name, d in data.items():
    if "error" in d:
        rows.append(f"| `{name}` | error: {d['error'][:80]} | | | | |"); continue
    chain = {c["step"]: c for c in d["chain"]}
    # findings: resolved + perceptible after exposure matching, excluding the units and the validation
    found = [c for c in d["chain"] if c["step"] not in UNITS and c["step"] != "phong_direct"
             and c["matched_rp"][0] and c["matched_rp"][1]]
    found.sort(key=lambda c: -c["matched"][0])
    top = ", ".join(f"{c['step']} {fmt(c['matched'])}" for c in found[:3]) or "none"
    sh = d["shapley_matched"]
    f, s = max(sh.items(), key=lambda kv: kv[1][0])
    val = "passed" if d["validation"] else "**failed**"
    untested = [k for k, v in d["tests"].items() if not v[2]]
    det = [v[1] for k, v in d["tests"].items() if v[1] is not None and k.startswith("material:")]
    detail = f" (detects {100*max(det):.0f}% on its least sensitive material)" if det else ""
    rows.append(f"| `{name}` | {fmt(d['total'])} / {fmt(d['total_matched'])} | {top} | {f} {100*s[0]:.0f}% [{100*s[1]:.0f}, {100*s[2]:.0f}] | {val}{detail} |")
print("| scene | lecture to reference: raw / exposure-matched | resolved and perceptible after matching exposure (the three largest beyond the units) | largest exposure-matched Shapley share | validation |")
print("|---|---|---|---|---|")
print("\n".join(rows))
