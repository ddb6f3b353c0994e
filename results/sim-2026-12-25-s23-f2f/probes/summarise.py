"""Summarise probe_f2f_states.py logs: python summarise.py LOG..."""
import json, sys, numpy as np
for f in sys.argv[1:]:
    rows = [json.loads(l) for l in open(f) if l.startswith("{")]
    nof = sum(1 for l in open(f) if "no f2f" in l)
    ok = [r for r in rows if r["ok"]]
    w = [r["worst_cm"] for r in ok]
    print(f.split("/")[-1], "f2f proposed", len(rows), "no f2f", nof, "planned", len(ok), "worst med %.1f" % np.median(w) if w else "",
          "within 6cm", sum(x <= 6 for x in w), "within 8", sum(x <= 8 for x in w), "zmax med %.3f" % np.median([r["zmax"] for r in ok]) if ok else "",
          "cov med %.2f" % np.median([r["cov"] for r in ok]) if ok else "")
    for r in rows: print("   ", r["state"][:28], r["ok"], r["cand"], r["worst"], r["worst_cm"], r["zmax"], r["cov"])
