"""The text ``mbslc check`` prints: counts, partition, expected dimension."""

from __future__ import annotations

from dataclasses import dataclass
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


def check_report(system: System, numeric: str = "", numeric_warnings: int = 0,
                 sections: Optional["SectionRank"] = None) -> str:
    """The report; numeric: the lines of the numerical degeneracy test, placed before the
    warning count (which then includes its numeric_warnings); sections: the section
    equations' rank found there (degeneracy_report's .sections), which corrects the
    expected dimension where they are dependent."""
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
            line = (f"  expected dimension: {system.expected_dimension} "
                    f"(nu + ne' - ne - 1 - ns = {len(rank.wrt)} + {len(rank.multipliers)} - "
                    f"{rank.n_phi} - 1 - {cut}, ns section equations)")
            if sections is not None and sections.dependent:
                line += (f"; {sections.corrected} with the dependent section equations "
                         f"counted once (they have rank {sections.rank} on C, not {cut}: "
                         f"{len(rank.wrt)} + {len(rank.multipliers)} - {rank.n_phi} - 1 - "
                         f"{sections.rank})")
            lines.append(line)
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


def _classify_all(num, found: list, ne: int) -> tuple[list, list]:
    """_classify at each configuration found (each replaced by the one _classify returns):
    the local dimensions of C and the ranks of dΦ_q."""
    from .numeric import numeric_rank

    local, ranks = [], []
    for k, x in enumerate(found):
        d, found[k], r = _classify(num, x, ne, numeric_rank(num.J(x), RANK_RTOL))
        local.append(d)
        ranks.append(r)
    return local, ranks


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
        return NumericReport(f"  numerical check: skipped ({exc.name} is not installed)\n", [])
    from .errors import Note, warning

    if system.mechanism is not None:
        # a mechanism may have assembly modes of different dimensions (the double
        # parallelogram's rigid ones beside its moving one): look at more of them
        configurations = max(configurations, 10)
    num, found = assembled_configurations(system, configurations, tries, seed, circles=True)
    if num is None:
        return NumericReport("", [])
    phi, q = phi_indices(system)
    lines = []
    warns = []
    if not found:
        lines.append(f"  numerical check: no assembled configuration (a point of Phi = 0 in the "
                     f"ranges) found from {tries} random starts")
        warns.append(warning("no assembled configuration found in the ranges: the mechanism "
                             "may not assemble (check the ranges and the constants)"))
        return NumericReport("\n".join(lines) + "\n", warns)
    ne, nq = len(phi), len(q)
    # the rank with a tolerance of 1e-6: a configuration Newton stopped at 1e-7 from a
    # singular point (residual 1e-14) has singular values of 1e-7 that are not a rank.
    # The local dimension of C at each configuration: nq - rank where the rank is full or
    # its deficiency persists nearby; None at a singular point (a crossing of branches)
    # with no regular one found next to it
    local, ranks = _classify_all(num, found, ne)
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
    sections = _section_rank(system, num, found, local, ranks, phi)
    expected = system.expected_dimension
    if sections is not None and sections.dependent:
        lines.append(f"  section equations: rank {sections.rank} < ns = {sections.count} on C "
                     f"({sections.dependent} dependent; expected dimension "
                     f"{sections.corrected}, not {sections.expected})")
        warns.append(_section_warning(system, sections))
        expected = sections.corrected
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
            s_lines, s_warns = rank_drop_report(system, generic=mr, expected=expected,
                                                counted=system.expected_dimension)
            lines.extend(s_lines)
            warns.extend(s_warns)
    return NumericReport("\n".join(lines) + "\n", warns, sections)


class NumericReport(tuple):
    """degeneracy_report's answer: the pair (lines, warnings) it has always returned, and
    .sections, the section equations' rank on C (a SectionRank, or None: no section, or
    no regular configuration to measure it at)."""

    def __new__(cls, text: str, warns: list, sections: Optional["SectionRank"] = None):
        pair = super().__new__(cls, (text, warns))
        pair.sections = sections
        return pair


@dataclass(frozen=True)
class SectionRank:
    """The rank of the section equations on the configuration space C: of their
    differentials restricted to the tangent space of C (the null space of dΦ_q), the
    largest at the regular assembled configurations found. Below their count, some cut
    no freedom of their own (cos j1 = a and sin j1 = b with the circle of j1; a section
    on a quantity other sections or Φ fix already), and the expected dimension is
    higher by as many."""

    count: int  # ns: the section equations
    rank: int
    expected: int  # the expected dimension as counted (each section equation -1)
    involved: tuple[int, ...] = ()  # the dependent section equations (System.equations)
    phi: tuple[int, ...] = ()  # the equations of Φ their dependency goes through

    @property
    def dependent(self) -> int:
        return self.count - self.rank

    @property
    def corrected(self) -> int:
        return self.expected + self.dependent


def _section_rank(system: System, num, found, local, ranks, phi) -> Optional[SectionRank]:
    """The section equations' rank on C at the assembled configurations found (see
    SectionRank); None without sections or without a regular configuration."""
    import numpy as np

    from .errors import MbslError
    from .numeric import NumericSystem

    sections = [i for i, e in enumerate(system.equations)
                if e.kind == "section" and e.relation == "="]
    if not sections or system.rank is None or not system.rank.multipliers:
        return None
    try:
        cut = NumericSystem.from_system(system, equations=sections, variables=num.names)
    except MbslError:  # a section on a multiplier (a .cuik file's own): not C's
        return None
    best = None
    for k, x in enumerate(found):
        if local[k] is None:  # a singular point of C: its tangent space is not C's
            continue
        _, _, vt = np.linalg.svd(num.J(x), full_matrices=True)
        tangent = vt[ranks[k]:].T
        S = cut.J(x)
        T = S @ tangent
        scale = max(1.0, float(np.linalg.norm(S, 2)))
        sv = np.linalg.svd(T, compute_uv=False) if T.size else np.zeros(0)
        r = int(np.sum(sv > RANK_RTOL * scale))
        if best is None or r > best[0]:
            best = (r, k, S, T)
    if best is None:
        return None
    r, k, S, T = best
    expected = system.expected_dimension
    if r == len(sections):
        return SectionRank(len(sections), r, expected)
    # the combinations of section rows that vanish on C: the left null space of T; each
    # is a combination of rows of dΦ_q (S^T w in the row space of dΦ_q)
    if T.size:
        left = np.linalg.svd(T, full_matrices=True)[0][:, r:]
    else:  # C is rigid there (no tangent): every section equation cuts nothing
        left = np.eye(len(sections))
    involved = tuple(sections[i] for i in range(len(sections))
                     if np.max(np.abs(left[i])) > 1e-6)
    J = num.J(found[k])
    through = set()
    for w in left.T:
        g = S.T @ w
        v = np.linalg.lstsq(J.T, g, rcond=None)[0]
        big = max(1e-6 * float(np.max(np.abs(v), initial=0.0)), 1e-9)
        through.update(phi[i] for i in range(len(phi)) if abs(v[i]) > big)
    return SectionRank(len(sections), r, expected, involved, tuple(sorted(through)))


def corrected_dimension(system: System, configurations: int = 5, tries: int = 200,
                        seed: int = 0) -> int:
    """The expected dimension with dependent section equations counted once, as check
    reports it (SectionRank.corrected), from assembled configurations; the count as is
    where there are no sections, none are dependent, or no regular configuration is
    found. For trace, whose observed dimension is compared with it."""
    from .numeric import assembled_configurations, phi_indices

    if not any(e.kind == "section" for e in system.equations):
        return system.expected_dimension
    num, found = assembled_configurations(system, configurations, tries, seed, circles=True)
    if num is None or not found:
        return system.expected_dimension
    phi, _ = phi_indices(system)
    local, ranks = _classify_all(num, found, len(phi))
    sections = _section_rank(system, num, found, local, ranks, phi)
    return sections.corrected if sections is not None else system.expected_dimension


def _section_warning(system: System, sections: SectionRank):
    """The warning for dependent section equations: the statements, how many are
    dependent, the equations of Φ their dependency goes through, and the expected
    dimension corrected."""
    from .errors import Note, warning

    eqs = system.equations
    statements = list(dict.fromkeys(eqs[i].origin.span for i in sections.involved))
    by_place: dict = {}  # "(line 10)": the equations of the statements there
    for i in sections.involved:
        o = eqs[i].origin
        place = o.where()[len(o.description):].strip()
        if o.description not in by_place.setdefault(place, []):
            by_place[place].append(o.description)
    names = "; ".join(" and ".join(d) + f" {place}" for place, d in by_place.items())
    n = sections.dependent
    notes = list(dict.fromkeys(Note(eqs[i].origin.where(), eqs[i].origin.span)
                               for i in sections.involved))
    by_origin: dict = {}  # the equations of Φ, by the statement they come from
    for i in sections.phi:
        by_origin.setdefault((eqs[i].origin.where(), eqs[i].origin.span), []).append(i + 1)
    phi = [(f"equation{'s' if len(ks) > 1 else ''} {', '.join(map(str, ks))}: {where}", span)
           for (where, span), ks in by_origin.items()]
    notes += [Note(words, span) for words, span in phi]
    via = ", with " + "; ".join(words for words, _ in phi) if phi else ""
    if sections.count == 1:  # rank 0: it holds on all of C, or what Φ fixes already
        head = ("the section equation is dependent: it has rank 0 on the configuration "
                "space C (at the assembled configurations found), so it cuts no freedom")
    else:
        head = (f"the section equations are dependent: the {sections.count} of them have "
                f"rank {sections.rank} on the configuration space C (at the assembled "
                f"configurations found), so {n} of them cut{'s' if n == 1 else ''} no "
                f"freedom of {'its' if n == 1 else 'their'} own")
    message = (f"{head}: {names}{via}; the expected dimension is {sections.corrected}, not "
               f"the {sections.expected} counted with one freedom per section equation")
    first = statements[0] if statements else None
    return warning(message, first, notes)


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
                     generic: Optional[int] = None, expected: Optional[int] = None,
                     counted: Optional[int] = None) -> tuple[list, list]:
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
    naming the joints (or equations) whose rows become dependent there.

    expected: the dimension the set should have (default the system's; lower where check
    found dependent section equations, which counted is then the count of), compared with
    the dimension observed at every point found: where they disagree other than by a
    rank drop of 2 or more, a warning says so in plain words (_dimension_disagreement)."""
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
    if expected is None:
        expected = system.expected_dimension
    if counted is None:
        counted = expected
    observed = [observed_dimension(num, x) for x in points]
    plain_lines, plain_warns = _dimension_disagreement(
        system, num, points, observed, set(deep), expected, counted)
    lines.extend(plain_lines)
    if not deep:
        return lines, plain_warns
    dims = {k: observed[k] for k in deep}
    above = [k for k in deep if dims[k] > expected]
    lines.append(f"  rank drops of 2 or more: at {len(deep)} of the {len(points)} points; the "
                 "set's dimension observed there: "
                 + ", ".join(f"{d} at {list(dims.values()).count(d)}"
                             for d in sorted(set(dims.values())))
                 + f" (expected {expected}"
                 + ("" if above else ": no component of higher dimension") + ")")
    if not above:  # a circle of multipliers at isolated configurations: still a curve
        return lines, plain_warns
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
    at = _configuration_words(num, points[k])
    n_above = len(above)
    zs = ", ".join(num.names[c] for c in zcols[:6]) + (", ..." if len(zcols) > 6 else "")
    message = (
        f"dPhi_z loses {drops[k]} ranks (rank {ranks[k]} of {full}) at {n_above} of the "
        f"{len(points)} points of the singularity set found: there {which} are dependent "
        f"in z ({zs}), the multipliers form a "
        f"{'circle' if drops[k] == 2 else f'sphere of dimension {drops[k] - 1}'}, not one "
        f"pair +-xi, and the singularity set has a component of dimension {dims[k]}, above "
        f"the expected {expected}, which CUIK must cover with boxes (e.g. at {at})")
    return lines, [warning(message, first, notes)] + plain_warns


def _configuration_words(num, x) -> str:
    """The configuration variables of a point of the whole system, the first eight."""
    q = [i for i in range(num.n) if i not in set(num.multipliers)]
    return ", ".join(f"{num.names[i]} = {x[i]:.4g}" for i in q[:8]) \
        + (", ..." if len(q) > 8 else "")


def _causes(system: System) -> list:
    """What in the system can make the singularity set larger than its count, for the
    warning of _dimension_disagreement: z variables in no equation of Φ that has a
    multiplier (their rank conditions are 0 = 0, and not written: one equation fewer each
    than the count assumes), sections (one that holds on a whole piece of the set)."""
    import sympy

    rank = system.rank
    used = set()
    for _, row in rank.multipliers:
        used |= system.equations[row].expr.free_symbols
    free = [n for n in rank.z if sympy.Symbol(n) not in used]
    causes = []
    if free:
        causes.append(
            f"z variable{'s' if len(free) > 1 else ''} {', '.join(free)} "
            f"appear{'' if len(free) > 1 else 's'} in no equation of Phi with a multiplier: "
            f"{'their rank conditions are' if len(free) > 1 else 'its rank condition is'} "
            f"0 = 0, not written: one equation fewer{' each' if len(free) > 1 else ''} "
            "than the count assumes")
    if any(e.kind == "section" for e in system.equations):
        causes.append("a section that holds on a whole piece of the set follows it instead "
                      "of cutting it")
    return causes


def _dimension_disagreement(system: System, num, points, observed, deep, expected: int,
                            counted: int) -> tuple[list, list]:
    """A line with the dimension observed at the singular points found, where it disagrees
    with the expected one or the expected one was corrected (dependent sections); and a
    warning, in plain words, where the set is larger than expected at points where dPhi_z
    loses at most one rank (the points of larger drops have their own warning), or where
    no point found has the expected dimension."""
    from .errors import warning

    above = [k for k, d in enumerate(observed) if d > expected and k not in deep]
    below = bool(observed) and max(observed) < expected
    lines: list = []
    if not (above or below or expected != counted):
        return lines, []
    dims = sorted(set(observed))
    seen = ", ".join(f"{d} at {observed.count(d)}" for d in dims)
    note = (f"expected {expected}"
            + (f", the dependent section equations counted once; {counted} counted with "
               "each" if expected != counted else "")
            + ("" if above or below else ": they agree"))
    lines.append(f"  the set's dimension observed: {seen} of the {len(points)} points "
                 f"({note})")
    warns = []
    what = (f"the singularity set should be empty (expected dimension {expected})"
            if expected < 0 else f"the singularity set should have dimension {expected}")
    if above:
        top = max(observed[k] for k in above)
        k = next(k for k in above if observed[k] == top)
        shape = {0: "isolated points, ", 1: "a curve, ", 2: "a surface, "}.get(top, "")
        warns.append(warning(
            f"the expected and the observed dimensions disagree: {what}, but at "
            f"{len(above)} of the {len(points)} points found it has dimension {top} "
            f"({shape}e.g. at {_configuration_words(num, points[k])}): its equations are "
            "dependent there in a way the count does not see (dPhi_z loses at most one "
            "rank there" + "".join(f"; {c}" for c in _causes(system))
            + "), so the set is larger than the count says", system.wrt_span))
    if below:
        warns.append(warning(
            f"the expected and the observed dimensions disagree: {what}, but every one of "
            f"the {len(points)} points found is on a piece of dimension {max(observed)} "
            "only: these real points are where a larger (complex) set touches the reals, "
            "or the random starts missed the set's generic points", system.wrt_span))
    return lines, warns
