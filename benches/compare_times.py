"""Median solve times of two builds' `examples/benchmark -- 30 SEED` runs.

Usage: python3 benches/compare_times.py COSTED SEED OLD1 NEW1 [OLD2 NEW2 ...]

COSTED is an `examples/costed` table (it names the costed random problems
of SEED); each OLD/NEW pair is the benchmark's output at the two builds,
run interleaved. Prints, per pair, the costed problems' median time (ratio
of the medians and median of the per-problem ratios), their iterations,
and the cost-free ones' median times, over the problems both solved.
"""
import sys
import statistics as st

names=set()
seed=sys.argv[2]
for l in open(sys.argv[1]):
    if l.startswith('| seed'+seed+'/'):
        names.add(l.split('|')[1].split('[')[0].strip().split('/')[1])
def parse(f):
    d={}; off=0
    for l in open(f):
        if l.startswith('| scenario'):
            off = 1 if 'checker' in l else 0
        if l.startswith('| random_'):
            c=[x.strip() for x in l.split('|')]
            d[c[1]]=(c[3]=='true', int(c[4+off]), float(c[5+off]), float(c[6+off]))
    return d
files=sys.argv[3:]
runs=[parse(f) for f in files]
for i in range(0,len(runs),2):
    o,n=runs[i],runs[i+1]
    both=[k for k in o if k in n and o[k][0] and n[k][0]]
    cost=[k for k in both if k in names]; free=[k for k in both if k not in names]
    mo=st.median(o[k][2] for k in cost); mn=st.median(n[k][2] for k in cost)
    sp=st.median(o[k][2]/n[k][2] for k in cost)
    fo=st.median(o[k][2] for k in free); fn=st.median(n[k][2] for k in free)
    fsp=st.median(o[k][2]/n[k][2] for k in free)
    it=(sum(o[k][1] for k in cost), sum(n[k][1] for k in cost))
    print(f"{files[i]} vs {files[i+1]}: costed {len(cost)} median {mo:.3f} -> {mn:.3f} s ({mo/mn:.2f}x; per-problem median {sp:.2f}x), iterations {it[0]} -> {it[1]}; cost-free {len(free)} median {fo:.3f} -> {fn:.3f} s (per-problem {fsp:.2f}x)")
