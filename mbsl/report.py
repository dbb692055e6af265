"""The text ``mbslc check`` prints: counts, partition, expected dimension."""

from __future__ import annotations

from typing import Optional

from .ir import System


def _names(names) -> str:
    return ", ".join(names) if names else "(none)"


def _rows_without(rows) -> str:
    if not rows:
        return ""
    if len(rows) == 1:
        return f" (row {rows[0] + 1} has no z entry and gets none)"
    return f" (rows {', '.join(str(r + 1) for r in rows)} have no z entry and get none)"


def check_report(system: System, numeric: str = "", numeric_warnings: int = 0) -> str:
    """The report; numeric: the lines of the numerical degeneracy test, placed before the
    warning count (which then includes its numeric_warnings)."""
    lines = [f"mechanism {system.name} ({system.file})"]
    kinds: dict[str, int] = {}
    for e in system.equations:
        kinds[e.kind] = kinds.get(e.kind, 0) + 1
    lines.append(f"  equations: {system.n_equations} ("
                 + ", ".join(f"{n} {k}" for k, n in kinds.items()) + ")")
    inequalities = sum(1 for e in system.equations if e.relation != "=")
    if inequalities:
        lines.append(f"  inequalities: {inequalities} (<=, >=; kept as constraints, not part of "
                     "Phi: no multiplier, no rank row)")
    lines.append(f"  variables: {system.n_variables}")
    lines.append(f"  outputs:   {_names(system.outputs)}")
    lines.append(f"  inputs:    {_names(system.inputs)}")
    if system.eliminated:
        lines.append(f"  eliminated (--simplify): {_names([v for v, _ in system.eliminated])}")
    rank = system.rank
    if rank is None:
        lines.append("  singular wrt: none (Phi and its limits only)")
        lines.append(f"  expected dimension: {system.expected_dimension} (nq - ne)")
    else:
        lines.append(f"  singular wrt (u): {_names(rank.wrt)}")
        lines.append(f"  z: {_names(rank.z)}")
        lines.append(f"  multipliers: {len(rank.multipliers)} of {rank.n_phi} rows of Phi"
                     + _rows_without(rank.rows_without_multiplier))
        cut = sum(1 for e in system.equations if e.kind == "section")
        if rank.multipliers and cut:  # the formula says what the number is: sections count
            lines.append(f"  expected dimension: {system.expected_dimension} "
                         f"(nu + ne' - ne - 1 - ns = {len(rank.wrt)} + {len(rank.multipliers)} - "
                         f"{rank.n_phi} - 1 - {cut}, ns section equations)")
        elif rank.multipliers:
            lines.append(f"  expected dimension: {system.expected_dimension} "
                         f"(nu + ne' - ne - 1 = {len(rank.wrt)} + {len(rank.multipliers)} - "
                         f"{rank.n_phi} - 1)")
        else:
            lines.append(f"  expected dimension: {system.expected_dimension} "
                         "(nq - ne: no rank conditions)")
    if numeric:
        lines.extend(numeric.rstrip("\n").split("\n"))
    warned = sum(1 for w in system.warnings if w.severity != "note")
    lines.append(f"  warnings: {warned + numeric_warnings}")
    return "\n".join(lines) + "\n"


# ------------------------------------------------------- numerical degeneracy test
RANK_RTOL = 1e-6  # singular values below this times the largest count as zero
def _newton(num, x, iterations: int = 30):
    """Newton steps with the Jacobian's singular values below 1e-4 of the largest cut off.
    Near a family where equations are dependent, dΦ_q off the family has one small
    singular value per dependent equation; the plain minimum-norm step follows it and
    Newton creeps to the family's most singular points (a parallelogram's collinear
    ones) instead of the nearest point."""
    import numpy as np

    for _ in range(iterations):
        f = num.F(x)
        if not np.all(np.isfinite(f)) or np.max(np.abs(f), initial=0.0) < 1e-14:
            break
        x = x + np.linalg.lstsq(num.J(x), -f, rcond=1e-4)[0]
    return x


def _on_a_family(num, x, r: int, tries: int = 3) -> bool:
    """Whether the rank deficiency of dΦ_q at x persists on a family of configurations:
    small steps along the null space of dΦ_q(x), projected back on Φ = 0, reach points
    away from x where the rank is still r. True at a point of a component whose
    equations are dependent (a planar parallelogram's); False at a singular point of a
    component of the expected dimension (a branch crossing: the rank is higher nearby)
    or at a rank-deficient isolated point (the projection falls back on x)."""
    import numpy as np

    from .numeric import numeric_rank

    rng = np.random.default_rng(1)
    _, _, vt = np.linalg.svd(num.J(x))
    null = vt[r:].T
    if null.shape[1] == 0:
        # rank nq < ne: an isolated configuration (a bar pinned twice), its own family
        return True
    h = 1e-3 * max(1.0, float(np.max(np.abs(x))))
    with np.errstate(all="ignore"):
        for _ in range(tries):
            v = null @ rng.standard_normal(null.shape[1])
            v /= np.linalg.norm(v)
            y = _newton(num, x + h * v)
            if not (np.all(np.isfinite(y)) and num.residual(y) < 1e-10):
                return False
            if np.linalg.norm(y - x) < 0.5 * h or numeric_rank(num.J(y), RANK_RTOL) != r:
                return False
    return True


def _classify(num, x, ne: int, r: int):
    """(local dimension of C at a configuration, the configuration, rank dΦ_q there).

    At a singular point (rank below ne, not on a family), a configuration a step of 1e-2
    away along the null space is looked at instead: Newton is drawn to such points (a
    parallelogram's collinear ones), while the mobility is the generic points'. None as
    the dimension if every such step fails too."""
    import numpy as np

    from .numeric import numeric_rank

    nq = num.n
    if r == ne:
        return nq - ne, x, r
    if _on_a_family(num, x, r):
        return nq - r, x, r
    rng = np.random.default_rng(2)
    _, _, vt = np.linalg.svd(num.J(x))
    null = vt[r:].T
    h = 1e-2 * max(1.0, float(np.max(np.abs(x))))
    with np.errstate(all="ignore"):
        for _ in range(4):
            v = null @ rng.standard_normal(null.shape[1])
            y = _newton(num, x + h * v / np.linalg.norm(v))
            if not (np.all(np.isfinite(y)) and num.residual(y) < 1e-10 and num.inside(y)) \
                    or np.linalg.norm(y - x) < 0.5 * h:
                continue
            ry = numeric_rank(num.J(y), RANK_RTOL)
            if ry == ne:
                return nq - ne, y, ry
            if ry > r and _on_a_family(num, y, ry):
                return nq - ry, y, ry
    return None, x, r


def _joint_of(system: System, origin) -> Optional[str]:
    """The joint (or body) an equation of the mechanism comes from, by its statement."""
    mech = system.mechanism
    if mech is None or origin is None or origin.span is None:
        return None
    for j in mech.model.joints:
        if j.span == origin.span:
            return j.name
    return None


def degeneracy_report(system: System, configurations: int = 5, tries: int = 400,
                      seed: int = 0) -> tuple[str, list]:
    """Lines for ``mbslc check`` and warnings, from assembled configurations found
    numerically (points of Φ = 0 in the ranges).

    - rank dΦ_q at each configuration; where it is below ne on a family of configurations
      (not only at a singular point of C), the equations are dependent there, and a
      vector of the left null space is a multiplier solving dΦ_zᵀξ = 0 on all of that
      family: the singularity system holds on it;
    - for a mechanism, its mobility two ways (see _mobility);
    - rank of the multiplier block (the rows of dΦ_z that have a multiplier), the same
      question for the rank conditions as generated.
    Deterministic: a fixed random seed."""
    try:
        import numpy as np

        from .numeric import assembled_configurations, numeric_rank, phi_indices
    except ImportError as exc:  # pragma: no cover - numpy/scipy are dependencies
        return f"  numerical check: skipped ({exc.name} is not installed)\n", []
    from .errors import Note, warning

    if system.mechanism is not None:
        # a mechanism may have assembly modes of different dimensions (the double
        # parallelogram's rigid ones beside its moving one): look at more of them
        configurations = max(configurations, 10)
    num, found = assembled_configurations(system, configurations, tries, seed, circles=True)
    if num is None:
        return "", []
    phi, q = phi_indices(system)
    lines = []
    warns = []
    if not found:
        lines.append(f"  numerical check: no assembled configuration (a point of Phi = 0 in the "
                     f"ranges) found from {tries} random starts")
        warns.append(warning("no assembled configuration found in the ranges: the mechanism "
                             "may not assemble (check the ranges and the constants)"))
        return "\n".join(lines) + "\n", warns
    ne, nq = len(phi), len(q)
    # the rank with a tolerance of 1e-6: a configuration Newton stopped at 1e-7 from a
    # singular point (residual 1e-14) has singular values of 1e-7 that are not a rank.
    # The local dimension of C at each configuration: nq - rank where the rank is full or
    # its deficiency persists nearby; None at a singular point (a crossing of branches)
    # with no regular one found next to it
    local, ranks = [], []
    for k, x in enumerate(found):
        d, found[k], r = _classify(num, x, ne, numeric_rank(num.J(x), RANK_RTOL))
        local.append(d)
        ranks.append(r)
    jacobians = [num.J(x) for x in found]
    deficient = [k for k, d in enumerate(local) if d is not None and ranks[k] < ne]
    lines.append(f"  numerical check: {len(found)} assembled configuration"
                 f"{'s' if len(found) != 1 else ''} found (Phi = 0 to 1e-10, in the ranges)")
    dependency = None
    if not deficient:
        r = max(ranks)
        if r == ne:
            lines.append(f"  rank dPhi_q: {r} = ne (no redundant equation)")
        else:  # only singular points found
            lines.append(f"  rank dPhi_q: {r} < ne = {ne} at singular configurations only "
                         "(not redundant: the rank is full near them)")
    else:
        best = min(deficient, key=lambda k: (ranks[k], k))
        r = ranks[best]
        where = ("at every assembled configuration found" if len(deficient) == len(found)
                 else f"at {len(deficient)} of the {len(found)} assembled configurations found")
        lines.append(f"  rank dPhi_q: {r} < ne = {ne} {where} (redundant equations)")
        u, _, _ = np.linalg.svd(jacobians[best])
        left = u[:, r:]
        involved = [phi[k] for k in range(ne) if np.max(np.abs(left[k])) > 1e-6]
        notes = [Note(f"equation {i + 1}: {system.equations[i].origin.where()}",
                      system.equations[i].origin.span) for i in involved]
        scope = "all of C" if len(deficient) == len(found) else "all of those configurations"
        consequence = (f"equations {', '.join(str(i + 1) for i in involved)} are linearly "
                       f"dependent ({ne - r} of them redundant), so the singularity system "
                       f"dPhi_z^T xi = 0 has a solution at every such configuration: it holds "
                       f"on {scope}")
        dependency = (involved, notes, consequence)
        message = (f"the equations of Phi are dependent: rank dPhi_q = {r} < ne = {ne} "
                   f"{where}; " + consequence)
        first = system.equations[involved[0]].origin.span if involved else None
        if system.mechanism is None:
            warns.append(warning(message, first, notes))
    if system.mechanism is not None:
        m_lines, m_warns = _mobility(system, nq, ne, ranks, local, found, dependency)
        lines.extend(m_lines)
        warns.extend(m_warns)
        if dependency is not None and not m_warns:  # not expected: see _mobility
            warns.append(warning(message, first, notes))
    rank = system.rank
    if rank is not None and rank.multipliers:
        rows = [phi.index(row) for _, row in rank.multipliers if row in phi]
        zcols = [num.index(n) for n in rank.z if n in num.names]
        mranks = [numeric_rank(J[np.ix_(rows, zcols)]) for J in jacobians]
        mr, nm = max(mranks), len(rows)
        if mr == nm:
            lines.append(f"  multiplier block dPhi_z: rank {mr} = ne' (generically full: the "
                         "singularities are a proper subset of C)")
        else:
            lines.append(f"  multiplier block dPhi_z: rank {mr} < ne' = {nm} at every "
                         "configuration found (degenerate: the system holds on all of C)")
            if not deficient:
                warns.append(warning(
                    f"the multiplier block dPhi_z has rank {mr} < ne' = {nm} at every "
                    "assembled configuration found: dPhi_z^T xi = 0 has a solution everywhere "
                    "and the singularity system holds on all of C", system.wrt_span))
        if mr == nm or not deficient:  # (all of C singular: said above)
            s_lines, s_warns = rank_drop_report(system, generic=mr)
            lines.extend(s_lines)
            warns.extend(s_warns)
    return "\n".join(lines) + "\n", warns


def user_freedoms(system: System) -> tuple[int, int]:
    """The freedoms the file's own statements add to a mechanism, and the equations they
    remove: +1 per `var` and per `angle` (two variables, one circle), -1 per `eq`
    equation; eliminated (--simplify) user variables counted as if kept (each went with
    its limit's defining equation, which is not the file's `eq`)."""
    mech = system.mechanism
    generated = set()
    if mech is not None:
        generated = {j.name for j in mech.model.joints}
    added = sum(1 for v in system.variables if v.kind == "var" and v.origin.kind == "var")
    added += sum(1 for a in system.angles if a.origin is not None and a.origin.kind == "angle")
    limit_names = {lim.cos_name for lim in system.limits if lim.kind != "distance"}
    added += sum(1 for v, _ in system.eliminated if v not in generated and v not in limit_names)
    removed = sum(1 for e in system.equations
                  if e.kind == "kinematic" and e.relation == "=" and e.origin.kind == "eq")
    return added, removed


def _mobility(system: System, nq: int, ne: int, ranks, local, found, dependency):
    """The mobility two ways, and a warning where they disagree.

    The count: Grübler–Kutzbach (Model.grubler) on the bodies and joints, plus one per
    `var` and `angle` of the file, minus one per `eq` equation. The numerical mobility:
    the local dimension of the configuration space, nq - rank dΦ_q, over all of Φ and q.
    Φ's bookkeeping does not change it: a limit adds two variables (cr, t) and two
    equations, a quantity variable (P_x) one and its defining equation, an angle two and
    its circle (one freedom, as counted), a leg its length and one equation (the count's
    0), a prismatic joint its stroke (closing a loop: and two equations); and those
    equations are independent inside the limits (each is the only one, with its
    partner, that holds its new variables). So the two numbers compare directly:

        numerical - count = (ne - rank dΦ_q) + (joint constraints implied identically)

    the second term the formulation's own (Mechanism.implied: a prismatic joint between
    bodies that keep one orientation already, a closure coordinate that holds in
    constants). The numerical mobility is never below the count (nq - rank >= nq - ne),
    except where a configuration cannot move at all though the count says it should."""
    from .errors import Note, warning

    mech = system.mechanism
    model = mech.model
    grubler, words = model.grubler()
    added, removed = user_freedoms(system)
    count = grubler + added - removed
    lines = [f"  mobility (Gruebler-Kutzbach): {words}"
             + (f"; with the file's var/angle (+{added}) and eq (-{removed}): {count}"
                if added or removed else "")]
    measured = [d for d in local if d is not None]
    warns = []
    if not measured:
        lines.append("  mobility (numerical): not measured (every configuration found is a "
                     "singular one)")
        return lines, warns
    mobility = max(measured)
    k = local.index(mobility)
    dims = sorted(set(measured))
    detail = (f"nq - rank dPhi_q = {nq} - {ranks[k]}"
              + ("" if len(dims) == 1 else
                 "; other assembly modes found: " + ", ".join(
                     f"{d} at {measured.count(d)} of {len(found)}" for d in dims
                     if d != mobility)))
    lines.append(f"  mobility (numerical): {mobility} ({detail})")
    if mobility == count:
        return lines, warns
    # the joints: those of the dependent equations (by their statement), and those with a
    # constraint implied identically
    joints: list[str] = []
    involved, notes, consequence = dependency or ([], [], "")
    for i in involved:
        name = _joint_of(system, system.equations[i].origin)
        if name is not None and name not in joints:
            joints.append(name)
    for name, why in mech.implied:
        if name not in joints:
            joints.append(name)
        j = model.joint(name)
        notes = notes + [Note(f"{j.kind} {name}: {why} (line {j.span.line})", j.span)]
    order = {j.name: i for i, j in enumerate(model.joints)}
    joints.sort(key=order.get)
    if mobility > count:
        if joints:
            which = (f"the constraints of joint{'s' if len(joints) > 1 else ''} "
                     f"{', '.join(joints)} are dependent")
        else:
            which = "its constraints are dependent"
        moves = (f"it moves with {mobility} degree{'s' if mobility != 1 else ''} of freedom at "
                 "the assembled configurations found" if mobility else
                 "the assembled configurations found are rigid (mobility 0)")
        warns.append(warning(
            f"the mechanism is overconstrained: the Grübler–Kutzbach count gives mobility "
            f"{count}, but {moves}: {which} (a property of the geometry, not a compiler "
            f"defect)"
            + (f"; {consequence}" if consequence else ""),
            model.span, notes))
    else:
        # nq - rank >= nq - ne = count + implied: only a formulation that disagrees with
        # its own count gets here
        warns.append(warning(
            f"the mechanism moves with {mobility} degree{'s' if mobility != 1 else ''} of "
            f"freedom at the assembled configurations found, fewer than the {count} of the "
            f"Grübler–Kutzbach count: Phi has an equation the count does not explain (a "
            f"compiler defect: please report this file)", model.span))
    return lines, warns


# ------------------------------------------------- rank drops along the singular set
SINGULAR_STARTS = 60  # random starts for the singular points check looks at


def singular_points(num, starts: int = SINGULAR_STARTS, seed: int = 0) -> list:
    """Points of the whole system (Φ, the rank conditions, the normalization, the
    sections) in the ranges, from random starts as trace seeds them (Newton from the
    point, and where it fails the two-stage seed: the configuration first, then the
    multipliers; no least_squares, which doubled check's time for few more points),
    without continuation. Distinct up to the sign of ξ. Deterministic: a fixed seed."""
    import numpy as np

    from .numeric import project
    from .trace import _Stages, distinct

    rng = np.random.default_rng(seed)
    span = np.where(num.hi > num.lo, num.hi - num.lo, 0.0)
    stages = _Stages(num)
    found = []
    for _ in range(starts):
        x0 = num.lo + rng.random(num.n) * span
        x = project(num, x0, fallback=False)
        if x is None:
            x = stages.seed(x0)
        if x is not None:
            found.append(x)
    return distinct(num, found)


def rank_drop_report(system: System, starts: int = SINGULAR_STARTS,
                     generic: Optional[int] = None) -> tuple[list, list]:
    """Lines for ``mbslc check`` and warnings: the rank of dΦ_z (the rows with a
    multiplier, the z columns) at singular configurations found numerically.

    At a singular point of a generic kind dΦ_z loses one rank (of its generic rank, the
    largest at the assembled configurations: generic), and ξ is one pair ±ξ. Where it
    loses two or more, the multipliers solving dΦ_zᵀξ = 0 form a circle (a sphere) at
    that one configuration; where that happens along a family of configurations (the
    rotary Delta's self-motion with free arms: three forearms one vector), the
    singularity set has a component of higher dimension than expected, which the solver
    must cover with boxes. The local dimension is observed on the whole system
    (trace.observed_dimension); a warning where it exceeds the expected dimension,
    naming the joints (or equations) whose rows become dependent there."""
    import numpy as np

    from .errors import Note, warning
    from .numeric import NumericSystem, numeric_rank
    from .trace import observed_dimension

    rank = system.rank
    if rank is None or not rank.multipliers:
        return [], []
    num = NumericSystem.from_system(system)
    rows = [num.equations.index(row) for _, row in rank.multipliers if row in num.equations]
    zcols = [num.index(n) for n in rank.z if n in num.names]
    if not rows or not zcols:
        return [], []
    with np.errstate(all="ignore"):
        points = singular_points(num, starts)
    if not points:
        return [f"  singularity set: no point found from {starts} random starts"], []
    blocks = [num.J(x)[np.ix_(rows, zcols)] for x in points]
    ranks = [numeric_rank(b, RANK_RTOL) for b in blocks]
    full = generic if generic is not None else min(len(rows), len(zcols))
    drops = [full - r for r in ranks]
    counts = sorted(set(drops))
    words = ", ".join(
        f"{d} rank{'s' if d != 1 else ''} at {drops.count(d)}" if d else
        f"none at {drops.count(d)}" for d in counts)
    lines = [f"  singularity set: {len(points)} points found from {starts} random starts "
             f"(the whole system to 1e-10, in the ranges); dPhi_z (generic rank {full}) "
             f"loses {words}"]
    deep = [k for k, d in enumerate(drops) if d >= 2]
    if not deep:
        return lines, []
    expected = system.expected_dimension
    dims = {k: observed_dimension(num, points[k]) for k in deep}
    above = [k for k in deep if dims[k] > expected]
    top = max(dims.values())
    lines.append(f"  rank drops of 2 or more: at {len(deep)} of the {len(points)} points; the "
                 "set's dimension observed there: "
                 + ", ".join(f"{d} at {list(dims.values()).count(d)}"
                             for d in sorted(set(dims.values())))
                 + f" (expected {expected}"
                 + ("" if above else ": no component of higher dimension") + ")")
    if not above:  # a circle of multipliers at isolated configurations: still a curve
        return lines, []
    k = max(above, key=lambda j: (dims[j], drops[j], -j))
    u, _, _ = np.linalg.svd(blocks[k])
    left = u[:, ranks[k]:]  # the multipliers' null space there
    involved = [rank.multipliers[i][1] for i in range(len(rows))
                if np.max(np.abs(left[i])) > 1e-6]
    mech = system.mechanism
    owners = [_joint_of(system, system.equations[i].origin) for i in involved]
    joints = list(dict.fromkeys(n for n in owners if n is not None))
    if mech is not None and joints and None not in owners:  # every row a joint's
        model = mech.model
        which = "the constraints of " + ", ".join(
            f"{model.joint(n).kind} {n}" for n in joints)
        notes = [Note(f"{model.joint(n).kind} {n} (line {model.joint(n).span.line})",
                      model.joint(n).span) for n in joints]
        first = model.joint(joints[0]).span
    else:
        which = "equations " + ", ".join(str(i + 1) for i in involved)
        notes = [Note(f"equation {i + 1}: {system.equations[i].origin.where()}",
                      system.equations[i].origin.span) for i in involved]
        first = system.equations[involved[0]].origin.span if involved else system.wrt_span
    q = [i for i in range(num.n) if i not in set(num.multipliers)]
    at = ", ".join(f"{num.names[i]} = {points[k][i]:.4g}" for i in q[:8]) \
        + (", ..." if len(q) > 8 else "")
    n_above = len(above)
    zs = ", ".join(num.names[c] for c in zcols[:6]) + (", ..." if len(zcols) > 6 else "")
    message = (
        f"dPhi_z loses {drops[k]} ranks (rank {ranks[k]} of {full}) at {n_above} of the "
        f"{len(points)} points of the singularity set found: there {which} are dependent "
        f"in z ({zs}), the multipliers form a "
        f"{'circle' if drops[k] == 2 else f'sphere of dimension {drops[k] - 1}'}, not one "
        f"pair +-xi, and the singularity set has a component of dimension {dims[k]}, above "
        f"the expected {expected}, which CUIK must cover with boxes (e.g. at {at})")
    return lines, [warning(message, first, notes)]
