#!/usr/bin/env python3
"""Module cycles of the `cdsim` library, from cargo-modules' item graph.

    cargo install cargo-modules --version 0.27.0 --locked   # rustc 1.95; ~10 min on 2 cores
    cargo modules dependencies --lib -p cdsim --no-externs --no-sysroot > /tmp/cdsim.dot
    python3 .ci/module_cycles.py /tmp/cdsim.dot

cargo-modules' own `--acyclic` checks the item graph, where every type and its methods form a
circle (`Summary` -> `Summary::write`); this script collapses each item onto the module that owns
it and looks for a circle of "uses" edges between modules. Exit 1 and the circle if there is one.
(Not run by .ci/run: installing cargo-modules alone takes longer than the rest of CI.
sim/tests/architecture.rs checks the same from the source text on every run.)
"""
import re,sys
dot=open(sys.argv[1]).read()
nodes={}
for m in re.finditer(r'^\s*"([^"]+)" \[label="([a-z ]+)\|',dot,re.M):
    nodes[m.group(1)]=m.group(2).strip()
mods={n for n,k in nodes.items() if k.split()[-1] in('mod','crate')}
def mod_of(n):
    parts=n.split('::')
    while parts and '::'.join(parts) not in mods: parts.pop()
    return '::'.join(parts)
edges={}
kinds={}
for m in re.finditer(r'"([^"]+)" -> "([^"]+)" \[label="(\w+)"',dot):
    a,b,k=m.groups(); kinds[k]=kinds.get(k,0)+1
    if k!='uses': continue
    ma,mb=mod_of(a),mod_of(b)
    if ma!=mb and ma and mb: edges.setdefault(ma,set()).add(mb)
print('nodes',len(nodes),'modules',len(mods),'edge kinds',kinds,'module edges',sum(len(v) for v in edges.values()))
state={};stack=[]
def visit(n):
    state[n]=1;stack.append(n)
    for x in sorted(edges.get(n,())):
        if state.get(x)==1: return stack[stack.index(x):]+[x]
        if x not in state:
            c=visit(x)
            if c: return c
    stack.pop();state[n]=2
for n in sorted(mods):
    if n not in state:
        c=visit(n)
        if c: print('CYCLE:',' -> '.join(c)); sys.exit(1)
print('acyclic: no module uses one that uses it back')
