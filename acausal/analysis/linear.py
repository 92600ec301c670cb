"""Linearisation of a compiled model at an operating point, in a given mode tuple.

    lin = linearize(cm, op=res.at(0.5), modes={"clutch1": "stuck"}, inputs=["src.tau"], outputs=["j2.w"])
    lin.A, lin.B, lin.C, lin.D, lin.state_names, lin.frozen_states, lin.modes, lin.to_statespace()

The Jacobians are exact. Every assignment of the reduced system (`ReducedSystem.rhs_items`, then the
observed assignments and the aliases) is differentiated symbolically with respect to the symbols it uses, the
discrete mode values substituted first; the partial derivatives are evaluated at the operating point and
combined by the chain rule (forward accumulation through the BLT order). Algebraic loops solved at run time
(`LinearBlock`, `NumericBlock`) contribute through the implicit function theorem,
dz/dy = -(dg/dz)^-1 dg/dy. No finite differences are taken anywhere.

The state vector of the result holds the true states only: algebraic variables never become states (unlike
the [x; z] realisation of Allain et al. 2009 used by ModelingToolkit, whose A has n_z spurious zero
eigenvalues, see shared/ANCHORS.md A.3), and states that the given modes freeze are removed (a stuck clutch
of the MSL friction formulation keeps phi_rel and w_rel as states whose derivatives vanish identically in
that mode). More generally the modes hold variables constant that need not be states (a stuck clutch closing a
loop: its w_rel is a combination of other states); with G the gradients of these variables, the linear model
lives on the invariant subspace G x = 0: as many states as G has rank are eliminated (x = T x_kept, the
frozen states themselves first, for which T is a plain selection) and A = A_full[kept] T. This removes only the
zero eigenvalues of the held motions (G A = N G with N nilpotent: d/dt w_rel = 0, d/dt phi_rel = w_rel); the
eliminated states are listed in `LinearModel.frozen_states`.
"""

from __future__ import annotations

import difflib
from dataclasses import dataclass, field, replace

import numpy as np
import symengine as se

from ..compiler.compiled import CompiledModel
from ..compiler.ir import Assign, LinearBlock
from ..compiler.symbolic import safe_diff
from ..errors import ModelError, SimulationError
from ..simulate.evaluator import RhsEvaluator, parameter_vector
from ..simulate.initial import initial_state
from ..simulate.modes import decide, settle_relations
from ..simulate.results import OperatingPoint

T = se.Symbol("t")
_TIME = "t"                      # pseudo-dependency: the expression varies with time


# -- results ------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class PhysicalMap:
    """Maps the (kept) states to the physical coordinates of the driveline components.

    Attributes
    ----------
    inertias : tuple of str
        Paths of the rigid bodies (components that declare an "inertia" parameter and "angle" and "speed"
        variables, see `acausal.lang.variables.ROLES`), in model order.
    J : ndarray
        Their moments of inertia at the operating point [kg m^2].
    angle, speed : ndarray, shape (n_inertias, n_states)
        d phi / d x and d w / d x of each inertia.
    springs : tuple of str
        Paths of the compliant elements (a "stiffness" parameter and a "deflection" variable; "damping" if
        they have one).
    c, d : ndarray
        Their stiffness [N m/rad] and damping [N m s/rad] (0 where the element has no `d`).
    strain : ndarray, shape (n_springs, n_states)
        d phi_rel / d x of each spring.
    classes : dict
        Component path -> class name.
    """

    inertias: tuple
    J: np.ndarray
    angle: np.ndarray
    speed: np.ndarray
    springs: tuple
    c: np.ndarray
    d: np.ndarray
    strain: np.ndarray
    classes: dict = field(default_factory=dict)


@dataclass(frozen=True)
class LinearModel:
    """The linearised model dx = A dx + B du, dy = C dx + D du about an operating point.

    Attributes
    ----------
    A, B, C, D : ndarray
        State-space matrices on the true states only.
    state_names, input_names, output_names : tuple of str
        Dotted names, in matrix order.
    op : OperatingPoint
        The operating point (time, every state, input values, modes, parameters) it was linearised at.
    modes : dict
        Component -> mode label used for every component with discrete modes (the mode tuple).
    frozen_states : tuple of str
        States eliminated because the modes hold them (or a combination of them) constant.
    x0, u0, y0 : ndarray
        Values of the kept states, the inputs and the outputs at the operating point.
    physical : PhysicalMap
        Inertia angles/speeds and spring deflections as linear functions of the kept states.
    name : str
        Name of the model.
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    state_names: tuple
    input_names: tuple
    output_names: tuple
    op: OperatingPoint
    modes: dict
    frozen_states: tuple
    x0: np.ndarray
    u0: np.ndarray
    y0: np.ndarray
    physical: PhysicalMap
    name: str = ""

    @property
    def n_states(self) -> int:
        return len(self.state_names)

    @property
    def mode_tuple(self) -> tuple:
        """((component, label), ...) in the order of the model's hybrid components."""
        return tuple(self.modes.items())

    def eigenvalues(self) -> np.ndarray:
        """Eigenvalues of A (the model's poles) [1/s]."""
        return np.linalg.eigvals(self.A) if self.n_states else np.zeros(0, dtype=complex)

    def to_statespace(self, sep: str = "_"):
        """A python-control `StateSpace` with the same state, input and output names.

        python-control reserves "." for signals of subsystems, so each "." of a dotted name is written as
        `sep` ("clutch1.w_rel" -> "clutch1_w_rel"); `control_names()` gives the mapping.
        """
        import control
        B = self.B if self.B.shape[1] else np.zeros((self.n_states, 0))
        C = self.C if self.C.shape[0] else np.zeros((0, self.n_states))
        m = self.control_names(sep)
        return control.ss(self.A, B, C, self.D, states=[m[n] for n in self.state_names],
                          inputs=[m[n] for n in self.input_names], outputs=[m[n] for n in self.output_names],
                          name=(self.name or "linear_model").replace(".", sep))

    def control_names(self, sep: str = "_") -> dict:
        """Dotted name -> the signal name used by `to_statespace` (dots replaced by `sep`)."""
        names = list(dict.fromkeys(self.state_names + self.input_names + self.output_names))
        out = {n: n.replace(".", sep) for n in names}
        if len(set(out.values())) != len(out):
            raise ModelError(f"Names of '{self.name}' collide once '.' is replaced by {sep!r}",
                             hint="pass another separator, e.g. to_statespace(sep='__')")
        return out

    def frequency_response(self, omega=None):
        """Frequency response from every input to every output (python-control `FrequencyResponseData`).

        Parameters
        ----------
        omega : array_like, optional
            Angular frequencies [rad/s]; by default python-control chooses them from the poles.
        """
        import control
        if not self.input_names or not self.output_names:
            raise ModelError(f"Linear model of '{self.name}' has no inputs or no outputs",
                             hint="linearize(cm, ..., inputs=[...], outputs=[...]) to get a frequency response")
        return control.frequency_response(self.to_statespace(), omega)

    def bode(self, omega=None, **kwargs):
        """Bode plot through python-control (`control.bode_plot`); returns its ControlPlot."""
        import control
        return control.bode_plot(self.frequency_response(omega), **kwargs)

    def __str__(self):
        modes = ", ".join(f"{k}={v}" for k, v in self.modes.items()) or "none"
        lines = [f"LinearModel of '{self.name}' at t = {self.op.t:g} s, modes: {modes}",
                 f"  States ({self.n_states}): {', '.join(self.state_names)}",
                 f"  Inputs ({len(self.input_names)}): {', '.join(self.input_names)}",
                 f"  Outputs ({len(self.output_names)}): {', '.join(self.output_names)}"]
        if self.frozen_states:
            lines.append(f"  Frozen by the modes ({len(self.frozen_states)}): {', '.join(self.frozen_states)}")
        return "\n".join(lines)


# -- the symbolic plan (per mode tuple, cached on the compiled model) ---------------------------------------
@dataclass
class _Plan:
    """Partial derivatives of every assignment, for one set of discrete values and active inputs."""

    steps: list                   # ("assign", var, [(sym, k)]) | ("block", vars, [[(sym, k)] per residual])
    fun: object                   # values of `args` -> values of all partials
    args: tuple                   # names of the arguments of `fun`
    deps: dict                    # name -> frozenset of the states / inputs / "t" it depends on
    frozen: tuple                 # indices of frozen states
    cyclic: tuple                 # indices of states nothing depends on (absolute angles)
    targets: frozenset            # observed names covered
    frozen_vars: tuple = ()       # variables held constant by the modes (states or not)


def _pdiff(e, s, where):
    d = safe_diff(e, s, through_sign=True)
    if d is None:
        raise ModelError(f"Cannot differentiate the equation for {where} with respect to {s}",
                         problems=[f"{where} = {e}"],
                         hint="write the non-smooth function with Piecewise (acausal.if_else) so that it has "
                              "a derivative almost everywhere")
    return d


def _items(red):
    """(kind, names, payload, observed?) over rhs items, observed items and aliases, in evaluation order."""
    out = []
    for obs, seq in ((False, red.rhs_items), (True, red.observed_items)):
        for it in seq:
            if isinstance(it, Assign):
                out.append(("assign", (it.var,), it.expr, obs))
            else:
                out.append(("block", tuple(it.vars), it, obs))
                for a in it.inner:
                    out.append(("assign", (a.var,), a.expr, obs))
    for k, e in red.aliases:
        out.append(("assign", (k,), e, True))
    return out


def _needed_items(items, targets: set) -> list:
    """Flags: which items the derivatives and the requested targets need (a backwards closure; the rhs items
    are always needed)."""
    needed = set(targets)
    flags = [False] * len(items)
    for i in range(len(items) - 1, -1, -1):
        kind, names, payload, obs = items[i]
        if not obs:
            flags[i] = True
            continue
        if set(names) & needed:
            flags[i] = True
            exprs = [payload] if kind == "assign" else list(payload.residuals) + (
                list(payload.A) + list(payload.b) if isinstance(payload, LinearBlock) else [])
            for e in exprs:
                needed |= {s.name for s in e.free_symbols}
    return flags


def _partial_steps(items, flags, sub_d, deps):
    """The chain-rule steps over the needed items and the list of partial-derivative expressions they
    index; `deps` (name -> the states / inputs / time it depends on) is filled in on the way."""
    steps, partials = [], []
    for (kind, names, payload, obs), flag in zip(items, flags):
        if not flag:
            continue
        if kind == "assign":
            var = names[0]
            e = payload.xreplace(sub_d) if sub_d else payload
            fs = e.free_symbols
            dep = set()
            for s in fs:
                dep |= {_TIME} if s == T else deps.get(s.name, frozenset())
            deps[var] = frozenset(dep)
            terms = []
            for s in fs:
                if s != T and _active(deps.get(s.name, frozenset())):
                    terms.append((s.name, len(partials)))
                    partials.append(_pdiff(e, s, var))
            steps.append(("assign", var, terms))
            continue
        it = payload
        res = [r.xreplace(sub_d) if sub_d else r for r in it.residuals]
        zset = {se.Symbol(v) for v in it.vars}
        dep = set()
        for r in res:
            for s in r.free_symbols:
                if s not in zset:
                    dep |= ({_TIME} if s == T else deps.get(s.name, frozenset()))
        for v in it.vars:
            deps[v] = frozenset(dep)
        rows = []
        for r in res:
            terms = []
            for s in r.free_symbols:
                if s in zset or (s != T and _active(deps.get(s.name, frozenset()))):
                    terms.append((s.name, len(partials)))
                    partials.append(_pdiff(r, s, ", ".join(it.vars)))
            rows.append(terms)
        steps.append(("block", tuple(it.vars), rows))
    return steps, partials


def _frozen_states(states, sder, deps, zero, fvars) -> set:
    """States frozen by the modes: derivative identically 0 in these modes (but not in general), then the
    states whose derivative depends only on frozen states (a stuck clutch's phi_rel after its w_rel)."""
    frozen = {i for i, (x, d) in enumerate(zip(states, sder)) if d in zero or x in fvars}
    changed = True
    while changed:
        changed = False
        fnames = {states[i] for i in frozen}
        for i, d in enumerate(sder):
            if i in frozen:
                continue
            dd = deps.get(d, frozenset())
            if dd and dd <= fnames:
                frozen.add(i)
                changed = True
    return frozen


def _build_plan(cm, dvals: tuple, inputs: tuple, targets: frozenset) -> _Plan:
    red = cm.reduced
    states = list(red.states)
    sub_d = {se.Symbol(n): se.Integer(int(v)) if float(v).is_integer() else se.RealDouble(float(v))
             for n, v in zip(red.discrete, dvals)}
    deps = {n: frozenset([n]) for n in states}
    for u in inputs:
        deps[u] = frozenset([u])
    for k in red.inputs:
        if k in deps:
            continue
        b = red.input_bindings.get(k)
        if b is None:
            deps[k] = frozenset([_TIME, "u:" + k])        # an external input not linearised: varies in time
        else:
            deps[k] = frozenset([_TIME]) if T in b.free_symbols else frozenset()
    items = _items(red)
    zero = _mode_frozen(red, sub_d)
    fvars = _frozen_variables(red, sub_d, zero)
    steps, partials = _partial_steps(items, _needed_items(items, set(targets) | fvars), sub_d, deps)
    sder = list(red.state_derivatives)
    frozen = _frozen_states(states, sder, deps, zero, fvars)
    used = set()
    for d in sder:
        used |= deps.get(d, frozenset())
    cyclic = tuple(i for i, s in enumerate(states) if s not in used and i not in frozen)

    args = sorted({s.name for p in partials for s in p.free_symbols})
    if partials:
        fun = se.Lambdify([se.Symbol(a) for a in args], partials, backend="lambda", cse=True) if args else \
            (lambda *_a, _v=np.array([float(p) for p in partials]): _v)
    else:
        fun = None
    fvars |= {states[i] for i in frozen}
    return _Plan(steps, fun, tuple(args), deps, tuple(sorted(frozen)), cyclic, frozenset(targets),
                 tuple(sorted(fvars)))


def _linear_homogeneous(e, v) -> bool:
    """True when e = c * v with c free of v and nonzero."""
    if e.xreplace({v: se.Integer(0)}) != 0:
        return False
    c = safe_diff(e, v)
    return c is not None and v not in c.free_symbols and c != 0


def _mode_frozen(red, sub_d) -> set:
    """Derivatives that the modes force to be identically zero through a kinematic constraint.

    A mode equation that becomes c*v = 0 with v a derivative-level variable (a stuck clutch's a_rel = 0, a
    held brake's a = 0) makes v zero; the zero is followed through two-term kinematic equations between
    derivative-level variables (a_rel = der(w_rel)). A mode equation that zeroes a torque (a free clutch's
    tau = 0) freezes nothing: the bodies it disconnects keep their rigid-body motion.
    """
    if not sub_d:
        return set()
    constants = set(red.parameters) | set(red.dependent_parameters) | set(red.discrete)
    mode_syms = set(sub_d)
    singles, pairs = [], []
    for _, r in red.equations:
        fs = r.free_symbols
        if T in fs:
            continue
        is_mode = bool(fs & mode_syms)
        e = r.xreplace(sub_d) if is_mode else r
        syms = [x for x in e.free_symbols if x.name not in constants]
        if is_mode and len(syms) == 1 and _linear_homogeneous(e, syms[0]):
            singles.append(syms[0].name)
        elif len(syms) == 2:
            pairs.append((e, syms))
    kin_pairs = []
    deriv_like = set()
    for e, (x, y) in pairs:
        if x.name.startswith("der(") or y.name.startswith("der("):
            if _linear_homogeneous(e.xreplace({y: se.Integer(0)}), x) and \
                    _linear_homogeneous(e.xreplace({x: se.Integer(0)}), y):
                kin_pairs.append((x.name, y.name))
                deriv_like |= {x.name, y.name}
    deriv_like = {n for n in deriv_like}
    zero = {n for n in singles if n in deriv_like or n.startswith("der(")}
    changed = True
    while changed:
        changed = False
        for x, y in kin_pairs:
            if (x in zero) != (y in zero):
                zero |= {x, y}
                changed = True
    return zero


def _frozen_variables(red, sub_d, zero) -> set:
    """Variables the modes hold constant: X with der(X) identically zero, then Y with der(Y) = c * X of them
    (a stuck clutch's w_rel, then its phi_rel), whether or not they are states."""
    if not zero:
        return set()
    constants = set(red.parameters) | set(red.dependent_parameters) | set(red.discrete)
    out = {n[4:-1] for n in zero if n.startswith("der(") and n.endswith(")")}
    links = []
    for _, r in red.equations:
        fs = [x for x in r.free_symbols if x.name not in constants]
        if len(fs) != 2 or T in r.free_symbols:
            continue
        a, b = fs
        for d, v in ((a, b), (b, a)):
            if d.name.startswith("der(") and not v.name.startswith("der(") and \
                    _linear_homogeneous(r.xreplace({v: se.Integer(0)}), d) and \
                    _linear_homogeneous(r.xreplace({d: se.Integer(0)}), v):
                links.append((d.name[4:-1], v.name))
    changed = True
    while changed:
        changed = False
        for y, x in links:
            if x in out and y not in out:
                out.add(y)
                changed = True
    return out


def _constraint_basis(G, n, prefer=()):
    """States to eliminate and T (n x n_kept) with x = T x_kept on {x : G x = 0}.

    Column-pivoted QR of G picks the eliminated states, preferring those listed in `prefer` (frozen states
    themselves, whose rows of G are unit vectors, so then T is a plain selection), then later states."""
    from scipy.linalg import qr
    if G.size == 0 or not np.any(G):
        return list(range(n)), [], np.eye(n)
    sv = np.linalg.svd(G, compute_uv=False)
    r = int(np.sum(sv > 1e-9 * sv[0]))
    w = 1.0 + 1e-3 * np.arange(n) / max(n, 1)      # ties: eliminate the later state (keeps phi/w pairs)
    w[list(prefer)] *= 10.0
    _, _, piv = qr(G * w[None, :], pivoting=True, mode="economic")
    elim = sorted(int(i) for i in piv[:r])
    keep = [i for i in range(n) if i not in set(elim)]
    T = np.zeros((n, len(keep)))
    T[keep, np.arange(len(keep))] = 1.0
    if keep:
        sol, *_ = np.linalg.lstsq(G[:, elim], -G[:, keep], rcond=None)
        T[elim] = sol
    return keep, elim, T


def _active(dep) -> bool:
    """True when a dependency set contains a state or a linearised input (not only time)."""
    return any(d != _TIME and not d.startswith("u:") for d in dep)


def _plan(cm, dvals, inputs, targets):
    cache = cm._memo
    key = ("plan", tuple(float(v) for v in dvals), tuple(inputs))
    plan = cache.get(key)
    if plan is None or not targets <= plan.targets:
        plan = _build_plan(cm, dvals, tuple(inputs), frozenset(targets) | (plan.targets if plan else frozenset()))
        cache[key] = plan
    return plan


# -- numeric values at the operating point ----------------------------------------------------------------
def _work_vector(cm, op: OperatingPoint):
    num = cm.numeric
    W = np.zeros(num.n_slots)
    xs, us, ps, ds, zs = num.slices()
    W[0] = W[1] = op.t
    W[xs] = [op.states[n] for n in num.state_names]
    W[us] = [op.inputs.get(n, 0.0) for n in num.input_names]
    W[ps] = [op.params[n] for n in num.param_names]
    dstart = dict(zip(cm.reduced.discrete, cm.reduced.discrete_start))
    W[ds] = [op.discrete.get(n, dstart.get(n, 0.0)) for n in num.discrete_names]
    num.prepare(W)
    settle_relations(cm.numeric, W)
    return W


def _values(cm, W) -> dict:
    """Every variable's value at the work vector W (numeric blocks already solved in W)."""
    num = cm.numeric
    Wm = W[:, None].copy()
    _, _, _, _, zs = num.slices()

    def blocks(vars_):
        return [Wm[zs][num.z_names.index(v)] for v in vars_]
    obs = num.observed_function()(Wm, blocks)
    return {k: float(np.ravel(v)[0]) for k, v in obs.items()}


# -- operating points ----------------------------------------------------------------------------------------
def _hybrid_index(cm):
    return {h.component: h for h in cm.reduced.hybrid}


def _apply_modes(cm, discrete: dict, modes: dict | None):
    if not modes:
        return discrete
    hy = _hybrid_index(cm)
    problems = []
    out = dict(discrete)
    for comp, label in modes.items():
        h = hy.get(comp)
        if h is None:
            close = difflib.get_close_matches(str(comp), list(hy), n=3)
            problems.append(f"{comp} has no discrete modes" + (f" (did you mean {', '.join(close)}?)" if close else
                                                                f" (components with modes: {', '.join(hy) or 'none'})"))
        elif label not in h.labels:
            problems.append(f"{comp}: mode {label!r} is not one of {', '.join(h.labels)}")
        else:
            out[h.mode_var] = float(h.labels.index(label))
    if problems:
        raise ModelError(f"Invalid modes for model '{cm.name}'", problems=problems,
                         hint="pass modes={component: label}, e.g. modes={'clutch1': 'stuck'}")
    return out


def _modes_of(cm, discrete: dict) -> dict:
    out = {}
    for h in cm.reduced.hybrid:
        v = discrete.get(h.mode_var)
        if v is None:
            continue
        out[h.component] = h.labels[int(round(v))]
    return out


def _decide_initial(cm, op: OperatingPoint, fixed: set) -> OperatingPoint:
    """Modes of the components not fixed by the caller, decided from the point as at a simulation start."""
    hybrid = [h for h in cm.reduced.hybrid if h.component not in fixed]
    if not hybrid:
        return op
    num = cm.numeric
    names = list(num.discrete_names)
    offsets, k = {}, 0
    for h in cm.reduced.hybrid:
        offsets[h.component] = k
        k += len(h.guard_expressions())
    W = _work_vector(cm, op)
    _, _, _, ds, _ = num.slices()
    d = W[ds].copy()
    initial = True
    for _ in range(20):
        W[ds] = d
        out = settle_relations(cm.numeric, W)
        guards = out[num.n_states:]
        new_d = d.copy()
        for h in hybrid:
            off = offsets[h.component]
            vals = guards[off:off + len(h.guard_expressions())]
            decide(h, op.t, vals, d, new_d, initial, names, None)
        initial = False
        if np.array_equal(new_d, d):
            break
        d = new_d
    disc = dict(op.discrete)
    disc.update({n: float(v) for n, v in zip(names, d) if n in cm.reduced.discrete})
    return replace(op, discrete=disc, modes=_modes_of(cm, disc))


def _as_operating_point(cm, op, *, t=None, params=None, u0=None, modes=None) -> OperatingPoint:
    """Complete an operating point: every state, external input, parameter and discrete value."""
    red, num = cm.reduced, cm.numeric
    if isinstance(op, OperatingPoint):
        pvec = parameter_vector(cm, {**{k: v for k, v in op.params.items() if k in red.parameters},
                                     **(params or {})})
        missing = [s for s in red.states if s not in op.states]
        if missing:
            raise ModelError(f"Operating point lacks {len(missing)} state(s) of model '{cm.name}'",
                             problems=missing[:10], hint="take the point from res.at(t) of this model")
        states = {s: float(op.states[s]) for s in red.states}
        inputs = dict(op.inputs)
        inputs.update(u0 or {})
        disc = dict(zip(red.discrete, red.discrete_start))
        disc.update(op.discrete)
        tt = op.t if t is None else float(t)
        base = OperatingPoint(tt, states, inputs, _modes_of(cm, disc), dict(zip(red.parameters, pvec)), disc)
        base = replace(base, discrete=_apply_modes(cm, disc, modes))
        return replace(base, modes=_modes_of(cm, base.discrete))
    if op is not None and not isinstance(op, dict):
        raise TypeError(f"op must be an OperatingPoint (res.at(t)), a dict of values or None, got "
                        f"{type(op).__name__}")
    tt = 0.0 if t is None else float(t)
    pvec = parameter_vector(cm, params)
    problems = [f"external input {k} needs a value: u0={{{k!r}: ...}}" for k in num.input_names
                if k not in (u0 or {})]
    if problems:
        raise ModelError(f"Operating point of model '{cm.name}'", problems=problems)
    inputs = {k: float(u0[k]) for k in num.input_names}
    disc = dict(zip(red.discrete, red.discrete_start))
    disc = _apply_modes(cm, disc, modes)
    d = np.array([disc.get(n, 0.0) for n in num.discrete_names], dtype=float)
    fns = {k: (lambda c: (lambda _t: c))(v) for k, v in inputs.items()}
    ev = RhsEvaluator(cm, pvec, fns, d)
    ev.W[1] = tt
    x = initial_state(cm, ev, dict(op or {}), tt)
    base = OperatingPoint(tt, dict(zip(red.states, map(float, x))), inputs, _modes_of(cm, disc),
                          dict(zip(red.parameters, pvec)), disc)
    return _decide_initial(cm, base, set(modes or {}))


# -- linearize --------------------------------------------------------------------------------------------
def _physical_names(cm):
    """The rigid bodies and compliant elements, from the roles their components declare (see
    `acausal.lang.variables.ROLES`): [(path, inertia, angle, speed)] and [(path, stiffness, damping or None,
    deflection)], as dotted names, in model order."""
    known = _known_names(cm)
    values = set(cm.reduced.parameters) | set(cm.reduced.dependent_parameters)
    roles: dict = {}
    for name, info in cm.flat.parameters.items():
        role = getattr(info.decl, "role", None)
        if role is not None and name in values:
            roles.setdefault(info.component, {}).setdefault(role, name)
    for name, info in cm.flat.variables.items():
        if info.role is not None and name in known:
            roles.setdefault(info.component, {}).setdefault(info.role, name)
    inertias, springs = [], []
    for path in cm.flat.components:
        r = roles.get(path, {})
        if {"inertia", "angle", "speed"} <= set(r):
            inertias.append((path, r["inertia"], r["angle"], r["speed"]))
        if {"stiffness", "deflection"} <= set(r):
            springs.append((path, r["stiffness"], r.get("damping"), r["deflection"]))
    return inertias, springs


def _known_names(cm) -> set:
    key = ("known",)
    k = cm._memo.get(key)
    if k is None:
        red = cm.reduced
        k = set(red.states) | set(red.inputs) | {n for n, _ in red.aliases}
        for seq in (red.rhs_items, red.observed_items):
            for it in seq:
                if isinstance(it, Assign):
                    k.add(it.var)
                else:
                    k |= set(it.vars) | {a.var for a in it.inner}
        cm._memo[key] = k
    return k


def _check_inputs(cm, inputs) -> tuple:
    red = cm.reduced
    inputs = tuple(inputs)
    problems = []
    diffed = _differentiated_inputs(cm)
    for u in inputs:
        if u not in red.inputs:
            close = difflib.get_close_matches(u, list(red.inputs), n=3)
            problems.append(f"{u} is not an input of model '{cm.name}'"
                            + (f" (did you mean {', '.join(close)}?)" if close else
                               f" (inputs: {', '.join(red.inputs) or 'none'})"))
        elif u in diffed:
            problems.append(f"{u} is differentiated by index reduction (in {diffed[u]}); B would need columns for "
                            "its derivatives")
    if len(set(inputs)) != len(inputs):
        problems.append("an input is listed twice")
    if problems:
        raise ModelError(f"Invalid inputs for linearize of model '{cm.name}'", problems=problems,
                         hint="inputs are bound inputs (Torque('src', tau=...)) or external ones declared with "
                              "compile_model(m, inputs=[...]); a signal connected to a block output is not an input")
    return inputs


def _differentiated_inputs(cm) -> dict:
    key = ("diffed_inputs",)
    out = cm._memo.get(key)
    if out is None:
        out = {}
        names = {se.Symbol(k): k for k in cm.reduced.inputs}
        eqs = cm.flat_aliased.equations
        for src, k in cm.structure.equations:
            if k > 0:
                for s in eqs[src].residual.free_symbols & set(names):
                    out.setdefault(names[s], eqs[src].origin)
        cm._memo[key] = out
    return out


def _check_outputs(cm, outputs) -> tuple:
    outputs = tuple(outputs)
    known = _known_names(cm)
    problems = []
    for y in outputs:
        if y not in known:
            close = difflib.get_close_matches(y, sorted(known), n=3)
            problems.append(f"{y} is not a variable of model '{cm.name}'"
                            + (f" (did you mean {', '.join(close)}?)" if close else ""))
    if problems:
        raise ModelError(f"Invalid outputs for linearize of model '{cm.name}'", problems=problems)
    return outputs


def _gradients(plan, values, index, n, wanted):
    """Forward accumulation of d(name)/d(x, u) over the plan's steps."""
    P = np.asarray(plan.fun(np.array([values[a] for a in plan.args], dtype=float)), dtype=float).ravel() \
        if plan.fun is not None else np.zeros(0)
    grad = {}
    for name, j in index.items():
        g = np.zeros(n)
        g[j] = 1.0
        grad[name] = g
    for step in plan.steps:
        if step[0] == "assign":
            _, var, terms = step
            g = None
            for s, k in terms:
                gs = grad.get(s)
                if gs is None or P[k] == 0.0:
                    continue
                g = P[k] * gs if g is None else g + P[k] * gs
            if g is not None:
                grad[var] = g
        else:
            _, vars_, rows = step
            kz = len(vars_)
            zpos = {v: i for i, v in enumerate(vars_)}
            Rz = np.zeros((kz, kz))
            Ry = np.zeros((kz, n))
            for i, terms in enumerate(rows):
                for s, k in terms:
                    if s in zpos:
                        Rz[i, zpos[s]] += P[k]
                    else:
                        gs = grad.get(s)
                        if gs is not None:
                            Ry[i] += P[k] * gs
            if not np.any(Ry):
                continue
            try:
                G = -np.linalg.solve(Rz, Ry)
            except np.linalg.LinAlgError:
                raise SimulationError(f"Singular algebraic loop for {', '.join(vars_)} at the operating point",
                                      hint="the implicit function theorem needs a regular loop Jacobian; check "
                                           "the modes") from None
            for i, v in enumerate(vars_):
                grad[v] = G[i]
    zero = np.zeros(n)
    return {w: grad.get(w, zero) for w in wanted}


def linearize(cm, op=None, *, modes=None, inputs=(), outputs=(), t=None, params=None, u0=None) -> LinearModel:
    """Linearise a compiled model at an operating point, in a given mode tuple.

    Parameters
    ----------
    cm : CompiledModel
    op : OperatingPoint, dict or None
        `res.at(t)` of a simulation, a point from `find_operating_point`, a dict of values by dotted name
        (states directly; other variables fix the states through the model's equations, as `x0` of
        `simulate`), or None for the start values.
    modes : dict, optional
        Component -> mode label, overriding the point's modes (e.g. {"clutch1": "stuck"}). Modes not given are
        taken from `op`, or decided from the point as at the start of a simulation.
    inputs : sequence of str
        Inputs that become the columns of B: bound inputs (`Torque("src", tau=...)`, differentiated at their
        value) or external ones (`compile_model(m, inputs=[...])`).
    outputs : sequence of str
        Any variables (states, algebraic or observed ones) that become the rows of C.
    t : float, optional
        Time of the point (default: `op.t`, or 0).
    params : dict, optional
        Parameter overrides by dotted name.
    u0 : dict, optional
        Values of external inputs at the point (default: `op.inputs`).

    Returns
    -------
    LinearModel
        `A, B, C, D` on the true states, `state_names`, `input_names`, `output_names`, `op`, `modes`,
        `frozen_states`, `physical`.

    Notes
    -----
    The method is the implicit-function-theorem linearisation of Allain et al. (2009), "Linear analysis
    approach for Modelica models", Proc. 7th Modelica Conference, restricted to the states: A = f_x + f_z G
    with G = -g_z^-1 g_x, computed item by item through the BLT order.
    """
    if not isinstance(cm, CompiledModel):
        raise TypeError(f"linearize() expects a CompiledModel (acausal.compile_model(model)), got "
                        f"{type(cm).__name__}")
    red = cm.reduced
    inputs = _check_inputs(cm, inputs)
    outputs = _check_outputs(cm, outputs)
    op = _as_operating_point(cm, op, t=t, params=params, u0=u0, modes=modes)
    inertias, springs = _physical_names(cm)
    phys = [b[2] for b in inertias] + [b[3] for b in inertias] + [e[3] for e in springs]
    dvals = tuple(op.discrete.get(n, v) for n, v in zip(red.discrete, red.discrete_start))
    plan = _plan(cm, dvals, inputs, frozenset(outputs) | frozenset(phys))
    W = _work_vector(cm, op)
    values = _values(cm, W)
    nx, nu = len(red.states), len(inputs)
    index = {s: i for i, s in enumerate(red.states)}
    index.update({u: nx + j for j, u in enumerate(inputs)})
    wanted = list(red.state_derivatives) + list(outputs) + phys + list(plan.frozen_vars)
    grads = _gradients(plan, values, index, nx + nu, wanted)
    F = np.array([grads[d] for d in red.state_derivatives]).reshape(nx, nx + nu)
    G = np.array([grads[v][:nx] for v in plan.frozen_vars]).reshape(len(plan.frozen_vars), nx)
    keep, elim, Tm = _constraint_basis(G, nx, plan.frozen)
    A = F[keep, :nx] @ Tm
    B = F[keep, nx:]
    Y = np.array([grads[y] for y in outputs]).reshape(len(outputs), nx + nu)
    C = Y[:, :nx] @ Tm
    D = Y[:, nx:]

    def rows(names):
        return np.array([grads[n][:nx] for n in names]).reshape(len(names), nx) @ Tm
    pm = PhysicalMap(tuple(b[0] for b in inertias), np.array([values[b[1]] for b in inertias]),
                     rows([b[2] for b in inertias]), rows([b[3] for b in inertias]),
                     tuple(e[0] for e in springs), np.array([values[e[1]] for e in springs]),
                     np.array([values.get(e[2], 0.0) if e[2] else 0.0 for e in springs]),
                     rows([e[3] for e in springs]), dict(cm.flat.components))
    inputs_vals = dict(op.inputs)
    for u in inputs:
        inputs_vals[u] = values.get(u, inputs_vals.get(u, 0.0))
    op = replace(op, inputs=inputs_vals)
    return LinearModel(A, B, C, D, tuple(red.states[i] for i in keep), inputs, outputs, op, dict(op.modes),
                       tuple(red.states[i] for i in elim),
                       np.array([op.states[red.states[i]] for i in keep]),
                       np.array([values.get(u, 0.0) for u in inputs]), np.array([values[y] for y in outputs]),
                       pm, cm.name)


# -- steady states ---------------------------------------------------------------------------------------------
def find_operating_point(cm, x0=None, *, inputs=None, params=None, modes=None, t=0.0, tol=1e-9,
                         max_iter=200) -> OperatingPoint:
    """A steady state: every state derivative zero, except for cyclic coordinates.

    Cyclic coordinates are states on which nothing depends (the absolute angle of a driveline turning at
    constant speed); they keep their `x0` value. States frozen by the modes (a stuck clutch's phi_rel and
    w_rel) keep theirs too. The other states are found by `scipy.optimize.root` with the exact Jacobian of
    `linearize`.

    Parameters
    ----------
    cm : CompiledModel
    x0 : dict, optional
        Starting guess by dotted name (as `simulate`'s `x0`).
    inputs : dict, optional
        Values of external inputs.
    params : dict, optional
        Parameter overrides.
    modes : dict, optional
        Component -> mode label (otherwise decided from the starting guess).
    t : float
        Time of the point (bound inputs are evaluated at it).
    tol : float
        Tolerance on the derivatives, relative to the state nominal values.

    Returns
    -------
    OperatingPoint

    Raises
    ------
    SimulationError
        When no steady state is found (for example a driving torque with nothing to balance it).
    """
    from scipy.optimize import root
    red, num = cm.reduced, cm.numeric
    op = _as_operating_point(cm, dict(x0 or {}), t=t, params=params, u0=inputs, modes=modes)
    dvals = tuple(op.discrete.get(n, v) for n, v in zip(red.discrete, red.discrete_start))
    plan = _plan(cm, dvals, (), frozenset())
    x0 = np.array([op.states[s] for s in red.states])
    nx = len(x0)
    index = {s: i for i, s in enumerate(red.states)}
    modes_used = dict(op.modes)

    def jacobians(xx):
        W = _work_vector(cm, replace(op, states=dict(zip(red.states, map(float, xx)))))
        g = _gradients(plan, _values(cm, W), index, nx, list(red.state_derivatives) + list(plan.frozen_vars))
        F = np.array([g[d] for d in red.state_derivatives]).reshape(nx, nx)
        G = np.array([g[v] for v in plan.frozen_vars]).reshape(len(plan.frozen_vars), nx)
        return F, G

    # the states held by the modes stay on their constraint: x = x0 + T (x_kept - x0_kept)
    _, G0 = jacobians(x0)
    keep, _, Tm = _constraint_basis(G0, nx, plan.frozen)
    cols = [c for c, i in enumerate(keep) if i not in set(plan.cyclic)]
    unknown = [keep[c] for c in cols]
    Tu = Tm[:, cols]

    def state(xu):
        return x0 + Tu @ (xu - x0[unknown])

    def fun(xu):
        W = _work_vector(cm, replace(op, states=dict(zip(red.states, map(float, state(xu))))))
        return num.evaluate(W)[:nx][unknown]

    def jac(xu):
        F, _ = jacobians(state(xu))
        return F[unknown] @ Tu

    x = x0.copy()
    if unknown:
        sol = root(fun, x0[unknown], jac=jac, method="hybr", options={"maxfev": max_iter * (len(unknown) + 1)})
        r = fun(sol.x)
        scale = np.asarray(red.state_nominal, dtype=float)[unknown]
        if not np.all(np.abs(r) <= tol * np.maximum(1.0, np.abs(sol.x) / np.maximum(scale, 1e-300)) + tol):
            worst = int(np.argmax(np.abs(r)))
            raise SimulationError(
                f"No steady state found for model '{cm.name}' (modes: "
                f"{', '.join(f'{k}={v}' for k, v in modes_used.items()) or 'none'}): "
                f"der({red.states[unknown[worst]]}) = {r[worst]:.3g} after {sol.nfev} evaluations",
                hint="a steady state needs a load that balances the driving torques (e.g. a road load or a "
                     "damper to ground); check the inputs and the modes", t=float(t))
        x = state(sol.x)
    return replace(op, states=dict(zip(red.states, map(float, x))))


__all__ = ["LinearModel", "PhysicalMap", "linearize", "find_operating_point"]
