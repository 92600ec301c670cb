"""Run-time solved blocks of the right-hand side: a Newton stage for a nonlinear or large loop, a linear
stage (with closed-form 1x1..4x4 solves) for a torn loop with mode-dependent coefficients.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import SimulationError


@dataclass
class NewtonStage:
    """Solve residual(W) = 0 for W[slots] by Newton's method (a torn nonlinear or large linear loop).

    `jacobian` is the compiled d residual / d z, or None when the residual has no closed-form derivative
    (sign, floor, ...): then it is taken by forward differences."""

    slots: np.ndarray
    residual: object
    jacobian: object
    names: tuple
    origins: tuple

    def _difference_jacobian(self, W, r):
        z = W[self.slots]
        J = np.empty((len(z), len(z)))
        for j in range(len(z)):
            h = 1e-7 * (1.0 + abs(z[j]))
            W[self.slots[j]] = z[j] + h
            J[:, j] = (np.asarray(self.residual(W), dtype=float).ravel() - r) / h
            W[self.slots[j]] = z[j]
        return J

    def run(self, W):
        z = W[self.slots]
        singular = False
        for it in range(60):
            r = np.asarray(self.residual(W), dtype=float).ravel()
            J = self._jacobian(W, r, len(z))
            dz = None
            if not singular:
                if len(z) <= 4:          # the arithmetic of the compiled kernels' stages (simulate._jit_kernels)
                    dz = _small_solve(J.ravel().tolist() + (-r).tolist(), len(z))
                    if dz is None:
                        singular = True
                    else:
                        dz = np.array(dz)
                else:
                    try:
                        dz = np.linalg.solve(J, -r)
                    except np.linalg.LinAlgError:
                        singular = True
            if dz is None or not np.all(np.isfinite(dz)):
                singular = True
                dz = np.linalg.lstsq(J, -r, rcond=None)[0]        # the minimum-norm step
            z = z + dz
            W[self.slots] = z
            if np.all(np.abs(dz) <= 1e-12 * (1.0 + np.abs(z))):
                if singular:
                    self._minimum_norm(W, z)
                return
        raise SimulationError(f"Newton iteration did not converge for {', '.join(self.names)} at t = {W[0]:.6g} s",
                              hint="origins: " + "; ".join(self.origins), t=float(W[0]))

    def _jacobian(self, W, r, k):
        if self.jacobian is None:
            return self._difference_jacobian(W, r)
        return np.asarray(self.jacobian(W), dtype=float).reshape(k, k)

    def _minimum_norm(self, W, z):
        """A rank-deficient loop (redundant constraints, e.g. two stuck friction elements on one body): of the
        solutions z + N c (N spans the null space of the Jacobian) keep the one of least norm, so the split is
        a function of the state alone; a residual that stays away from 0 is an inconsistent system.

        The solutions z + N c are those of the loop only as far as its residual is linear. A friction law
        with a kink (a lossy gear's loss min(q3, q4) = min(0, -tau_a) at eta_mf1 = 1) makes the solution set a
        polyline, and the projection of a solution on one piece can land on the next piece, where it does not
        solve: a lossy gear sliding at rest between two stuck clutches, whose block started from the modes
        before the event, ended on the piece tau_loss = 0 at z = (0, -1.42, 2.27) and projected to
        (0, 0.43, 0.43), residual 0.054 ("Inconsistent algebraic loop"), while the integration's own block
        had the solution (-0.098, 0.473, 0.285) on the piece tau_loss = -tau_a; inside a segment, two lossy
        gears held at rest by a clutch under a growing load projected across the kink at tau_a = 0 (residual
        1.2e-6 at t = 0.0061 s) and the run stopped there. So when the projection does
        not solve, the minimum-norm solution of the loop linearised there is taken, and again (Gauss-Newton
        with minimum-norm steps, up to 8 times), until one solves: the minimum-norm solution on its piece,
        whichever piece the block started on. Only a loop whose Newton solution itself leaves a residual is
        inconsistent; when the iteration finds no point that solves, the Newton solution is kept."""
        r = np.asarray(self.residual(W), dtype=float).ravel()
        J = self._jacobian(W, r, len(z))
        _, sv, Vt = np.linalg.svd(J)
        rank = int(np.sum(sv > 1e-10 * max(sv[0], 1e-300))) if len(sv) else 0
        N = Vt[rank:]
        z_newton, r_newton = z, r
        if len(N):
            z = z - N.T @ (N @ z)
            W[self.slots] = z
            r = np.asarray(self.residual(W), dtype=float).ravel()
        scale = 1.0 + float(np.max(np.abs(J) @ np.abs(z))) if len(z) else 1.0
        if len(N) and not np.all(np.abs(r) <= 1e-8 * scale):
            scale_newton = 1.0 + float(np.max(np.abs(J) @ np.abs(z_newton)))
            if np.all(np.abs(r_newton) <= 1e-8 * scale_newton):       # the loop has a solution: find its piece's
                z, r, scale = self._minimum_norm_steps(W, z, r, z_newton, r_newton, scale_newton)
        if not np.all(np.abs(r) <= 1e-8 * scale):
            exc = SimulationError(
                f"Inconsistent algebraic loop for {', '.join(self.names)} at t = {W[0]:.6g} s: its equations are "
                f"redundant and contradict each other (residual {float(np.max(np.abs(r))):.3g})",
                hint="origins: " + "; ".join(self.origins), t=float(W[0]))
            exc.unknowns = tuple(self.names)          # the event loop tries another mode of their components
            raise exc

    def _minimum_norm_steps(self, W, z, r, z_newton, r_newton, scale_newton):
        """From the projection z (residual r) that does not solve: z <- the minimum-norm solution of the loop
        linearised at z (pinv(J) (J z - r), the Jacobian's rank as in `_minimum_norm`), up to 8 times, until
        the residual is within 1e-8 (1 + |J||z|). Returns (z, r, scale) of the first point that solves, else of
        the Newton solution (z_newton, which solves), written into W."""
        for _ in range(8):
            J = self._jacobian(W, r, len(z))
            if not (np.all(np.isfinite(r)) and np.all(np.isfinite(J))):
                break                       # a point off the loop's domain (a NaN residual): keep the solution
            try:
                U, sv, Vt = np.linalg.svd(J)
            except np.linalg.LinAlgError:
                break
            rank = int(np.sum(sv > 1e-10 * max(sv[0], 1e-300))) if len(sv) else 0
            z_new = Vt[:rank].T @ ((U[:, :rank].T @ (J @ z - r)) / sv[:rank])
            if not np.all(np.isfinite(z_new)) or np.array_equal(z_new, z):
                break
            z = z_new
            W[self.slots] = z
            r = np.asarray(self.residual(W), dtype=float).ravel()
            if not np.all(np.isfinite(r)):
                break
            J = self._jacobian(W, r, len(z))
            scale = 1.0 + float(np.max(np.abs(J) @ np.abs(z)))
            if np.all(np.abs(r) <= 1e-8 * scale):
                return z, r, scale
        W[self.slots] = z_newton
        return z_newton, r_newton, scale_newton


@dataclass
class LinearStage:
    """Solve A(W) z = b(W) for W[slots] (a torn loop with mode-dependent coefficients)."""

    slots: np.ndarray
    Ab: object
    names: tuple
    origins: tuple

    def run(self, W):
        k = len(self.slots)
        v = self.Ab(W)
        if k <= 4:
            z = _small_solve(v.ravel().tolist(), k)
            if z is not None:
                W[self.slots] = z
                return
        v = np.asarray(v, dtype=float).ravel()
        A, b = v[:k * k].reshape(k, k), v[k * k:]
        try:
            W[self.slots] = np.linalg.solve(A, b)
        except np.linalg.LinAlgError:
            W[self.slots] = self._minimum_norm(W, A, b)

    def run_batch(self, Wm):
        """Solve for many points at once: Wm has shape (n_slots, n_points)."""
        k = len(self.slots)
        v = np.asarray(self.Ab(np.ascontiguousarray(Wm.T)), dtype=float).reshape(Wm.shape[1], -1)
        A = v[:, :k * k].reshape(-1, k, k)
        try:
            Wm[self.slots] = np.linalg.solve(A, v[:, k * k:, None])[..., 0].T
        except np.linalg.LinAlgError:             # some point rank-deficient: each point on its own
            Wm[self.slots] = np.array([self._minimum_norm(Wm[:, i], A[i], v[i, k * k:])
                                       for i in range(A.shape[0])]).T

    def _minimum_norm(self, W, A, b):
        """A singular loop (redundant constraints, e.g. two stuck friction elements on one body): the solution
        of least norm when the equations agree; an error when they contradict each other."""
        z = np.linalg.lstsq(A, b, rcond=None)[0]
        scale = 1.0 + float(np.max(np.abs(A) @ np.abs(z) + np.abs(b)))
        if not np.all(np.abs(A @ z - b) <= 1e-9 * scale):
            self._singular(W)
        return z

    def _singular(self, W):
        exc = SimulationError(
            f"Singular linear system for {', '.join(self.names)} at t = {W[0]:.6g} s (in the current modes)",
            hint="origins: " + "; ".join(self.origins), t=float(W[0]))
        exc.unknowns = tuple(self.names)              # the event loop tries another mode of their components
        raise exc


def _small_solve(v, k, tiny=0.0):
    """Gaussian elimination with partial pivoting on Python floats (k <= 4): A = v[:k*k], b = v[k*k:]; None
    where a pivot is at most `tiny` in magnitude (default: exactly zero)."""
    if k == 1:
        return None if abs(v[0]) <= tiny else [v[1] / v[0]]
    if k == 2:
        a, b_, c, d, e, f = v
        if abs(c) > abs(a):                  # pivot on the larger first-column entry
            a, b_, c, d, e, f = c, d, a, b_, f, e
        if abs(a) <= tiny:
            return None
        m = c / a
        d2 = d - m * b_
        if abs(d2) <= tiny:
            return None
        z1 = (f - m * e) / d2
        return [(e - b_ * z1) / a, z1]
    A = [v[i * k:(i + 1) * k] for i in range(k)]
    b = v[k * k:]
    for c in range(k):
        p = max(range(c, k), key=lambda r: abs(A[r][c]))
        if abs(A[p][c]) <= tiny:
            return None
        if p != c:
            A[c], A[p] = A[p], A[c]
            b[c], b[p] = b[p], b[c]
        piv = A[c][c]
        for r in range(c + 1, k):
            f = A[r][c] / piv
            if f != 0.0:
                Ar, Ac = A[r], A[c]
                for j in range(c, k):
                    Ar[j] -= f * Ac[j]
                b[r] -= f * b[c]
    z = [0.0] * k
    for r in range(k - 1, -1, -1):
        acc = b[r]
        Ar = A[r]
        for j in range(r + 1, k):
            acc -= Ar[j] * z[j]
        z[r] = acc / Ar[r]
    return z
