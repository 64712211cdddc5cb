"""The Lees-Edwards box study of docs/records/paper/fig11_rate10_study.json
("c160_le_box_N4"). Usage: ``python le_box.py "LE 12x12"`` in a folder holding
one ``vrheo run`` folder per file (``run_<file stem>``); prints each case
against the named reference: the mean of its seeds, the error the larger of
sqrt(sum e_i^2)/n and the seeds' standard error."""
import json, math, sys, os
from pathlib import Path
K=("eta_s","eta_bonded","N1","chain_theta_deg","chain_R2")
d=json.load(open(Path(__file__).resolve().parent.parent / 'fig11_rate10_study.json'))['c160_6h_cell_N4']
def mean(rows):
    out={}
    for k in K:
        v=[r[k][0] for r in rows]; e=[r[k][1] for r in rows]
        m=sum(v)/len(v); se=math.sqrt(sum(x*x for x in e))/len(e)
        sc=(sum((x-m)**2 for x in v)/(len(v)-1))**0.5/len(v)**0.5 if len(v)>1 else 0
        out[k]=(m,max(se,sc))
    return out
def runs(pat):
    rows=[]
    for s in (1,2,3):
        f=f'run_{pat}_s{s}/results.json'
        if not os.path.exists(f): continue
        r=json.load(open(f))['results']
        rows.append({k:(r[k]['value'],r[k]['error']) for k in K} | {"kT": (r['kT']['value'], r['kT']['error'])} if 'kT' in r else {k:(r[k]['value'],r[k]['error']) for k in K})
    return rows
cases={"LE 4x4":d['le'],"LE 8x8":runs('le8_n4_c160'),"LE 12x12":runs('le12_n4_c160'),"BC com":d['bc_com'],"BC com margin h":runs('bc_n4_c160_margin')}
ref=mean(cases[sys.argv[1] if len(sys.argv)>1 else "LE 8x8"])
out={}
for name,rows in cases.items():
    if not rows: continue
    m=mean(rows); out[name]={"n":len(rows),"mean":m,"kT":[r.get("kT",(None,))[0] if isinstance(r,dict) else None for r in rows]}
    cells=[f"{k} {m[k][0]:.4g}+-{m[k][1]:.2g} ({100*(m[k][0]/ref[k][0]-1):+.1f}%, z {(m[k][0]-ref[k][0])/math.hypot(m[k][1],ref[k][1]):+.1f})" for k in K]
    print(f"{name} (n={len(rows)}): "+"; ".join(cells))
json.dump(out, open('summary.json','w'), indent=1)
