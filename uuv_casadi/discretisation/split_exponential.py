"""The *exact* ZOH / FOH discretisation, split into a scheduled block and a constant one.

The augmented matrix of `discretisation.hold` (time scaled by dt),

    Z = [[A dt, B dt, 0], [0, 0, I], [0, 0, 0]]   (FOH; ZOH drops the last block),

is block upper triangular once the states are ordered [body; const]: the *const* states
(the thruster lag) have rows of A and B that do not depend on the scheduling parameter
and that only reach const states, so with the hold's states h = [u; u_ramp]

    Z = [[X, E], [0, K]],  X = A_bb dt (scheduled, the rigid body),
    E = [A_bc, B_b, 0] dt,  K = [[A_cc dt, B_c dt, 0], [0, 0, I], [0, 0, 0]] (constant),

and exp(Z) = [[Phi, F], [0, Psi]] with Phi = exp(X), Psi = exp(K) and
F = int_0^1 exp(X (1 - s)) E exp(K s) ds. Scaling and squaring on this form, with
h = 2^-q for q squarings:

- base level: Phi_0 = R(X h), R the diagonal Pade approximant (A-stable: a stable X gives
  a stable Phi, whatever its norm); F_0 = sum_i (X h)^i E J_i, the Taylor series of
  exp(X (h - s)) under the integral, with the constant J_i = int_0^h ((h-s)/h)^i / i!
  exp(K s) ds (h x the last block column of one `scipy.linalg.expm` of a chain of
  identities ending in K h, built once): its error is ||X h||^(N+1) / (N+1)!, however fast
  the lag (K) is;
- each squaring: Phi <- Phi Phi, F <- Phi F + F Psi_k, Psi_k = exp(K h 2^k) constant
  (`scipy.linalg.expm`, once per phase); Psi_k is block diagonal over the lag's independent
  chains (an input's lag and hold states), so F's columns of a chain square alone.

Only the rigid-body block is done per step, as SX scalar code on A's structural non-zeros;
the lag's exponential and coupling integrals are numbers in the generated code. The number
of squarings q is fixed when the code is built, from a bound on alpha(A_bb) dt over the
scheduling range (`norm_bound`, `squarings`): alpha(X h) <= THETA at every state in it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca
import numpy as np
import scipy.linalg

from uuv_casadi.discretisation.hold import Hold

#: Largest alpha(X h) (`norm_bound`) the base level is built for; with PADE_DEGREE and
#: TAYLOR_TERMS below, Pade's error bound (q!)^2 / ((2q)! (2q+1)!) theta^(2q+1) is 2e-16
#: and the Taylor remainder theta^(N+1) / (N+2)! 2e-16 (relative to F's scale) [-].
THETA = 1.0
PADE_DEGREE = 7
TAYLOR_TERMS = 16
#: Bound samples: the sampled maximum is taken with this margin [-].
BOUND_MARGIN = 1.25
_SAMPLES = 512


@dataclass(frozen=True)
class SchedulingRange:
    """The scheduling states the squarings are fixed for (a docking vehicle's envelope):
    speeds |u|, |v|, |w| <= speed_m_s, rates |p|, |q|, |r| <= rate_rad_s, roll and pitch
    within +-tilt_rad, any heading and position, a current of up to current_m_s. Outside
    it the error grows smoothly (the Pade approximant keeps a stable A stable anywhere)."""

    speed_m_s: float = 2.0
    rate_rad_s: float = 2.0
    tilt_rad: float = math.radians(60.0)
    current_m_s: float = 1.5


@dataclass(frozen=True)
class StateSplit:
    """Indices of the scheduled (`body`) and constant (`const`) states of a model."""

    body: tuple[int, ...]
    const: tuple[int, ...]


def split_states(a: ca.SX, b: ca.SX, scheduling: ca.SX) -> StateSplit:
    """The largest set of states whose rows of A and B do not depend on `scheduling` and
    whose rows of A reach only states of the set (the block K above); the rest are body."""
    n = a.shape[0]
    const = {i for i in range(n) if not ca.depends_on(ca.horzcat(a[i, :], b[i, :]), scheduling)}
    changed = True
    while changed:
        changed = False
        for i in sorted(const):
            columns = set(a[i, :].sparsity().get_col())
            if not columns <= const:
                const.discard(i)
                changed = True
    return StateSplit(tuple(i for i in range(n) if i not in const), tuple(sorted(const)))


def norm_bound(
    a_matrix: ca.Function,
    names: tuple[str, ...],
    body: tuple[int, ...],
    scheduling: SchedulingRange = SchedulingRange(),
) -> float:
    """A bound [1/s] on alpha(A_bb) = max(||A_bb^4||_1^(1/4), ||A_bb^5||_1^(1/5)) over
    `scheduling` (A_bb the rows and columns `body` of `a_matrix(p, current)`, p's entries
    named `names`): BOUND_MARGIN x the maximum over seeded random states in the range.
    Al-Mohy and Higham (2009, thm 4.2): a series sum_{k>=l} c_k X^k with l >= 12 is bounded
    by sum |c_k| alpha^k, so alpha, not ||A_bb||_1 (4x larger for a non-normal A_bb),
    bounds the Pade and Taylor errors of the base level."""
    if not body:
        return 0.0
    rng = np.random.default_rng(0)
    where = {name: i for i, name in enumerate(names)}
    limits = {"u": "speed_m_s", "v": "speed_m_s", "w": "speed_m_s"}
    limits |= {"p": "rate_rad_s", "q": "rate_rad_s", "r": "rate_rad_s"}
    limits |= {"phi": "tilt_rad", "theta": "tilt_rad"}
    size = a_matrix.size1_in(0)
    worst = 0.0
    for _ in range(_SAMPLES):
        p = np.zeros(size)
        if "psi" in where:
            p[where["psi"]] = rng.uniform(-math.pi, math.pi)
        for name, field_name in limits.items():
            if name in where:
                span = getattr(scheduling, field_name)
                p[where[name]] = rng.uniform(-span, span)
        current = rng.normal(size=3)
        current *= scheduling.current_m_s * rng.uniform() / max(np.linalg.norm(current), 1e-12)
        x = np.asarray(a_matrix(p, current))[np.ix_(body, body)]
        x2 = x @ x
        x4 = x2 @ x2
        d4 = np.abs(x4).sum(axis=0).max() ** 0.25
        d5 = np.abs(x4 @ x).sum(axis=0).max() ** 0.2
        worst = max(worst, d4, d5)
    return BOUND_MARGIN * float(worst)


def squarings(bound: float, dt: float) -> int:
    """Squarings q such that alpha(A_bb) dt 2^-q <= THETA, for alpha <= bound [1/s]."""
    if not (bound >= 0 and math.isfinite(bound)):
        raise ValueError(f"expected a finite bound on alpha(A_bb) >= 0, got {bound}")
    scaled = bound * dt
    return 0 if scaled <= THETA else math.ceil(math.log2(scaled / THETA))


def _sparse(matrix: np.ndarray, pattern: np.ndarray) -> ca.DM:
    """`matrix` as a DM with only `pattern`'s entries (exact zeros elsewhere)."""
    kept = np.where(pattern, matrix, 0.0)
    rows, cols = np.nonzero(kept)
    return ca.DM.triplet(rows.tolist(), cols.tolist(), kept[rows, cols].tolist(), *kept.shape)


def _on(matrix: np.ndarray, pattern: np.ndarray) -> ca.DM:
    """`matrix`'s entries on `pattern`, zeros kept as entries: a constant of exactly the
    pattern a kernel takes (a constant of another pattern is projected at run time)."""
    return ca.DM(_pattern_of(pattern), matrix.T[pattern.T].tolist())


def _phi_integrals(k_h: np.ndarray, h: float, terms: int) -> list[np.ndarray]:
    """J_i = int_0^h ((h-s)/h)^i / i! exp(K s) ds, i = 0..terms, with k_h = K h: h x the
    blocks (terms - i, terms + 1) of expm of [[N, e_last I], [0, K h]], N the shift of
    terms + 1 identity blocks (its exponential's block (j, terms) is (1-s)^(terms-j)/...)."""
    w = k_h.shape[0]
    size = (terms + 2) * w
    chain = np.zeros((size, size))
    for i in range(terms + 1):
        chain[i * w : (i + 1) * w, (i + 1) * w : (i + 2) * w] = np.eye(w)
    chain[-w:, -w:] = k_h
    full = scipy.linalg.expm(chain)
    last = slice((terms + 1) * w, size)
    return [h * full[(terms - i) * w : (terms - i + 1) * w, last] for i in range(terms + 1)]


def _pade_coefficients(degree: int) -> list[float]:
    """c_j of the diagonal Pade approximant N(x) / N(-x), N(x) = sum_j c_j x^j."""
    return [
        math.factorial(2 * degree - j)
        * math.factorial(degree)
        / (math.factorial(2 * degree) * math.factorial(j) * math.factorial(degree - j))
        for j in range(degree + 1)
    ]


def _pade_kernels(x: ca.SX, degree: int) -> tuple[ca.Function, ca.Function] | None:
    """The base level's R(x) = D(x)^-1 N(x), the diagonal [degree/degree] Pade approximant
    of exp(x) (A-stable), as two SX kernels on x's structure: `power` (called once per
    degree: P <- P x11, N += c P, D += (-1)^j c P) and `finish` (the solve), or None if x
    has no active state. The states whose column of x is structurally zero (positions,
    heading) are `passive`: x = [[x11, 0], [x21, 0]], every power is x^j = [[x11^j, 0],
    [x21 x11^(j-1), 0]], D and N are block lower triangular, so only D11 is factorised:
    R = [[R11, 0], [N21 - D21 R11, I]]. P, N, D are x^j's active columns (all rows)."""
    n = x.shape[0]
    passive = [j for j in range(n) if x[:, j].nnz() == 0]
    active = [j for j in range(n) if j not in passive]
    if not active:
        return None
    na = len(active)
    sp = ca.Sparsity.dense(n, na)
    p_, num, den = ca.SX.sym("P", sp), ca.SX.sym("N", sp), ca.SX.sym("D", sp)
    c, sign = ca.SX.sym("c"), ca.SX.sym("sign")
    power = ca.Function(
        "expm_pade_power",
        [p_, num, den, x, c, sign],
        [p_ @ x[active, active], num + c * p_, den + sign * c * p_],
    )
    out = ca.SX.eye(n)
    r11 = ca.solve(den[active, :], num[active, :])
    out[active, active] = r11
    if passive:
        out[passive, active] = num[passive, :] - den[passive, :] @ r11
    finish = ca.Function("expm_pade_finish", [num, den], [out])
    return power, finish


def _pade(x_h_mx: ca.MX, x_h: ca.SX, phi_sp: ca.Sparsity, degree: int) -> ca.MX:
    """R(X h) (`_pade_kernels`) at the MX `x_h_mx` of `x_h`'s structure, on `phi_sp`."""
    n = x_h.shape[0]
    kernels = _pade_kernels(x_h, degree)
    if kernels is None:
        return ca.MX(ca.DM.eye(n))
    power, finish = kernels
    active = [j for j in range(n) if x_h[:, j].nnz() > 0]
    eye = np.zeros((n, len(active)))
    eye[active, range(len(active))] = 1.0
    c = _pade_coefficients(degree)
    p_mx, num, den = x_h_mx[:, active], ca.MX(ca.DM(c[0] * eye)), ca.MX(ca.DM(c[0] * eye))
    for j in range(1, degree + 1):
        p_mx, num, den = power(ca.densify(p_mx), num, den, x_h_mx, c[j], (-1) ** j)
    return ca.project(finish(num, den), phi_sp)


def _closure(pattern: np.ndarray) -> np.ndarray:
    """Structural non-zeros of exp(S) for a matrix of `pattern`: the pairs (i, j) with a
    path j -> i (closed under products, so every level's blocks fit it)."""
    w = pattern.shape[0]
    reach = (np.eye(w) + pattern) > 0
    for _ in range(max(1, math.ceil(math.log2(max(w, 2))))):
        reach = (reach.astype(float) @ reach.astype(float)) > 0
    return reach


def _pattern_of(matrix: np.ndarray) -> ca.Sparsity:
    rows, cols = np.nonzero(matrix)
    return ca.Sparsity.triplet(*matrix.shape, rows.tolist(), cols.tolist())


def split_exact(
    a: ca.SX, b: ca.SX, inputs: list[ca.SX], dt: float, hold: Hold, bound: float
) -> ca.Function:
    """inputs -> (A, B0, B1) of x_dot = A x + B u by the split exponential (module
    docstring); A, B functions of the SX symbols `inputs` only, `bound` [1/s] a bound on
    alpha(A_bb) over the scheduling range (`norm_bound`; it fixes the squarings).

    The per-step part is SX kernels on fixed sparsity patterns (the structural closure of
    the augmented matrix, which every level's blocks fit): the base level's Pade
    approximant, one term of F_0 (called TAYLOR_TERMS + 1 times), the squarings
    (`_squarings`: a kernel per kind of lag chain and one matrix-vector product, called per
    chain, column and level, the constant exp(K h 2^k) as data), and the assembly of
    (A, B0, B1): calls of one body each, so the text grows neither with q nor with the
    number of inputs, and the work memory is one level's."""
    n, m = a.shape[0], b.shape[1]
    scheduling = ca.vertcat(*inputs)
    split = split_states(a, b, scheduling)
    body, const = list(split.body), list(split.const)
    nb, nc = len(body), len(const)
    holds = m if hold is Hold.ZOH else 2 * m
    w = nc + holds
    fixed = ca.Function("fixed", [scheduling], [a[const, :], b[const, :]])
    a_c, b_c = (np.asarray(ca.DM(v)) for v in fixed(ca.DM.zeros(*scheduling.shape)))
    k = np.zeros((w, w))
    k[:nc, :nc] = a_c[:, const] * dt
    k[:nc, nc : nc + m] = b_c * dt
    if hold is Hold.FOH:
        k[nc : nc + m, nc + m :] = np.eye(m)
    x_h_expr = a[body, body]
    e_expr = ca.horzcat(a[body, const] * dt, b[body, :] * dt, ca.SX(nb, holds - m))
    q = squarings(bound, dt)
    h = 2.0**-q
    x_h_expr = x_h_expr * (dt * h)
    structure = np.zeros((nb + w, nb + w))
    structure[:nb, :nb] = np.asarray(ca.DM(x_h_expr.sparsity(), 1))
    structure[:nb, nb:] = np.asarray(ca.DM(e_expr.sparsity(), 1))
    structure[nb:, nb:] = k != 0
    reach = _closure(structure != 0)
    phi_sp, f_sp = _pattern_of(reach[:nb, :nb]), _pattern_of(reach[:nb, nb:])
    k_reach = reach[nb:, nb:]

    blocks = ca.Function("expm_blocks", inputs, [x_h_expr, e_expr])
    x_h = ca.SX.sym("Xh", x_h_expr.sparsity())
    phi, f = ca.SX.sym("Phi", phi_sp), ca.SX.sym("F", f_sp)
    psi = _sparse(scipy.linalg.expm(k), k_reach)
    a_d = ca.SX(n, n)
    a_d[body, body] = phi
    a_d[body, const] = f[:, :nc]
    a_d[const, const] = psi[:nc, :nc]
    gamma1 = ca.SX(n, m)
    gamma1[body, :] = f[:, nc : nc + m]
    gamma1[const, :] = psi[:nc, nc : nc + m]
    gamma2 = ca.SX(n, m)
    if hold is Hold.FOH:
        gamma2[body, :] = f[:, nc + m :]
        gamma2[const, :] = psi[:nc, nc + m :]
    assemble = ca.Function("expm_assemble", [phi, f], [a_d, gamma1 - gamma2, gamma2])

    args = [ca.MX.sym(f"in{i}", v.sparsity()) for i, v in enumerate(inputs)]
    x_h_mx, e_mx = blocks(*args)
    reached = sorted(set(e_expr.sparsity().get_col()))
    f_mx = _coupling_base(x_h_mx, x_h, e_mx, reached, _phi_integrals(k * h, h, TAYLOR_TERMS),
                          k_reach, f_sp)  # fmt: skip
    phi_mx = _pade(x_h_mx, x_h, phi_sp, PADE_DEGREE)
    if q:
        phi_mx, f_mx = _squarings(phi_mx, f_mx, x_h_expr, f_sp, k * h, k_reach, q)
    return ca.Function("split_exponential", args, list(assemble(phi_mx, f_mx)))


def _chains(k_reach: np.ndarray) -> list[list[int]]:
    """The independent chains of the constant block: the connected components of the
    closure's pattern (each index with every index it reaches or is reached from), each
    in ascending order. exp(K s) is block diagonal over them."""
    w = k_reach.shape[0]
    linked = k_reach | k_reach.T
    seen: set[int] = set()
    chains = []
    for start in range(w):
        if start in seen:
            continue
        chain, todo = set(), [start]
        while todo:
            i = todo.pop()
            if i not in chain:
                chain.add(i)
                todo.extend(int(j) for j in np.nonzero(linked[i])[0])
        seen |= chain
        chains.append(sorted(chain))
    return chains


def _coupling_base(x_h_mx, x_h, e_mx, reached, integrals, k_reach, f_sp) -> ca.MX:
    """F_0 = sum_i (X h)^i E J_i (module docstring), per lag chain: J_i is block diagonal
    over the chains (`_chains`) as exp(K s) is, so F_0's columns of a chain c are
    sum_i V_i[:, r_c] J_i[r_c, c], V_i = (X h)^i E[:, r_c], r_c the chain's columns E reaches
    (its lag outputs). Per kind of chain: V <- (X h) V by one kernel, and F_c += V_c J_c by a
    kernel of one chain's size mapped over the chains (a C loop)."""
    nb = x_h.shape[0]
    f_pattern = np.asarray(ca.DM(f_sp, 1)) != 0
    kinds: dict[tuple, list[tuple[list[int], list[int]]]] = {}
    for chain in _chains(k_reach):
        outputs = [r for r in reached if r in chain]
        if not outputs:
            continue  # nothing of E reaches it: F_0's and every level's columns are zero
        j_c = k_reach[np.ix_(outputs, chain)]
        key = (len(outputs), f_pattern[:, chain].tobytes(), j_c.shape, j_c.tobytes())
        kinds.setdefault(key, []).append((chain, outputs))
    x_sym = ca.SX.sym("Xh", x_h.sparsity())
    blocks, columns = [], []
    for kind, members in enumerate(kinds.values()):
        chain0, outputs0 = members[0]
        f_sp_c = _pattern_of(f_pattern[:, chain0])
        j_sp = _pattern_of(k_reach[np.ix_(outputs0, chain0)])
        v_c, f_c = ca.SX.sym("V", nb, len(outputs0)), ca.SX.sym("F", f_sp_c)
        j_c = ca.SX.sym("J", j_sp)
        accumulate = ca.Function(
            f"expm_term{kind}", [f_c, v_c, j_c], [ca.project(f_c + v_c @ j_c, f_sp_c)]
        ).map(len(members), "serial")
        v_all = ca.SX.sym("V", nb, len(outputs0) * len(members))
        x_times = ca.Function(f"expm_x_times{kind}", [x_sym, v_all], [x_sym @ v_all])
        v_mx = ca.densify(e_mx[:, [r for _, outs in members for r in outs]])
        f_mx = ca.MX(ca.DM(ca.horzcat(*[ca.DM(f_sp_c, 0)] * len(members))))
        for integral in integrals:
            j_mx = ca.horzcat(*[
                _on(integral[np.ix_(outs, chain)], k_reach[np.ix_(outs, chain)])
                for chain, outs in members
            ])  # fmt: skip
            f_mx = accumulate(f_mx, v_mx, j_mx)
            v_mx = x_times(x_h_mx, v_mx)
        blocks.append(f_mx)
        columns += [c for chain, _ in members for c in chain]
    width = f_sp.size2()
    rest = [c for c in range(width) if c not in columns]
    f_all = ca.horzcat(*blocks, ca.MX(nb, len(rest)))
    return f_all[:, [[*columns, *rest].index(c) for c in range(width)]]


def _squarings(phi_mx, f_mx, x_h: ca.SX, f_sp: ca.Sparsity, k_h, k_reach, q: int):
    """q squarings Phi <- Phi Phi, F <- Phi F + F Psi_k (module docstring) on small SX
    kernels: exp(K s) is block diagonal over the lag's independent chains (`_chains`), so
    F's columns of a chain c square alone, F_c <- Phi F_c + F_c Psi_k[c, c], one kernel
    per distinct chain pattern (one for a lag of one kind per input) called per chain and
    level; Phi's active columns P (the passive ones stay unit columns) by one
    matrix-vector kernel per column. The text is a few kernels of a chain's size, not one
    of the whole F."""
    nb = x_h.shape[0]
    active = [j for j in range(nb) if x_h[:, j].nnz() > 0]
    passive = [j for j in range(nb) if j not in active]
    p_sym = ca.SX.sym("P", nb, len(active))
    phi_sx = ca.SX(nb, nb)
    phi_sx[:, active] = p_sym
    for j in passive:
        phi_sx[j, j] = 1.0
    v = ca.SX.sym("v", nb)
    phi_times = ca.Function("expm_phi_times", [p_sym, v], [phi_sx @ v])
    f_pattern = np.asarray(ca.DM(f_sp, 1)) != 0
    kernels: dict[tuple, ca.Function] = {}
    chains = []
    for chain in _chains(k_reach):
        f_c = f_pattern[:, chain]
        if not f_c.any():
            continue  # F's columns of this chain stay structurally zero
        key = (f_c.tobytes(), f_c.shape, k_reach[np.ix_(chain, chain)].tobytes())
        if key not in kernels:
            f_in = ca.SX.sym("F", _pattern_of(f_c))
            psi_in = ca.SX.sym("Psi", _pattern_of(k_reach[np.ix_(chain, chain)]))
            out = ca.project(phi_sx @ f_in + f_in @ psi_in, f_in.sparsity())
            kernels[key] = ca.Function(
                f"expm_square_chain{len(kernels)}", [f_in, p_sym, psi_in], [out]
            )
        chains.append((chain, kernels[key], _pattern_of(f_c)))
    p_mx = ca.densify(phi_mx[:, active])
    blocks = [ca.project(f_mx[:, chain], sp) for chain, _, sp in chains]
    for level in range(q):
        psi = scipy.linalg.expm(k_h * 2.0**level)
        blocks = [
            kernel(f_c, p_mx, _on(psi[np.ix_(chain, chain)], k_reach[np.ix_(chain, chain)]))
            for (chain, kernel, _), f_c in zip(chains, blocks, strict=True)
        ]
        p_mx = ca.horzcat(*[phi_times(p_mx, p_mx[:, j]) for j in range(len(active))])
    kept = [i for chain, _, _ in chains for i in chain]
    rest = [i for i in range(f_sp.size2()) if i not in kept]
    f_out = ca.horzcat(*blocks, ca.MX(nb, len(rest)))
    f_out = f_out[:, [[*kept, *rest].index(i) for i in range(f_sp.size2())]]
    unit = ca.DM.triplet(passive, list(range(len(passive))), [1.0] * len(passive), nb, len(passive))
    order = [*active, *passive]
    phi_out = ca.horzcat(p_mx, unit)[:, [order.index(i) for i in range(nb)]]
    return ca.project(phi_out, phi_mx.sparsity()), ca.project(f_out, f_sp)
