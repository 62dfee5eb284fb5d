import re,sys,glob,statistics as st
# Tabulates the runs of spin-abba.sh: per stage the median over runs of p50 and p99, per phase
# the mean over runs of the cycle mean and p50, ovh % and set-up %, block (us0) against spin (us200).
from collections import defaultdict
D=sys.argv[1]
stage=defaultdict(lambda: defaultdict(list)); phase=defaultdict(lambda: defaultdict(list))
for f in sorted(glob.glob(D+'/run*-us*.txt')):
    us=re.search(r'-us(\d+)\.txt',f).group(1)
    lines=open(f).read().splitlines()
    for l in lines:
        m=re.match(r'^(simulator|predictor|solver)\s+(.+?)\s+([\d.]+)\s+([\d.]+)\s+([\d.]+)\s+([\d.]+)\s+([\d.]+)\s+(\d+)$',l)
        if m:
            stage[(m.group(1),m.group(2))][us].append((float(m.group(3)),float(m.group(5))))
        m=re.match(r'^(\d)\s+(\S+)\s+(\d+)\s+(\d+)\s+(\d+)\s+(\d+)\s+(\d+)\s+(\d+)\s+(\d+)\s+([\d.]+)\s+(\d+)\s+(\d+)\s+([\d.]+)\s+([\d.]+)\s+([\d.]+)\s+([\d.]+)\s+([\d.]+)\s+([\d.]+)\s+([\d.]+)\s+([\d.]+)\s+(\S+)\s+([\d.]+)\s+([\d.]+)$',l)
        if m:
            g=m.groups()
            phase[g[1]][us].append(dict(cycmean=float(g[16]),cycp50=float(g[17]),ovh=float(g[21]),setup=float(g[22]),msmean=float(g[12])))
def med(x): return st.median(x) if x else float('nan')
print("stage: median over runs of p50 / p99 (us), block vs spin200")
for k,v in stage.items():
    a=v.get('0',[]);b=v.get('200',[])
    print(f"{k[0]:9} {k[1]:34} p50 {med([x[0] for x in a]):8.1f} {med([x[0] for x in b]):8.1f}   p99 {med([x[1] for x in a]):8.1f} {med([x[1] for x in b]):8.1f}  n={len(a)},{len(b)}")
print("phase: mean over runs: cyc mean ms, cyc p50 ms, ovh %, set-up %  (block | spin200), ratio of cyc mean")
for p,v in phase.items():
    a=v.get('0',[]);b=v.get('200',[])
    f=lambda L,k: st.mean([x[k] for x in L]) if L else float('nan')
    print(f"{p[:30]:30} {f(a,'cycmean'):6.2f} {f(a,'cycp50'):6.2f} {f(a,'ovh'):5.2f} {f(a,'setup'):5.2f} | {f(b,'cycmean'):6.2f} {f(b,'cycp50'):6.2f} {f(b,'ovh'):5.2f} {f(b,'setup'):5.2f}  ratio {f(b,'cycmean')/f(a,'cycmean'):.3f} p50 {f(b,'cycp50')/f(a,'cycp50'):.3f}")
