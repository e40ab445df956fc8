"""Formation sliding arcs: integrate the equivalent-control ODE on the switching surfaces (private).

While agents slide in the formation loop, eta = -(B (x) I) D_z e is nonlinear in x, so the
weights that keep eta_i on its surfaces vary along the arc.  With the supports fixed, the
weights w(x) solve the square linear system (first-order invariance of each surface and
sum(w_i) = 1)

    <s_l - s_0, (H(x) u(w))_i> = 0  (each sliding agent i, each l >= 1),   u = u_fixed + G w,

and x' = u(w(x)) is integrated with classical RK4 (step ``slide_step / ||H||_F``), each step
projected back onto the surfaces by a minimum-norm Gauss-Newton correction.  The arc ends at
the first step where a weight leaves [0, 1], a new action becomes as near as the current ones,
or t_end; that instant is located by Illinois iteration on the step length.  A gap that starts
at ~0 (an action tied at the arc's start) is watched once it is positive (armed); one leaving at
first order that is still unarmed and <= 0 at the step's end (or at the event located in the
step) when its rate says it should be armed came back within the step, which is then halved
(else that return, an event, would be missed).  At an event the
agents' own actions stay candidates of the next nearest-action sets (the root is approached
from the far side, slightly beyond the tie tolerance).  The result is a numerical (not
certified) solution of the sliding dynamics; the validated replay certifies it or says why not.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from nnverify.tolerances import EVENT_TIME_FLOOR, HERMITE_BRACKET_RTOL, HERMITE_RTOL, PROJECT_RTOL, SLIDE_ARM_RTOL, SLIDE_ATOL, SLIDE_LEAVE_FACTOR, SLIDE_RTOL, STEP_FLOOR_RTOL, TINY
from nnverify.errors import SolverFailure
from nnverify.loop.sim_modes import Mode
from nnverify.numbers.exact import fmpq_from_float


_C = (0.0, 1 / 5, 3 / 10, 4 / 5, 8 / 9, 1.0, 1.0)
_A = (
    (),
    (1 / 5,),
    (3 / 40, 9 / 40),
    (44 / 45, -56 / 15, 32 / 9),
    (19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729),
    (9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656),
    (35 / 384, 0.0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84),
)
_B5 = np.array((35 / 384, 0.0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84, 0.0))
_B4 = np.array((5179 / 57600, 0.0, 7571 / 16695, 393 / 640, -92097 / 339200, 187 / 2100, 1 / 40))
RTOL = SLIDE_RTOL

try:  # numpy.linalg.solve's own gufunc (the same LAPACK gesv call, bit for bit), without the
    # wrapper's per-call type checks, which cost more than the solve on these tiny systems
    from numpy.linalg import _umath_linalg as _ULA
except ImportError:  # pragma: no cover - a numpy without the private module
    _ULA = None  # type: ignore[assignment]


try:  # what np.einsum calls (optimize=False, the default), without its dispatch wrapper
    from numpy._core.multiarray import c_einsum as _einsum
except ImportError:  # pragma: no cover - an older numpy layout
    _einsum = np.einsum


def _raise_singular(_err: Any, _flag: Any) -> None:
    raise np.linalg.LinAlgError("Singular matrix")


def _solve(M: np.ndarray, b: np.ndarray) -> np.ndarray:
    """np.linalg.solve(M, b) for a float square M and a float vector b (same result, same
    LinAlgError on a singular M): its gufunc under its error state."""
    if _ULA is None:  # pragma: no cover
        return np.linalg.solve(M, b)
    with np.errstate(call=_raise_singular, invalid="call", over="ignore", divide="ignore", under="ignore"):
        return _ULA.solve1(M, b, signature="dd->d")
#: at most this many halvings per arc for a gap that came back (a count, not a tolerance); then
#: the gap is watched as before
SLIDE_LEAVE_HALVINGS = 40
#: states whose weights an arc remembers (a count; the memo is emptied when full)
_WMEMO = 16


class _Arc:
    """The reduced (equivalent-control) ODE of one set of sliding supports, vectorised."""

    def __init__(self, model: Any, mode: Mode) -> None:
        self.model = model
        n, m = model.n, model.m
        self.n, self.m = n, m
        self.P = [np.array([[float(c) for c in a] for a in U], dtype=float) for U in model.actions]
        self.sq = [np.sum(P * P, axis=1) for P in self.P]
        self.edges = np.array(model.edges, dtype=int)
        Bm = np.zeros((n, len(model.edges)))
        for k, (p, q) in enumerate(model.edges):
            Bm[p, k] = 1.0
            Bm[q, k] = -1.0
        self.B = Bm
        self.d2 = np.array([float(v) for v in model.d2], dtype=float)
        self.supports = mode.supports
        self.sliding = [i for i, s in enumerate(mode.supports) if len(s) > 1]
        uf = np.zeros((n, m))
        for i, s in enumerate(mode.supports):
            if len(s) == 1:
                uf[i] = self.P[i][s[0]]
        cols, crow, cval, sums = [], [], [], []
        for i in self.sliding:
            s = mode.supports[i]
            for a in s:
                col = np.zeros(n * m)
                col[i * m:(i + 1) * m] = self.P[i][a]
                cols.append(col)
            for a in s[1:]:
                row = np.zeros(n * m)
                row[i * m:(i + 1) * m] = self.P[i][a] - self.P[i][s[0]]
                crow.append(row)
                cval.append(self.sq[i][a] - self.sq[i][s[0]])
            sums.append(len(s))
        self.G = np.array(cols).T  # (Nm, nw)
        self.GU = np.column_stack([self.G, uf.reshape(-1)])
        self.uf = uf.reshape(-1)
        self.C = np.array(crow)  # (nc, Nm): rows e_i (x) (s_l - s_0)
        self.cval = np.array(cval)
        nw = self.G.shape[1]
        S = np.zeros((len(sums), nw))
        k = 0
        for r, cnt in enumerate(sums):
            S[r, k:k + cnt] = 1.0
            k += cnt
        self.Ssum = S
        self.nw = nw
        # C H V for the fixed V = [G | u_fixed], edge-wise: with v_k = V_p - V_q and
        # Cedge_k = C_p - C_q, C H V = sum_k e_k Cedge_k v_k + 2 (Cedge_k z_k)(z_k . v_k)
        M_ = len(model.edges)
        V3 = self.GU.reshape(n, m, -1)
        self.Ve = V3[self.edges[:, 0]] - V3[self.edges[:, 1]]  # (M, m, K)
        C3 = self.C.reshape(self.C.shape[0], n, m)
        self.Cedge = C3[:, self.edges[:, 0], :] - C3[:, self.edges[:, 1], :]  # (nc, M, m)
        self.A0t = np.ascontiguousarray(np.einsum("rkc,kcj->rjk", self.Cedge, self.Ve))  # (nc, K, M)
        self.tails = np.ascontiguousarray(self.edges[:, 0])
        self.heads = np.ascontiguousarray(self.edges[:, 1])
        self.rhs1 = np.ones(self.Ssum.shape[0])
        self._Mt = np.vstack([np.zeros((self.C.shape[0], self.nw)), self.Ssum])
        self._bt = np.concatenate([np.zeros(self.C.shape[0]), self.rhs1])
        self._M_edges = M_
        # event bookkeeping: actions not in each agent's support
        self.others = [[c for c in range(self.P[i].shape[0]) if c not in self.supports[i]] for i in range(n)]
        self._wmemo: dict[bytes, np.ndarray] = {}

    def zeta(self, x: np.ndarray):
        X = x.reshape(self.n, self.m)
        Z = X[self.tails] - X[self.heads]
        E = (Z * Z).sum(axis=1) - self.d2
        return Z, E

    def eta(self, x: np.ndarray) -> np.ndarray:
        Z, E = self.zeta(x)
        return -(self.B @ (E[:, None] * Z))

    def hess_apply(self, x: np.ndarray, V: np.ndarray) -> np.ndarray:
        """H(x) V for the columns of V (Nm, K); H = hess J."""
        Z, E = self.zeta(x)
        n, m = self.n, self.m
        K = V.shape[1]
        V3 = V.reshape(n, m, K)
        Ve = V3[self.edges[:, 0]] - V3[self.edges[:, 1]]  # (M, m, K)
        proj = _einsum("km,kmj->kj", Z, Ve)  # <z_k, v_k>
        Hk = E[:, None, None] * Ve + 2.0 * Z[:, :, None] * proj[:, None, :]
        return (self.B @ Hk.reshape(Hk.shape[0], m * K)).reshape(n * m, K)

    def weights(self, x: np.ndarray) -> np.ndarray:
        """The support weights at x (remembered for the last few states: a step's start state is
        asked again by its retries, the event location and the trace; the same numbers)."""
        key = x.tobytes()
        w = self._wmemo.get(key)
        if w is None:
            w = self._weights(x)
            if len(self._wmemo) >= _WMEMO:
                self._wmemo.clear()
            self._wmemo[key] = w
        return w

    def _weights(self, x: np.ndarray) -> np.ndarray:
        Z, E = self.zeta(x)
        proj = _einsum("kc,kcj->kj", Z, self.Ve)  # <z_k, v_k>
        CZ = _einsum("rkc,kc->rk", self.Cedge, Z)
        CH = self.A0t @ E + 2.0 * (CZ @ proj)  # C H [G | u_fixed]
        nc = CH.shape[0]  # [CH[:, :-1]; Ssum] lam = [-CH[:, -1]; 1], filled into copies of templates
        M = self._Mt.copy()
        M[:nc] = CH[:, :-1]
        b = self._bt.copy()
        np.negative(CH[:, -1], out=b[:nc])
        try:
            return _solve(M, b)
        except np.linalg.LinAlgError:
            raise SolverFailure("formation sliding: the equivalent-control system is singular "
                                "(the sliding surfaces are not transversal here)") from None

    def velocity(self, x: np.ndarray) -> np.ndarray:
        return self.uf + self.G @ self.weights(x)

    def project(self, x: np.ndarray) -> np.ndarray:
        tol = PROJECT_RTOL * (1.0 + float(np.abs(self.cval).max(initial=0.0)))
        for _ in range(3):
            g = -2.0 * (self.C @ self.eta(x).reshape(-1)) + self.cval  # 2<s0 - s_l, eta> + |s_l|^2 - |s0|^2
            if float(np.abs(g).max(initial=0.0)) <= tol:
                break
            J = 2.0 * self.hess_apply(x, self.C.T).T  # dg/dx = 2 C H (H symmetric)
            try:
                x = x - J.T @ _solve(J @ J.T, g)
            except np.linalg.LinAlgError:
                break
        return x

    def dp5(self, x: np.ndarray, h: float, k1: np.ndarray | None = None):
        """One Dormand-Prince 5(4) step: (x_new projected, error estimate, k1 at x_new)."""
        ks = [self.velocity(x) if k1 is None else k1]
        for s in range(1, 7):
            xs = x + h * sum(a * k for a, k in zip(_A[s], ks))
            ks.append(self.velocity(xs))
        K = np.column_stack(ks)
        xn = x + h * (K @ _B5)
        err = h * (K @ (_B5 - _B4))
        return self.project(xn), err

    def gap_rates(self, x: np.ndarray, keys: list) -> np.ndarray:
        """d/dt of the event functions ``keys`` along the arc at x (weights: 0, not used):
        g_{i,c}' = 2 <c - s_0, (H u)_i>."""
        Hu = self.hess_apply(x, self.velocity(x)[:, None]).reshape(self.n, self.m)
        out = np.zeros(len(keys))
        for r, (kind, i, c) in enumerate(keys):
            if kind == "g":
                out[r] = 2.0 * float((self.P[i][c] - self.P[i][self.supports[i][0]]) @ Hu[i])
        return out

    def _event_setup(self) -> None:
        keys = [("w", j, -1) for j in range(self.nw)]
        rows, cols, refs = [], [], []
        for i in range(self.n):
            for c in self.others[i]:
                keys.append(("g", i, c))
                rows.append(i)
                cols.append(c)
                refs.append(self.supports[i][0])
        self._keys = keys
        p = {P.shape[0] for P in self.P}
        self._stacked = None
        if len(p) == 1:  # every agent has card U_i = p: one vectorised gap evaluation
            self._stacked = (np.stack(self.P), np.stack(self.sq), np.array(rows, dtype=int),
                             np.array(cols, dtype=int), np.array(refs, dtype=int))

    def events(self, x: np.ndarray):
        """Event functions (positive inside the arc): weights and gaps to not-yet-tied actions."""
        if not hasattr(self, "_keys"):
            self._event_setup()
        w = self.weights(x)
        eta = self.eta(x)
        if self._stacked is not None:
            P, sq, rows, cols, refs = self._stacked
            g = sq - 2.0 * _einsum("npm,nm->np", P, eta)
            return np.concatenate([w, g[rows, cols] - g[rows, refs]]), self._keys
        vals = [w]
        keys = [("w", j, -1) for j in range(w.size)]
        for i in range(self.n):
            oth = self.others[i]
            if not oth:
                continue
            g = self.sq[i] - 2.0 * (self.P[i] @ eta[i])
            vals.append(g[oth] - g[self.supports[i][0]])
            keys.extend(("g", i, c) for c in oth)
        return np.concatenate(vals), keys


def slide_arc(model: Any, x_in: list, t_in: Any, A: list, mode: Mode, opts: Any, tr: Any):
    """Integrate one sliding arc; append its knots to ``tr``; return (t, x, forced, done)."""
    exact = model.exact
    arc = _Arc(model, mode)
    x = np.array([[float(c) for c in v] for v in x_in], dtype=float).reshape(-1)
    t = float(t_in)
    T = math.inf if opts.t_end is None else float(opts.t_end)
    f0, keys = arc.events(x)
    scale = 1.0 + float(np.abs(f0).max(initial=0.0))
    # gap functions starting at ~0 (actions just left) are armed once positive; the weights are
    # positive at the start by construction and always watched
    armed = f0 > SLIDE_ARM_RTOL * scale
    armed[: arc.nw] = True
    # unarmed gaps that leave at first order (an action tied at the arc's start and left, rate
    # r > 0) may rise past the arming level and come back within one step, an event that the
    # step ends miss: a step after which such a gap is unarmed and <= 0 although r * (elapsed
    # time) is well past the arming level is halved
    t_arc = t
    rates = arc.gap_rates(x, keys)
    leaving = ~armed & (rates > SLIDE_ARM_RTOL * scale)
    halvings = SLIDE_LEAVE_HALVINGS  # a count: a gap whose excursion stays below arming is let go
    steps = 0
    forced = [set() for _ in range(model.n)]
    hv = arc.velocity(x)
    h = opts.slide_step / max(float(np.linalg.norm(hv)), TINY) * 0.1 + 0.0
    h = min(h, max(T - t, 0.0)) if math.isfinite(T) else h
    while True:
        done = False
        if t + h >= T:
            h = T - t
            done = True
        x1, err = arc.dp5(x, h)
        sc = SLIDE_ATOL + RTOL * np.maximum(np.abs(x), np.abs(x1))
        en = float(np.max(np.abs(err) / sc)) if err.size else 0.0
        if en > 1.0 and h > STEP_FLOOR_RTOL * (1.0 + t):
            h *= max(0.2, 0.9 * en ** -0.2)
            continue
        f1, _ = arc.events(x1)
        armed_now = armed | (f1 > SLIDE_ARM_RTOL * scale)
        armed_now[: arc.nw] = True
        # left at first order, yet <= 0 at the step's end although it should have armed: it came back
        back = leaving & ~armed_now & (f1 <= 0.0) & (rates * (t + h - t_arc) > SLIDE_LEAVE_FACTOR * SLIDE_ARM_RTOL * scale)
        can_halve = halvings > 0 and h > STEP_FLOOR_RTOL * (1.0 + t)
        hit = armed & (f1 <= 0.0)
        if np.any(back) and not np.any(hit):
            if can_halve:
                halvings -= 1
                h *= 0.5
                continue
            leaving &= armed_now  # never armed: its excursion is below the arming level
        if np.any(hit):
            # locate the first zero of the armed event functions on the step: first on the cubic
            # Hermite interpolant (cheap), then with true DP5 sub-steps on the narrowed bracket
            v0, v1 = arc.velocity(x), arc.velocity(x1)

            def phi_herm(c, x=x, x1=x1, v0=v0, v1=v1, h=h):
                xc = _hermite(x, x1, v0, v1, h, c)
                fv, _ = arc.events(xc)
                return float(np.min(np.where(armed, fv, np.inf))), xc, fv

            def phi_true(c, x=x):
                xc, _e = arc.dp5(x, c)
                fv, _ = arc.events(xc)
                return float(np.min(np.where(armed, fv, np.inf))), xc, fv

            fa = float(np.min(np.where(armed, f0, np.inf)))
            fb = float(np.min(np.where(armed, f1, np.inf)))
            tol_t = opts.time_atol * (1.0 + t) + EVENT_TIME_FLOOR
            a, b, fa2, fb2, _xb, _fb = _illinois(phi_herm, 0.0, h, fa, fb, x1, f1, max(tol_t, HERMITE_RTOL * h), scale)
            # the interpolant is accurate to ~1e-7 h: bracket its root by +-1e-6 h with true steps
            delta = max(HERMITE_BRACKET_RTOL * h, 2.0 * (b - a))
            lo, b = max(0.0, a - delta), min(h, b + delta)
            flo = phi_true(lo)[0] if lo > 0.0 else fa
            hi_f, hi_x, hi_v = phi_true(b) if b < h else (fb, x1, f1)
            if not (flo > 0.0 >= hi_f):  # the interpolant misled us: bracket the whole step
                lo, flo = 0.0, fa
                b, hi_f, hi_x, hi_v = h, fb, x1, f1
            _a, b, _fa, fb, xb, fbv = _illinois(phi_true, lo, b, flo, hi_f, hi_x, hi_v, tol_t, scale)
            if np.any(back & (fbv <= 0.0)) and can_halve:  # it came back before the located event
                halvings -= 1
                h *= 0.5
                continue
            h, x1, f1 = b, xb, fbv
            tol = SLIDE_ARM_RTOL * scale
            for val, (kind, i, c) in zip(f1, keys):
                if kind == "g" and val <= tol:
                    forced[i].add(c)
            # the root is located from the far side (f1 <= 0), so an agent's own actions may sit
            # beyond the tie tolerance of the action just reached: they are nearest up to the
            # event and stay candidates of the next mode (within the geometry tolerance)
            for i in range(model.n):
                if forced[i]:
                    forced[i].update(mode.supports[i])
            _append(model, tr, arc, x, x1, t, h, exact, "event")
            tr.n_events += 1
            return t + h, _to_model(model, x1), forced, False
        _append(model, tr, arc, x, x1, t, h, exact, "t_end" if done else "integration")
        x, t, f0, armed = x1, t + h, f1, armed_now
        steps += 1
        if done:
            tr.status = "t_end"
            return T, _to_model(model, x), forced, True
        if steps >= opts.slide_max_steps:
            tr.status = "max_events"
            tr.message = f"formation sliding arc exceeded {opts.slide_max_steps} integration steps at t={t:.6g}"
            return t, _to_model(model, x), forced, True
        h *= min(5.0, max(0.2, 0.9 * (en if en > 0 else TINY) ** -0.2))


def _hermite(x, x1, v0, v1, h: float, c: float):
    """The cubic Hermite interpolant of a step [0, h] (ends x, x1, slopes v0, v1) at c."""
    s_ = c / h
    return ((2 * s_ - 3) * s_ * s_ + 1) * x + ((s_ - 2) * s_ + 1) * s_ * h * v0 \
        + (3 - 2 * s_) * s_ * s_ * x1 + (s_ - 1) * s_ * s_ * h * v1


def _illinois(fun, a, b, fa, fb, xb, vb, tol, scale):
    """Illinois (modified regula falsi) on [a, b] with fun(a) > 0 >= fun(b)."""
    side = 0
    for _ in range(60):
        if b - a <= tol or abs(fb) <= STEP_FLOOR_RTOL * scale:
            break
        c = b - fb * (b - a) / (fb - fa) if fb != fa else 0.5 * (a + b)
        if not (a < c < b):
            c = 0.5 * (a + b)
        fc, xc, vc = fun(c)
        if fc > 0.0:
            a, fa = c, fc
            if side == -1:
                fb *= 0.5
            side = -1
        else:
            b, fb, xb, vb = c, fc, xc, vc
            if side == 1:
                fa *= 0.5
            side = 1
    return a, b, fa, fb, xb, vb


def _to_model(model: Any, x: np.ndarray) -> list:
    X = x.reshape(model.n, model.m)
    if not model.exact:
        return X.tolist()

    return [[fmpq_from_float(float(c)) for c in row] for row in X]


def _append(model: Any, tr: Any, arc: _Arc, x0: np.ndarray, x1: np.ndarray, t: float, h: float, exact: bool, kind: str) -> None:
    w = arc.weights(x0)
    weights = []
    k = 0
    for i, s in enumerate(arc.supports):
        if len(s) > 1:
            weights.append(tuple(float(v) for v in w[k:k + len(s)]))
            k += len(s)
        else:
            weights.append((1.0,))
    u = ((x1 - x0) / h).reshape(model.n, model.m).tolist() if h > 0 else np.zeros((model.n, model.m)).tolist()
    tr.modes.append(Mode(arc.supports, tuple(weights), u, [], arc.supports))
    tnew = t + h
    if exact:

        tnew = fmpq_from_float(tnew)
    tr.times.append(tnew)
    tr.states.append(_to_model(model, x1))
    tr.kinds.append(kind)
