#!/usr/bin/env python3
"""Fits the Chebyshev expansions behind the Rust GELU
(crates/mapper/src/ops/activation.rs) against CPython's math.erf/erfc:
  A: erf(z)/z in s = z^2/2 - 1 on |z| < 2,
  B: erfc(t)*exp(t^2) in s = (t - 4)/2 on 2 <= t < 6.
Prints the maximum error per degree, then the coefficients in use."""
import math, numpy as np
from numpy.polynomial import chebyshev as C
# Region A: erf(z)/z as a function of s = z^2/2 - 1, z in [0, 2]
def fitA(deg):
    s = np.cos(np.pi*(np.arange(4000)+0.5)/4000)
    u = (s+1)*2; z = np.sqrt(u)
    f = np.array([math.erf(zz)/zz if zz>0 else 2/math.sqrt(math.pi) for zz in z])
    c = C.chebfit(s, f, deg)
    zt = np.linspace(1e-6, 2, 200001); st = zt**2/2-1
    err = np.max(np.abs(C.chebval(st, c)*zt - np.array([math.erf(v) for v in zt])))
    return c, err
# Region B: erfcx(t) = erfc(t) exp(t^2), t in [2, 6], s = (t-4)/2
def erfcx(t): return math.erfc(t)*math.exp(t*t)
def fitB(deg):
    s = np.cos(np.pi*(np.arange(4000)+0.5)/4000); t = 2*s+4
    f = np.array([erfcx(v) for v in t])
    c = C.chebfit(s, f, deg)
    tt = np.linspace(2, 6, 200001)
    ref = np.array([erfcx(v) for v in tt])
    err = np.max(np.abs(C.chebval((tt-4)/2, c)/ref - 1))
    return c, err
for d in (12,14,16,18,20): print('A', d, fitA(d)[1])
for d in (14,18,22,26): print('B', d, fitB(d)[1])
cA,_ = fitA(14); cB,_ = fitB(18)
fmt = lambda c: ",\n    ".join(repr(float(v)) for v in c)
print("A=[\n    " + fmt(cA) + ",\n]")
print("B=[\n    " + fmt(cB) + ",\n]")
