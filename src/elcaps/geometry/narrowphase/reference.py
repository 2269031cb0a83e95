"""Exact references for testing the compiled kernels (pure Python, rational arithmetic).

Slow and independent of the kernels by construction: used by the tests and by
``benchmarks/paper_vs_exact.py`` to judge both elcaps and coal.
"""

from __future__ import annotations


def exact_segment_distance(p0, p1, q0, q1) -> float:
    """Distance between segments p0p1 and q0q1 in exact rational arithmetic (independent reference).

    Minimum of the convex quadratic |p0 + s d1 - q0 - t d2|² over [0, 1]²: the interior stationary
    point if inside, and the minima along the four edges.
    """
    from fractions import Fraction as Fr

    P0 = [Fr(float(x)) for x in p0]
    Q0 = [Fr(float(x)) for x in q0]
    D1 = [Fr(float(b)) - a for a, b in zip(P0, [Fr(float(x)) for x in p1], strict=True)]
    D2 = [Fr(float(b)) - a for a, b in zip(Q0, [Fr(float(x)) for x in q1], strict=True)]

    def dot(u, v):
        return sum(a * b for a, b in zip(u, v, strict=True))

    R = [a - b for a, b in zip(P0, Q0, strict=True)]
    a, b, c, e, f = dot(D1, D1), dot(D1, D2), dot(D1, R), dot(D2, D2), dot(D2, R)

    def d2(s, t):
        w = [r + s * x - t * y for r, x, y in zip(R, D1, D2, strict=True)]
        return dot(w, w)

    def clamp(x):
        return min(max(x, Fr(0)), Fr(1))

    cands = []
    den = a * e - b * b
    if den != 0:
        s = (b * f - c * e) / den
        t = (a * f - b * c) / den
        if 0 <= s <= 1 and 0 <= t <= 1:
            cands.append(d2(s, t))
    for s in (Fr(0), Fr(1)):
        t = clamp((b * s + f) / e) if e != 0 else Fr(0)
        cands.append(d2(s, t))
    for t in (Fr(0), Fr(1)):
        s = clamp((b * t - c) / a) if a != 0 else Fr(0)
        cands.append(d2(s, t))
    return float(min(cands)) ** 0.5
