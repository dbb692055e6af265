"""The two normative examples against the report's systems (tests/reference).

The reference README allows: renaming of generated names, order of the
equations, the sign of each equation, and tighter (still valid) ranges.
So the comparison is:

- Φ (the equations without multipliers): equal as expanded polynomials,
  constants substituted, as a multiset up to the sign of each equation;
- the multipliers: the matching of Φ rows (reference row k ↔ generated row
  π(k)) gives ξ_k ↔ ±ξ'_j, where ξ'_j is the generated multiplier of row
  π(k); the sign of each ξ_k is found from the rank equations (the report
  wrote some rows with the opposite sign from the one it differentiated);
- the rank equations and the normalization: after the renaming, equal as a
  multiset up to sign.

Both the IR (exact SymPy) and the printed .cuik text (read back by the
independent checker) are compared. The reference constants have 12 digits
(m1 := 1.70710678118), hence the tolerance.
"""

from __future__ import annotations

import math
import re

import numpy as np
import pytest
import sympy

from conftest import REFERENCE, compile_example
from cuik_checker import parse
from mbsl.targets import TARGETS, TargetOptions, prepare, render

TOL = 1e-9
CASES = {
    "three_r": ("seed_3R.cuik", False, 24, 25, 11),
    "planar_stewart": ("seed_planar_stewart.cuik", True, 16, 17, 7),
}
MULT = re.compile(r"xi_*\d+$")


# ----------------------------------------------------------- polynomials
# A polynomial: {monomial: float}, a monomial a sorted tuple of (name, power).

def clean(poly):
    """Float coefficients (the checker's are exact Fractions), tiny ones dropped."""
    return {m: float(c) for m, c in poly.items() if abs(c) > TOL}


def from_sympy(expr, values, names):
    gens = [sympy.Symbol(n) for n in names]
    poly = sympy.Poly(sympy.expand(expr.xreplace(values)), *gens)
    return clean({tuple(sorted((str(g), p) for g, p in zip(gens, m) if p)): float(c)
                  for m, c in poly.terms()})


def same_sign(a, b):
    """+1 if a == b, -1 if a == -b (within TOL), else 0."""
    a, b = clean(a), clean(b)
    if set(a) != set(b) or not a:
        return 0
    for s in (1, -1):
        if all(math.isclose(a[m], s * b[m], rel_tol=TOL, abs_tol=TOL) for m in a):
            return s
    return 0


def match_up_to_sign(ref, gen):
    """A bijection k -> (j, sign) with ref[k] == sign*gen[j], or None."""
    cands = [[(j, s) for j, g in enumerate(gen) for s in [same_sign(r, g)] if s]
             for r in ref]
    used, out = set(), [None] * len(ref)

    def go(k):
        if k == len(ref):
            return True
        for j, s in cands[k]:
            if j not in used:
                used.add(j)
                out[k] = (j, s)
                if go(k + 1):
                    return True
                used.discard(j)
        return False

    return out if len(ref) == len(gen) and go(0) else None


def split_multipliers(poly, is_mult):
    """A rank equation Σ ξ_k P_k -> {ξ_k: P_k}; None if it is not linear in the ξ."""
    out = {}
    for m, c in poly.items():
        mults = [(v, p) for v, p in m if is_mult(v)]
        if len(mults) != 1 or mults[0][1] != 1:
            return None
        rest = tuple((v, p) for v, p in m if not is_mult(v))
        out.setdefault(mults[0][0], {})[rest] = c
    return out


def rename(poly, mapping):
    """Substitute ξ_k -> sign*ξ'_j in poly (mapping: name -> (name, sign))."""
    out = {}
    for m, c in poly.items():
        sign = 1
        new = []
        for v, p in m:
            if v in mapping:
                v, s = mapping[v]
                sign *= s ** p
            new.append((v, p))
        key = tuple(sorted(new))
        out[key] = out.get(key, 0.0) + sign * c
    return clean(out)


# ------------------------------------------------------------ the systems
def reference(name):
    text = (REFERENCE / CASES[name][0]).read_text(encoding="utf-8")
    cuik, problems = parse(text)
    assert problems == []
    return cuik


def generated(name, source):
    """(equations as polys, kinds, variable names, multiplier of each Φ row, ranges)."""
    _, simplify, *_ = CASES[name]
    system = compile_example(name, simplify=simplify)
    names = list(system.variable_names())
    mult_of_row = {row: xi for xi, row in system.rank.multipliers}
    phi_rows = [i for i, e in enumerate(system.equations) if e.kind not in ("rank", "norm")]
    if source == "ir":
        polys = [from_sympy(e.expr, system.constant_values(), names) for e in system.equations]
        ranges = {v.name: (float(v.lo), float(v.hi)) for v in system.variables}
    else:
        final = prepare(system, TARGETS["cuik"])
        assert final is system  # no auxiliary products in these two
        cuik, problems = parse(render(system, "cuik", TargetOptions(source_name=name)))
        assert problems == []
        assert [v.name for v in cuik.variables] == names
        polys = [clean(e.poly) for e in cuik.equations]
        ranges = {v.name: (v.lo, v.hi) for v in cuik.variables}
    kinds = [e.kind for e in system.equations]
    return system, polys, kinds, [mult_of_row.get(i) for i in phi_rows], ranges


def classify_reference(cuik):
    phi, rank, norm = [], [], []
    for e in cuik.equations:
        vs = {v for m in e.poly for v, _ in m}
        if not any(MULT.match(v) for v in vs):
            phi.append(clean(e.poly))
        elif all(MULT.match(v) for v in vs) and all(p == 2 for m in e.poly for _, p in m):
            norm.append(clean(e.poly))
        else:
            rank.append(clean(e.poly))
    return phi, rank, norm


def multiplier_matching(ref_rank, gen_rank, row_map):
    """Find signs τ_k and the pairing of rank equations: J_ref[r][k] = ρ_r τ_k J_gen[g][π(k)].

    row_map: reference multiplier -> generated multiplier (from the Φ matching).
    Returns ({ref ξ: (gen ξ', τ)}, [g for each r]) or None.
    """
    is_ref = MULT.match
    jr = [split_multipliers(p, is_ref) for p in ref_rank]
    jg = [split_multipliers(p, is_ref) for p in gen_rank]
    assert None not in jr and None not in jg
    n = len(jr)
    pair_signs = {}
    for r in range(n):
        for g in range(len(jg)):
            if {row_map[k] for k in jr[r]} != set(jg[g]) or len(jr[r]) != len(jg[g]):
                continue
            signs = {k: same_sign(jr[r][k], jg[g][row_map[k]]) for k in jr[r]}
            if all(signs.values()):
                pair_signs[r, g] = signs
    tau: dict = {}
    pairing = [None] * n
    used: set = set()

    def go(done):
        if len(done) == n:
            return True
        # next: the equation with most multipliers already signed (keeps components connected)
        r = max((r for r in range(n) if r not in done),
                key=lambda r: (sum(k in tau for k in jr[r]), -r))
        for g in range(len(jg)):
            if g in used or (r, g) not in pair_signs:
                continue
            signs = pair_signs[r, g]
            known = [k for k in signs if k in tau]
            rho = signs[known[0]] * tau[known[0]] if known else 1
            if any(signs[k] * rho != tau[k] for k in known):
                continue
            new = [k for k in signs if k not in tau]
            for k in new:
                tau[k] = signs[k] * rho
            used.add(g)
            pairing[r] = g
            if go(done | {r}):
                return True
            used.discard(g)
            for k in new:
                del tau[k]
        return False

    if not go(frozenset()):
        return None
    return {k: (row_map[k], tau[k]) for k in tau}, pairing


# ------------------------------------------------------------------ tests
@pytest.mark.parametrize("source", ["ir", "cuik"])
@pytest.mark.parametrize("name", sorted(CASES))
def test_system_equals_reference(name, source):
    _, _, n_eq, n_var, n_phi = CASES[name]
    ref = reference(name)
    assert len(ref.equations) == n_eq and len(ref.variables) == n_var
    system, polys, kinds, phi_mults, _ = generated(name, source)
    assert system.n_equations == n_eq and system.n_variables == n_var
    assert len(polys) == n_eq

    ref_phi, ref_rank, ref_norm = classify_reference(ref)
    gen_phi = [p for p, k in zip(polys, kinds) if k not in ("rank", "norm")]
    gen_rank = [p for p, k in zip(polys, kinds) if k == "rank"]
    gen_norm = [p for p, k in zip(polys, kinds) if k == "norm"]
    assert len(ref_phi) == len(gen_phi) == n_phi
    assert len(ref_rank) == len(gen_rank) == n_eq - n_phi - 1
    assert len(ref_norm) == len(gen_norm) == 1

    # Φ: a bijection up to sign
    phi_match = match_up_to_sign(ref_phi, gen_phi)
    assert phi_match is not None, "the kinematic and limit equations differ from the reference"

    # the reference numbers its multipliers as its Φ rows: ξ_k belongs to row k
    ref_mults = sorted((v.name for v in ref.variables if MULT.match(v.name)),
                       key=lambda n: int(re.sub(r"\D", "", n)))
    assert len(ref_mults) == n_phi
    row_map = {ref_mults[k]: phi_mults[j] for k, (j, _) in enumerate(phi_match)}
    assert None not in row_map.values() and len(set(row_map.values())) == n_phi

    found = multiplier_matching(ref_rank, gen_rank, row_map)
    assert found is not None, "no renaming of the multipliers matches the rank equations"
    mapping, _ = found
    assert set(mapping) == set(ref_mults)

    # with the renaming, the rank block and the normalization coincide up to sign
    renamed = [rename(p, mapping) for p in ref_rank + ref_norm]
    assert match_up_to_sign(renamed, gen_rank + gen_norm) is not None

    # the renaming is the one the Φ signs predict, except where the report
    # printed a row with the opposite sign of the one it differentiated
    # (3R: x and y rows, written 'l1*c1 + ... - x' but differentiated as 'x - ...')
    flipped = sorted(k for k, (j, tau) in mapping.items()
                     if tau != phi_match[ref_mults.index(k)][1])
    assert flipped == {"three_r": ["xi1", "xi2"], "planar_stewart": []}[name]


@pytest.mark.parametrize("name", sorted(CASES))
def test_ranges_valid_and_at_least_as_tight(name):
    ref = reference(name)
    system, _, _, _, ranges = generated(name, "cuik")
    ref_ranges = {v.name: (v.lo, v.hi) for v in ref.variables}
    plain = [n for n in ranges if not MULT.match(n)]
    assert set(plain) == {n for n in ref_ranges if not MULT.match(n)}
    for n in plain:
        lo, hi = ranges[n]
        assert math.isfinite(lo) and math.isfinite(hi) and lo <= hi, n
        rlo, rhi = ref_ranges[n]
        assert rlo - 1e-12 <= lo and hi <= rhi + 1e-12, (n, (lo, hi), (rlo, rhi))
    # multipliers: |ξ_k| <= 1 since Σ ξ² = 1, and ξ1 >= 0 halves the set (ξ, -ξ)
    mults = [n for n in ranges if MULT.match(n)]
    assert ranges[mults[0]] == (0.0, 1.0)
    assert all(ranges[n] == (-1.0, 1.0) for n in mults[1:])


def _three_r_samples(rng, n):
    alpha = math.pi / 3
    theta = rng.uniform(-alpha, alpha, (n, 3))
    corners = np.array(np.meshgrid(*[[-alpha, 0.0, alpha]] * 3)).T.reshape(-1, 3)
    theta = np.vstack([theta, corners])
    g = np.cumsum(theta, axis=1)  # absolute angles g1, g2, g3
    c, s = np.cos(g), np.sin(g)
    cr = np.cos(theta)
    t = np.sqrt(np.maximum(cr - 0.5, 0.0))
    x = 4 * c[:, 0] + 2 * c[:, 1] + c[:, 2]
    y = 4 * s[:, 0] + 2 * s[:, 1] + s[:, 2]
    vals = {"x": x, "y": y}
    for i in range(3):
        vals.update({f"c{i+1}": c[:, i], f"s{i+1}": s[:, i], f"cr{i+1}": cr[:, i],
                     f"t{i+1}": t[:, i]})
    return vals


def _stewart_samples(rng, n):
    x, y = rng.uniform(-3, 3, n), rng.uniform(-3, 3, n)
    phi = rng.uniform(-math.pi, math.pi, n)
    c, s = np.cos(phi), np.sin(phi)
    lengths = [np.hypot(x + 1 - c, y - s), np.hypot(x - 1 - c, y - s),
               np.hypot(x - 2 + c, y + s)]
    limits = [(math.sqrt(2), 2.0), (math.sqrt(2), 2.0), (1.0, 3.0)]
    ok = np.ones(n, dtype=bool)
    for l, (a, b) in zip(lengths, limits):
        ok &= (a <= l) & (l <= b)
    vals = {"x": x[ok], "y": y[ok], "c": c[ok], "s": s[ok]}
    for i, (l, (a, b)) in enumerate(zip(lengths, limits), 1):
        si = np.clip((l[ok] - (a + b) / 2) / ((b - a) / 2), -1, 1)
        vals[f"s{i}"] = si
        vals[f"c{i}"] = np.sqrt(1 - si**2)
    return vals


@pytest.mark.parametrize("name", sorted(CASES))
def test_ranges_contain_the_true_range(name):
    """Configurations within the limits satisfy Φ and lie inside the printed ranges."""
    system, polys, kinds, _, ranges = generated(name, "cuik")
    rng = np.random.default_rng(11)
    vals = (_three_r_samples if name == "three_r" else _stewart_samples)(rng, 200000)
    count = len(vals["x"])
    assert count > 500
    for poly, kind in zip(polys, kinds):
        if kind in ("rank", "norm"):
            continue
        total = np.zeros(count)
        for m, c in poly.items():
            term = np.full(count, c)
            for v, p in m:
                term = term * vals[v] ** p
            total += term
        assert np.max(np.abs(total)) < 1e-9, (kind, poly)
    for n, v in vals.items():
        lo, hi = ranges[n]
        assert lo <= v.min() and v.max() <= hi, (n, (lo, hi), (v.min(), v.max()))
    if name == "three_r":
        # the bounds of cr and t are attained at the joint limits
        for i in (1, 2, 3):
            assert vals[f"cr{i}"].min() == pytest.approx(ranges[f"cr{i}"][0], abs=1e-12)
            assert vals[f"t{i}"].max() == pytest.approx(ranges[f"t{i}"][1], abs=1e-12)
