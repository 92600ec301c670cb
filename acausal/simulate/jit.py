"""Compiled RK45 segments: the event loop's continuous segments with the step loop, the guard sampling and
the root finding in machine code.

The default method, RK45, integrates each segment between events with `segment.solve_segment` (Python
arithmetic, numpy per step). Where this module applies, `JitSegments` does the same work in a numba kernel
(`acausal.simulate._jit_kernels`) that calls the model's own LLVM functions (the right-hand side with its
guards and relations, the matrices of the torn linear loops, the residuals and Jacobians of the nonlinear
ones) through their addresses: the same
formulas, step-size control, inner guard samples, Brent root finding and report just past a crossing, so
the same steps, events and modes, up to the round-off of a different summation order. The event loop
(mode decisions, event iteration, restarts) stays in Python: a segment is one call of the kernel.

It applies to models whose functions symengine compiled to LLVM (the default backend) and that have no
external inputs (Python functions of time); `applicability` names what stops it. Otherwise, and for a
segment where a loop's matrix turns singular or a nonlinear loop's Newton iteration fails (the Python path
then decides: minimum-norm split, another mode or an error), the Python segment integrator runs.
`ACAUSAL_JIT=0` switches it off.

The kernels are compiled once per installation (a few seconds) and cached on disk; nothing is compiled per
model. `kernel_evaluator` gives the same evaluation (torn loops, then the final function) for single calls
from Python: the implicit methods' right-hand side on models with torn loops.
"""

from __future__ import annotations

import ctypes
import math
import os

import numpy as np

from ..compiler.backends import compiled_function
from ..compiler.jacobian import StageJacobian
from ..compiler.stages import LinearStage
from .memo import ProcessLocal as _ProcessLocal
from .segment import SegmentResult, solve_segment, stalled

_KERNELS = None
_BDF_KERNELS = None
#: method="BDF" runs the compiled segments up to this many states: their Newton matrix is a dense array
#: (updates and solves over its nonzeros, but scans and storage n x n). Above it the Python BDF's band or
#: sparse LU is faster (`python benchmarks/jit_segments.py --bdf-size`: the chain of B1 at 200 and 400
#: states).
BDF_MAX_STATES = 250
#: output rows kept per model between runs (`JitSegments._outputs`), at most this many bytes
POOL_BYTES = 32 << 20


def _kernels():
    global _KERNELS
    if _KERNELS is None:
        from . import _jit_kernels
        _KERNELS = _jit_kernels
    return _KERNELS


def _bdf_kernels():
    global _BDF_KERNELS
    if _BDF_KERNELS is None:
        from . import _jit_bdf
        _BDF_KERNELS = _jit_bdf
    return _BDF_KERNELS


def _is_bdf(method) -> bool:
    return method == "BDF" or method is _bdf_class()


_BDF_CLASS = None


def _bdf_class():
    global _BDF_CLASS
    if _BDF_CLASS is None:
        from .bdf import BDF
        _BDF_CLASS = BDF
    return _BDF_CLASS


def numba_available() -> bool:
    try:
        import numba  # noqa: F401
    except ImportError:
        return False
    return True


def _is_llvm(f) -> bool:
    return type(f).__name__ == "LLVMDouble" and hasattr(f, "as_ctypes")


def applicability(cm) -> str | None:
    """None if the compiled segments can integrate `cm`, else the reason they cannot."""
    if os.environ.get("ACAUSAL_JIT", "1") == "0":
        return "switched off (ACAUSAL_JIT=0)"
    num = cm.numeric
    if num.input_names:
        return "the model has external inputs (Python functions of time)"
    if not _is_llvm(num.final):
        return f"the model's functions are not LLVM-compiled (backend {num.backend!r})"
    for s in num.stages:
        if isinstance(s, LinearStage):
            if not _is_llvm(s.Ab):
                return f"a run-time linear block not LLVM-compiled ({', '.join(s.names)})"
        elif not (_is_llvm(getattr(s, "residual", None))
                  and (s.jacobian is None or _is_llvm(s.jacobian))):
            return f"a run-time Newton block not LLVM-compiled ({', '.join(s.names)})"
    if not numba_available():
        return "numba is not installed (pip install numba)"
    return None


def _address(f):
    cfun, user = f.as_ctypes()
    return ctypes.cast(cfun, ctypes.c_void_p).value, user.value or 0


def _model_arrays(cm):
    """(fin, st, st_k, st_off, st_slots, keep): the kernel's description of the model's functions (keep: the
    compiled functions whose addresses these are; they must outlive every call). Memoised on the compiled
    model for this process (addresses do not travel: a sweep worker's unpickled model makes its own)."""
    memo = cm._memo.get("kernel_arrays")
    if memo is None:
        memo = cm._memo["kernel_arrays"] = _ProcessLocal()
    got = memo.get("arrays")
    if got is None:
        got = memo["arrays"] = _build_model_arrays(cm)
    return got


def _build_model_arrays(cm):
    num = cm.numeric
    K = _kernels()
    keep = [num.final]
    rows = []
    for s in num.stages:
        if isinstance(s, LinearStage):
            keep.append(s.Ab)
            rows.append([*_address(s.Ab), 0, 0, K.STAGE_LINEAR])
        elif s.jacobian is None:
            keep.append(s.residual)
            rows.append([*_address(s.residual), 0, 0, K.STAGE_NEWTON_FD])
        else:
            keep += [s.residual, s.jacobian]
            rows.append([*_address(s.residual), *_address(s.jacobian), K.STAGE_NEWTON])
    fp, fu = _address(num.final)
    n_out = num.n_states + num.n_guards + num.n_relations
    ks = [len(s.slots) for s in num.stages]
    buf = max([k * k + (k if isinstance(s, LinearStage) else 3 * k) for k, s in zip(ks, num.stages)], default=1)
    fin = np.array([fp, fu, n_out, buf], dtype=np.int64)
    st = np.array(rows, dtype=np.int64).reshape(-1, 5)
    st_k = np.array(ks, dtype=np.int64)
    st_off = np.cumsum([0] + ks[:-1]).astype(np.int64) if ks else np.zeros(0, dtype=np.int64)
    st_slots = (np.concatenate([np.asarray(s.slots, dtype=np.int64) for s in num.stages])
                if ks else np.zeros(0, dtype=np.int64))
    return fin, st, st_k, st_off, st_slots, keep


def kernel_evaluator(cm, W):
    """full(t, x) -> [x' | guards | relations] (a buffer, overwritten by the next call) with the run-time linear
    stages and the final function in one machine-code call on the work vector W, or None where a stage's
    matrix is singular (the caller then runs the Python stages, which decide). For the implicit methods' and
    the event loop's single evaluations of models with torn loops."""
    K = _kernels()
    fin, st, st_k, st_off, st_slots, keep = _model_arrays(cm)
    buf, out = np.zeros(int(fin[3])), np.zeros(int(fin[2]))
    evaluate = K.evaluate

    def full(t, x):
        x = np.ascontiguousarray(x, dtype=float)
        return out if evaluate(float(t), x, W, fin, st, st_k, st_off, st_slots, buf, out) else None
    full.keep = keep
    return full


def _pack_stage_jacobian(sj_fun):
    """(number of partial derivatives, int64 array) describing a `StageJacobian` for `_jit_bdf._stage_jacobian`:
    [n_blocks, n_z, fx offset, fx length, per block (z rows offset, m, Gz offset, Gz length, Gx offset, Gx
    length, Gzz offset, Gzz length), fz offset, fz length, data...]; a (positions, indices) pair of length L at
    offset o is positions at o..o+L-1, then indices at o+L..o+2L-1."""
    nb = len(sj_fun.blocks)
    head = 4 + 8 * nb + 2
    data: list = []

    def put(arr):
        o = head + len(data)
        data.extend(int(a) for a in arr)
        return o

    def pair(pq):
        pos, idx = (np.asarray(a, dtype=np.int64) for a in pq)
        return put(np.concatenate([pos, idx])), len(pos)

    hdr = [nb, sj_fun.n_z]
    fx = pair(sj_fun.fx)
    hdr += list(fx)
    for zr, m, gz, gx, gzz in sj_fun.blocks:
        hdr += [put(zr), m] + list(pair(gz)) + list(pair(gx)) + list(pair(gzz))
    hdr += list(pair(sj_fun.fz))
    n_parts = max([int(np.max(q[1])) + 1 for q in [sj_fun.fx, sj_fun.fz] + [b[k] for b in sj_fun.blocks
                                                                             for k in (2, 3, 4)] if len(q[1])],
                  default=0)
    return max(n_parts, 1), np.array(hdr + data, dtype=np.int64)


def _guard_arrays(guards):
    """(slots, start offsets, values at exactly 0, directions) of the guards: the event loop's own arrays
    (`events._GuardSet.arrays`) or read from guard objects with `slot`, `v0`, `zero`, `direction`."""
    if isinstance(guards, tuple):
        return guards
    return (np.array([g.slot for g in guards], dtype=np.int64), np.array([g.v0 for g in guards], dtype=float),
            np.array([g.zero for g in guards], dtype=float), np.array([g.direction for g in guards], dtype=float))


def _segment_arrays(y0, atol, guards, t_eval, memo=None):
    """The kernels' inputs of one segment: the state, atol per state, the guards' slots, start offsets,
    values at exactly 0 and directions (`_guard_arrays`), and the output times (empty: every step).
    `memo` (a list, or None): the last atol given and its array, reused while the same object comes (a run
    passes one atol to all its segments; the kernels only read it)."""
    y = np.array(y0, dtype=float)
    if memo and memo[0] is atol and memo[1].size == y.size:
        atol = memo[1]
    else:
        given = atol
        atol = np.asarray(atol, dtype=float)
        atol = np.full(y.size, float(atol)) if atol.ndim == 0 else np.ascontiguousarray(
            np.broadcast_to(atol, (y.size,)))
        if memo is not None:
            memo[:] = [given, atol]
    gk, gv0, gz, gdir = _guard_arrays(guards)
    te = _NO_OUTPUT if t_eval is None else np.ascontiguousarray(t_eval, dtype=float)
    return y, atol, gk, gv0, gz, gdir, te


_NO_OUTPUT = np.zeros(0)
_NO_TOGGLES = (np.zeros(0, dtype=np.int64),)      # a call that made no toggle (the event loop reads its rows)


def _capacity(t0, t1, max_step) -> int:
    """Output rows a kernel call starts with when it records every step: twice the steps the step limit alone
    would cut the segment into (accuracy often makes steps shorter than the limit for part of the way; a
    kernel whose rows run out returns, and is called again with more: `JitSegments._after_full`), at least
    512, at most 65536; a call that takes a buffer of the model's last run may start with more
    (`JitSegments._outputs`)."""
    span = abs(float(t1) - float(t0))
    if not (max_step > 0 and math.isfinite(max_step)) or span == 0.0:
        return 512
    return int(min(max(512.0, 2.0 * span / float(max_step) + 2.0), 65536.0))


class JitSegments:
    """A `solve_segment` stand-in bound to one model evaluator (`RhsEvaluator`): same arguments, same result
    fields. It runs the kernel when every terminal event is a guard of the event loop (with `slot`, `v0`,
    `zero`, `direction`) and the other event functions only count steps (they have `calls`, incremented per
    call); otherwise `solve_segment`.

    `stats` counts the segments run in the kernel and on the Python path."""

    def __init__(self, cm, ev, integrate=None):
        self.cm = cm
        self.ev = ev
        self._integrate = integrate     # the Python path of the other methods (events.integrate)
        # the addresses live as long as _keep
        self.fin, self.st, self.st_k, self.st_off, self.st_slots, self._keep = _model_arrays(cm)
        self.stats = {"kernel": 0, "python": 0, "samples": 0}
        self._jac = None                # the BDF kernel's Jacobian description, on first use
        self._tog_buffers = {}          # the toggling kernels' record arrays (`_toggle_arrays`)
        self._carries = {}              # the RK45 kernel's carry arrays (`_carry`)
        self._atol = []                 # the last atol and its array (`_segment_arrays`)
        # output rows: the kernel calls of the last finished run of this model in this process left theirs
        # (`release`); taken out of the memo, so that a run in another thread makes its own
        self._pool = cm._memo["kernel_arrays"].pop("outputs", None) or []
        self._used = []
        self._pooled = 0                # bytes of this run's buffers kept for the next (`_done`)
        # time stops at which a kernel call passing stops ended, in this model's earlier runs in this
        # process (`HybridRunner._later_stops`)
        self.refused = cm._memo["kernel_arrays"].setdefault("refused_stops", set())

    def __call__(self, fun, t_span, y0, method="RK45", *, rtol=1e-3, atol=1e-6, max_step=np.inf, events=None,
                 t_eval=None, sample_guards=False, **options):
        arrays = getattr(events, "arrays", None)
        if arrays is not None:                 # the event loop's guards (events._GuardSet), then the others
            guards, others, n_guards = arrays, events.others, events.n_terminal
        else:
            events = list(events or ())
            guards = [g for g in events if getattr(g, "terminal", False)]
            others = [g for g in events if not getattr(g, "terminal", False)]
            n_guards = len(guards)
        bdf = _is_bdf(method)
        if ((method != "RK45" and not bdf) or (n_guards and not sample_guards)
                or (bdf and set(options) - {"jac_pattern", "jac_values"})
                or (arrays is None and not all(hasattr(g, "slot") for g in guards))
                or not all(hasattr(g, "calls") for g in others)):      # step counters (events._StepCounter)
            return self._python(fun, t_span, y0, method, rtol, atol, max_step, events, t_eval, sample_guards,
                                options)
        toggle = getattr(events, "toggle", None) if arrays is not None else None
        self._stall = None                       # why a segment was given up as stalled (`segment.stalled`)
        if bdf:
            got = self._bdf_kernel(t_span, y0, rtol, atol, max_step, guards, t_eval, toggle)
        else:
            got = self._kernel(t_span, y0, rtol, atol, max_step, guards, t_eval, toggle)
        if got is None:
            return self._python(fun, t_span, y0, method, rtol, atol, max_step, events, t_eval, sample_guards,
                                options)
        status, T, Y, fired, y_hit, nfev, nsteps, t_hit = got[:8]
        self.stats["kernel"] += 1
        ev = self.ev
        ev.nfev += nfev
        ev.last_key = None                       # W holds the kernel's last evaluation, not a kept one
        for o in others:
            o.calls += nsteps + 1                # called at the start and after every step
        none, none_y = np.zeros(0), np.zeros((0, len(y0)))
        t_events = [none] * len(events)
        y_events = [none_y] * len(events)
        k = None
        if status == 1:
            k = fired if arrays is not None else events.index(guards[fired])
            t_events[k] = np.array([t_hit])
            y_events[k] = np.array([y_hit])
        message = {0: "The solver successfully reached the end of the integration interval.",
                   1: "A termination event occurred.",
                   -1: self._stall or "Required step size is less than spacing between numbers."}[status]
        res = SegmentResult(T, Y, t_events, y_events, status, message, nfev)
        res.fired_index = k                      # the event function that ended the segment (None: none)
        if bdf:
            res.njev, res.nlu = got[8], got[9]
            res.toggles = got[10]
        else:
            res.toggles = got[8]                 # toggles made inside (`_kernel`, `_bdf_kernel`), or None
        return res

    def _python(self, fun, t_span, y0, method, rtol, atol, max_step, events, t_eval, sample_guards, options):
        self.stats["python"] += 1
        if method == "RK45":
            return solve_segment(fun, t_span, y0, method, rtol=rtol, atol=atol, max_step=max_step, events=events,
                                 t_eval=t_eval, sample_guards=sample_guards)
        return self._integrate(fun, t_span, y0, method=method, rtol=rtol, atol=atol, max_step=max_step, events=events,
                         t_eval=t_eval, sample_guards=sample_guards, **options)

    def _jacobian(self):
        """(jac, sj, rows, cols, group of each column, number of groups) for the BDF kernel: the compiled
        Jacobian's address where it is an LLVM function of the work vector; for a model with torn loops the
        address of its compiled partial derivatives and their chain (`_pack_stage_jacobian`); else (0, 0, 0)
        and forward differences grouped by structurally orthogonal columns of its pattern (every entry where
        there is no pattern). Memoised with the model's kernel arrays (`_model_arrays`): the column groups are a
        function of the pattern, and each run appending its compiled Jacobian to their `keep` list again made
        that list grow by one entry per run."""
        if self._jac is None:
            memo = self.cm._memo["kernel_arrays"]        # made by _model_arrays in __init__
            self._jac = memo.get("jacobian")
        if self._jac is None:
            from .bdf import _column_groups
            num = self.cm.numeric
            n = num.n_states
            if num.jac_rows is None:
                rows, cols = np.repeat(np.arange(n), n), np.tile(np.arange(n), n)
            else:
                rows, cols = np.asarray(num.jac_rows), np.asarray(num.jac_cols)
            rows, cols = rows.astype(np.int64), cols.astype(np.int64)
            jac = np.zeros(3, dtype=np.int64)
            sj = np.zeros(1, dtype=np.int64)
            jf = compiled_function(num.jac_fun)         # a lazily compiled Jacobian: compiled now
            if num.jac_rows is not None and _is_llvm(jf):
                jac[:2] = _address(jf)
                self._keep.append(jf)
            elif num.jac_rows is not None and isinstance(num.jac_fun, StageJacobian) and _is_llvm(num.jac_fun.parts):
                jac[:2] = _address(num.jac_fun.parts)
                jac[2], sj = _pack_stage_jacobian(num.jac_fun)
                self._keep.append(num.jac_fun.parts)
            key = np.unique(rows * max(n, 1) + cols)
            group, n_groups = _column_groups(n, key // max(n, 1), key % max(n, 1))
            self._jac = memo["jacobian"] = (jac, sj, rows, cols, np.asarray(group, dtype=np.int64), int(n_groups))
        return self._jac

    def _after_full(self, T, Y, te, steps, t0, t, t1, method, max_step, t_last=None, n_out=None):
        """A kernel returned FULL after `steps` steps of the segment (with toggles: of its current part) from t0,
        reaching t on its way to t1 (the part's bound), and with toggles on to t_last: the output arrays to
        call it again with, or None when the segment is stalled (`segment.stalled`; the reason is kept for the
        failure message). The kernels return FULL at every STALL_STEPS steps of a segment or part, as the Python
        segments check, and when their rows run out (n_out rows of T's); only then are there more rows: room
        for as many again as the rate so far projects to t_last (or t1), with a quarter more, at least as many
        as there are, at most 8 times as many (each refill copies the rows: a long run does not double its way
        up from 512)."""
        self._stall = stalled(steps, t0, t, t1, method, max_step)
        if self._stall:
            return None
        if te.size or (n_out is not None and n_out < T.size):
            return T, Y
        n = T.size
        end = t1 if t_last is None else t_last
        more = n
        if t > t0 and end > t:
            more = int(min(max(1.25 * n * (end - t) / (t - t0), n), 8.0 * n))
        return np.concatenate([T, np.empty(more)]), np.concatenate([Y, np.empty((more, Y.shape[1]))])

    def _carry(self, size):
        """The RK45 kernel's carry (derivative and guards of the point a FULL call reached) and its flag, cleared:
        one pair per size, reused by every call (a call reads it only after the FULL of the same call)."""
        got = self._carries.get(size)
        if got is None:
            got = self._carries[size] = (np.empty(size), np.zeros(1, dtype=np.int64))
        got[1][0] = 0
        return got

    def _outputs(self, cap, n):
        """Output rows (T, Y) for the next kernel call: the buffer the same call of the model's last finished
        run grew to, where it has room for `cap` rows of n states, else new ones. A long segment then fills
        rows already in memory instead of allocating and copying its way up from `_capacity`'s guess on
        every run (fresh pages cost a fault each on first write)."""
        if not self._pool:
            return np.empty(cap), np.empty((cap, n))
        i = len(self._used)
        got = self._pool[i] if i < len(self._pool) else None
        if got is not None and got[1].shape[1] == n and got[0].size >= cap:
            return got
        return np.empty(cap), np.empty((cap, n))

    def _done(self, T, Y):
        """The buffers a kernel call ended with, for the same call of the next run (`release`): kept where they
        have more than the default 512 rows, up to POOL_BYTES for all the calls of a run."""
        if T.size <= 512:
            self._used.append(None)
            return
        keep = self._pooled + Y.nbytes + T.nbytes <= POOL_BYTES
        if keep:
            self._pooled += Y.nbytes + T.nbytes
        self._used.append((T, Y) if keep else None)

    def refuse(self, t):
        """A kernel call that was to pass time stops ended at the stop t (the kernel found a mode guard beyond
        its band there, or the event loop did not keep the toggle): later runs end their kernel calls there
        without passing it (`HybridRunner._later_stops`). At most 4096 instants are kept."""
        if len(self.refused) >= 4096:
            self.refused.clear()
        self.refused.add(t)

    def release(self):
        """The run is over and its points copied out (`HybridRunner._assemble`): this run's output buffers
        become the model's pool for its next run (`_outputs`). Called by `simulate` after a run that
        finished; nothing refers to the buffers then."""
        if any(b is not None for b in self._used):
            self.cm._memo["kernel_arrays"]["outputs"] = self._used
        self._used = []
        self._pooled = 0

    def _toggle_arrays(self, toggle, t1, n, m):
        """The toggling kernels' extra inputs for `toggle` (see `_kernel`): (rel_first, rel_w, grp_lo, grp_hi),
        the bounds [t1, later stops...], the record arrays (rows, relations, instants, states, evaluations, rhs
        calls and guard samples before each, the guard arrays after each or none, time midpoints after each,
        Jacobians and factorisations before each) and the kernel's state counters."""
        rel_first, rel_w, grp_lo, grp_hi, k_max, record, later = toggle
        bounds = np.concatenate(([t1], later)) if len(later) else np.array([t1])
        key = (k_max, n, m, bool(record))
        tog = self._tog_buffers.get(key)
        if tog is None:
            # one set per shape, reused by every call: the event loop reads a call's records before the next
            n_full = int(self.fin[2])
            tog = self._tog_buffers[key] = (
                np.empty(k_max, dtype=np.int64), np.empty(k_max, dtype=np.int64), np.empty(k_max),
                np.empty((k_max, n)), np.empty((k_max, n_full)), np.empty(k_max, dtype=np.int64), np.empty(k_max),
                np.empty((k_max if record else 0, 3, m)), np.empty(k_max), np.empty((k_max, 2), dtype=np.int64))
        return (rel_first, rel_w, grp_lo, grp_hi), bounds, tog, np.zeros(5, dtype=np.int64)

    def _toggles(self, tog, state, rel_w, w_rel, w_mid, unsolved):
        """The toggles a kernel call made, as the event loop reads them (`HybridRunner._take_toggles`): the
        records cut to their number, then this object (whose counts the event loop corrects where it keeps
        fewer); None when the call is UNSOLVED after toggles (the relation values and time midpoint restored:
        the Python path runs the whole segment again from its start)."""
        k = int(state[0])
        if unsolved and k:
            self.ev.W[rel_w], self.ev.W[1] = w_rel, w_mid
            return None
        if not k:
            return _NO_TOGGLES
        return tuple(a[:k] for a in tog) + (self,)

    @staticmethod
    def _part(state, tog, bounds, t0):
        """(steps, start, bound) of a toggling call's current part: since its last toggle, to its bound."""
        k = int(state[0])
        return int(state[4]), float(tog[2][k - 1]) if k else t0, float(bounds[state[3]])

    def _end_call(self, T, Y, te, toggling, unsolved, t_hit):
        """A kernel call's end: its output rows kept for the next run (`_done`), its toggles (`_toggles` of
        `toggling` = (records, state, relation slots, their values and the time midpoint before the call);
        None without toggling), its guard samples counted; False where the call is UNSOLVED (the Python path
        runs the segment)."""
        if not te.size:
            self._done(T, Y)
        toggles = None
        if toggling is not None:
            toggles = self._toggles(*toggling, unsolved)
            if toggles is None:
                return False
        if unsolved:
            return False
        self.stats["samples"] += int(t_hit[1])
        self._last_samples = int(t_hit[1])
        return toggles

    def _bdf_kernel(self, t_span, y0, rtol, atol, max_step, guards, t_eval, toggle=None):
        """The BDF kernel on one segment; with `toggle` (see `_kernel`) the toggling kernel
        (`_jit_bdf.bdf_segment_toggling`), whose toggles are the result's eleventh item (else None)."""
        K = _bdf_kernels()
        jac, sj, jrows, jcols, jgroup, n_groups = self._jacobian()
        t0, t1 = float(t_span[0]), float(t_span[1])
        y, atol, gk, gv0, gz, gdir, te = _segment_arrays(y0, atol, guards, t_eval, self._atol)
        n = y.size
        cap = max(te.size + 1, 1) if te.size else _capacity(t0, t1, max_step)
        T, Y = (np.empty(cap), np.empty((cap, n))) if te.size else self._outputs(cap, n)
        S = np.zeros(6)
        S[K.S_FRESH] = 1.0
        D = np.zeros((K.MAX_ORDER + 3, n))
        J = np.zeros((n, n))
        M = np.zeros((n, n))
        piv = np.zeros(n, dtype=np.int64)
        nz = np.zeros((n, n), dtype=np.int64)
        cnt = np.zeros((n, 2), dtype=np.int64)
        C = np.zeros(4, dtype=np.int64)
        g_old = np.zeros(gk.size)
        y_end = np.empty(n)
        t_hit = np.zeros(2)
        n_out, te_i, t = 0, 0, t0
        if toggle is not None:
            rel, bounds, tog, state = self._toggle_arrays(toggle, t1, n, gk.size)
            gv0, gz, gdir = gv0.copy(), gz.copy(), gdir.copy()      # changed in place at each toggle
            w_rel, w_mid = self.ev.W[rel[1]].copy(), float(self.ev.W[1])
        while True:
            if toggle is None:
                status, n_out, t, fired, te_i = K.bdf_segment(
                    self.ev.W, self.fin, self.st, self.st_k, self.st_off, self.st_slots, y, t, t1, float(rtol),
                    atol, float(max_step), jac, sj, jrows, jcols, jgroup, n_groups, S, D, J, M, piv, nz, cnt, C,
                    gk, gv0, gz, gdir, g_old, te, te_i, T, Y, n_out, y_end, t_hit, int(C[K.C_STEPS]))
            else:
                status, n_out, t, fired, te_i = K.bdf_segment_toggling(
                    self.ev.W, self.fin, self.st, self.st_k, self.st_off, self.st_slots, y, t, bounds, float(rtol),
                    atol, float(max_step), jac, sj, jrows, jcols, jgroup, n_groups, S, D, J, M, piv, nz, cnt, C,
                    gk, gv0, gz, gdir, g_old, te, te_i, T, Y, n_out, y_end, t_hit, *rel, *tog, state)
            if status == K.FULL:
                part = (int(C[K.C_STEPS]), t0, t1) if toggle is None else self._part(state, tog, bounds, t0)
                grown = self._after_full(T, Y, te, *part[:2], t, part[2], "BDF", max_step,
                                         t_last=None if toggle is None else float(bounds[-1]), n_out=n_out)
                if grown is None:
                    status = K.TOO_SMALL
                    break
                T, Y = grown
                if toggle is not None:
                    y = y_end.copy()             # a fresh start after a toggle starts from its point
                continue
            break
        toggles = self._end_call(T, Y, te, None if toggle is None else (tog, state, rel[1], w_rel, w_mid),
                                 status == K.UNSOLVED, t_hit)
        if toggles is False:
            return None
        return (int(status), T[:n_out], Y[:n_out].T, int(fired), y_end.copy(), int(C[K.C_FEV]),
                int(C[K.C_STEPS]), float(t_hit[0]), int(C[K.C_JEV]), int(C[K.C_LU]), toggles)

    def _kernel(self, t_span, y0, rtol, atol, max_step, guards, t_eval, toggle=None):
        """The RK45 kernel on one segment. With `toggle` = (first relation guard, W slots of the relations,
        first and end slot of each mode guard's component, at most how many toggles, whether to record the
        guard arrays, the later time stops up to the run's end), crossings of relation guards are toggled
        and the time stops passed inside the kernel (`_jit_kernels.segment_toggling`); the toggles made are
        the result's ninth item (`_toggles`), else None."""
        K = _kernels()
        t0, t1 = float(t_span[0]), float(t_span[1])
        y, atol, gk, gv0, gz, gdir, te = _segment_arrays(y0, atol, guards, t_eval, self._atol)
        n = y.size
        cap = max(te.size, 1) if te.size else _capacity(t0, t1, max_step)
        T, Y = (np.empty(cap), np.empty((cap, n))) if te.size else self._outputs(cap, n)
        n_out = 0
        if t_eval is None:
            T[0], Y[0] = t0, y
            n_out = 1
        y_end = np.empty(n)
        t_hit = np.zeros(2)
        carry, have = self._carry(n + gk.size)   # a FULL call's last derivative and guards
        h, nfev, nsteps, te_i, t = 0.0, 0, 0, 0, t0
        if toggle is not None:
            rel, bounds, tog, state = self._toggle_arrays(toggle, t1, n, gk.size)
            gv0, gz, gdir = gv0.copy(), gz.copy(), gdir.copy()      # changed in place at each toggle
            w_rel, w_mid = self.ev.W[rel[1]].copy(), float(self.ev.W[1])
        while True:
            if toggle is None:
                status, n_out, t, h, f, s, fired, te_i = K.segment(
                    self.ev.W, self.fin, self.st, self.st_k, self.st_off, self.st_slots, y, t, t1, float(rtol),
                    atol, float(max_step), h, gk, gv0, gz, gdir, te, te_i, T, Y, n_out, y_end, t_hit, nsteps,
                    carry, have)
            else:
                status, n_out, t, h, f, s, fired, te_i = K.segment_toggling(
                    self.ev.W, self.fin, self.st, self.st_k, self.st_off, self.st_slots, y, t, bounds, float(rtol),
                    atol, float(max_step), h, gk, gv0, gz, gdir, te, te_i, T, Y, n_out, y_end, t_hit, carry, have,
                    *rel, *tog, state)
            nfev += f
            nsteps += s
            if status == K.FULL:
                part = (nsteps, t0, t1) if toggle is None else self._part(state, tog, bounds, t0)
                grown = self._after_full(T, Y, te, *part[:2], t, part[2], "RK45", max_step,
                                         t_last=None if toggle is None else float(bounds[-1]), n_out=n_out)
                if grown is None:
                    status = K.TOO_SMALL
                    break
                T, Y = grown
                y = y_end.copy()
                continue
            break
        toggles = self._end_call(T, Y, te, None if toggle is None else (tog, state, rel[1], w_rel, w_mid),
                                 status == K.UNSOLVED, t_hit)
        if toggles is False:
            return None
        return (int(status), T[:n_out], Y[:n_out].T, int(fired), y_end.copy(), nfev, nsteps,
                float(t_hit[0]), toggles)
