"""Formation sliding arcs: integrate the equivalent-control ODE on the switching surfaces (private).

While agents slide in the formation loop, eta = -(B (x) I) D_z e is nonlinear in x, so the
weights that keep eta_i on its surfaces vary along the arc.  With the supports fixed, the
weights w(x) solve the square linear system (first-order invariance of each surface and
sum(w_i) = 1)

    <s_l - s_0, (H(x) u(w))_i> = 0  (each sliding agent i, each l >= 1),   u = u_fixed + G w,

and x' = u(w(x)) is integrated with classical RK4 (step ``slide_step / ||H||_F``), each step
projected back onto the surfaces by a minimum-norm Gauss-Newton correction.  The arc ends at
the first step where a weight leaves [0, 1], a new action becomes as near as the current ones,
or t_end; that instant is located by Illinois iteration on the step length.  The result is a
numerical (not certified) solution of the sliding dynamics.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..errors import SolverFailure
from .sim_modes import Mode


class _Arc:
    def __init__(self, model: Any, mode: Mode) -> None:
        self.model = model
        n, m = model.n, model.m
        self.n, self.m = n, m
        self.P = [np.array([[float(c) for c in a] for a in U], dtype=float) for U in model.actions]
        self.sq = [np.sum(P * P, axis=1) for P in self.P]
        self.edges = np.array(model.edges, dtype=int)
        self.d2 = np.array([float(v) for v in model.d2], dtype=float)
        self.supports = mode.supports
        self.sliding = [i for i, s in enumerate(mode.supports) if len(s) > 1]
        uf = np.zeros((n, m))
        for i, s in enumerate(mode.supports):
            if len(s) == 1:
                uf[i] = self.P[i][s[0]]
        self.uf = uf.reshape(-1)
        cols, crow, cval = [], [], []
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
        self.G = np.array(cols).T  # (Nm, nw)
        self.C = np.array(crow)  # (nc, Nm): rows e_i (x) (s_l - s_0)
        self.cval = np.array(cval)
        sums = []
        for i in self.sliding:
            sums.append(len(mode.supports[i]))
        self.sums = sums

    def zeta(self, x: np.ndarray):
        X = x.reshape(self.n, self.m)
        Z = X[self.edges[:, 0]] - X[self.edges[:, 1]]
        E = np.sum(Z * Z, axis=1) - self.d2
        return Z, E

    def eta(self, x: np.ndarray) -> np.ndarray:
        Z, E = self.zeta(x)
        W = E[:, None] * Z
        eta = np.zeros((self.n, self.m))
        np.add.at(eta, self.edges[:, 0], -W)
        np.add.at(eta, self.edges[:, 1], W)
        return eta

    def hessian(self, x: np.ndarray) -> np.ndarray:
        Z, E = self.zeta(x)
        n, m = self.n, self.m
        H = np.zeros((n * m, n * m))
        I = np.eye(m)
        for k, (p, q) in enumerate(self.edges):
            blk = E[k] * I + 2.0 * np.outer(Z[k], Z[k])
            sp, sq_ = slice(p * m, (p + 1) * m), slice(q * m, (q + 1) * m)
            H[sp, sp] += blk
            H[sq_, sq_] += blk
            H[sp, sq_] -= blk
            H[sq_, sp] -= blk
        return H

    def weights(self, x: np.ndarray, H: np.ndarray | None = None) -> np.ndarray:
        if H is None:
            H = self.hessian(x)
        CH = self.C @ H
        A = CH @ self.G
        rhs = -(CH @ self.uf)
        nw = self.G.shape[1]
        rows = [A]
        r2 = []
        k = 0
        for cnt in self.sums:
            row = np.zeros(nw)
            row[k:k + cnt] = 1.0
            r2.append(row)
            k += cnt
        # order rows agent by agent is irrelevant for a square solve
        M = np.vstack(rows + [np.array(r2)])
        b = np.concatenate([rhs, np.ones(len(self.sums))])
        try:
            w = np.linalg.solve(M, b)
        except np.linalg.LinAlgError:
            raise SolverFailure("formation sliding: the equivalent-control system is singular "
                                "(the sliding surfaces are not transversal here)") from None
        return w

    def velocity(self, x: np.ndarray) -> np.ndarray:
        return self.uf + self.G @ self.weights(x)

    def project(self, x: np.ndarray) -> np.ndarray:
        for _ in range(3):
            g = 2.0 * (self.C @ self.eta(x).reshape(-1)) * -1.0 + self.cval  # 2<s0 - s_l, eta> + |s_l|^2 - |s0|^2
            if np.max(np.abs(g), initial=0.0) <= 1e-15 * (1.0 + np.abs(self.cval).max(initial=0.0)):
                break
            J = 2.0 * (self.C @ self.hessian(x))  # dg/dx = -2 C d(eta)/dx = 2 C H
            try:
                x = x - J.T @ np.linalg.solve(J @ J.T, g)
            except np.linalg.LinAlgError:
                break
        return x

    def rk4(self, x: np.ndarray, h: float) -> np.ndarray:
        k1 = self.velocity(x)
        k2 = self.velocity(x + 0.5 * h * k1)
        k3 = self.velocity(x + 0.5 * h * k2)
        k4 = self.velocity(x + h * k3)
        return self.project(x + (h / 6.0) * (k1 + 2 * k2 + 2 * k3 + k4))

    def events(self, x: np.ndarray):
        """Event functions (positive inside the arc): weights and gaps to not-yet-tied actions."""
        w = self.weights(x)
        eta = self.eta(x)
        vals = [w]
        keys = [("w", j, -1) for j in range(w.size)]
        gaps = []
        for i in range(self.n):
            g = self.sq[i] - 2.0 * (self.P[i] @ eta[i])
            s0 = self.supports[i][0]
            for c in range(g.size):
                if c in self.supports[i]:
                    continue
                gaps.append(g[c] - g[s0])
                keys.append(("g", i, c))
        return np.concatenate([w, np.array(gaps)]), keys


def slide_arc(model: Any, x_in: list, t_in: Any, A: list, mode: Mode, opts: Any, tr: Any):
    """Integrate one sliding arc; append its knots to ``tr``; return (t, x, forced, done)."""
    exact = model.exact
    arc = _Arc(model, mode)
    x = np.array([[float(c) for c in v] for v in x_in], dtype=float).reshape(-1)
    t = float(t_in)
    T = float(opts.t_end)
    f0, keys = arc.events(x)
    scale = 1.0 + float(np.abs(f0).max(initial=0.0))
    armed = f0 > 1e-9 * scale  # functions starting at ~0 (actions just left) are armed once positive
    steps = 0
    forced = [set() for _ in range(model.n)]
    while True:
        H = arc.hessian(x)
        h = opts.slide_step / max(np.linalg.norm(H), 1e-300)
        done = False
        if t + h >= T:
            h = T - t
            done = True
        x1 = arc.rk4(x, h)
        f1, _ = arc.events(x1)
        armed_now = armed | (f1 > 1e-9 * scale)
        hit = armed & (f1 <= 0.0)
        if np.any(hit):
            # Illinois on the step length for the first event function to reach 0
            a, b = 0.0, h
            fa = float(np.min(np.where(armed, f0, np.inf)))
            fb = float(np.min(np.where(armed, f1, np.inf)))
            side = 0
            xb = x1
            for _ in range(60):
                c = b - fb * (b - a) / (fb - fa) if fb != fa else 0.5 * (a + b)
                if not (a < c < b):
                    c = 0.5 * (a + b)
                xc = arc.rk4(x, c)
                fcv, _ = arc.events(xc)
                fc = float(np.min(np.where(armed, fcv, np.inf)))
                if fc > 0.0:
                    a, fa = c, fc
                    if side == -1:
                        fb *= 0.5
                    side = -1
                else:
                    b, fb, xb, f1 = c, fc, xc, fcv
                    if side == 1:
                        fa *= 0.5
                    side = 1
                if b - a <= opts.time_atol * (1.0 + t) + 1e-15 or abs(fb) <= 1e-14 * scale:
                    break
            h, x1 = b, xb
            tol = 1e-9 * scale
            for val, (kind, i, c) in zip(f1, keys):
                if kind == "g" and val <= tol:
                    forced[i].add(c)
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


def _to_model(model: Any, x: np.ndarray) -> list:
    X = x.reshape(model.n, model.m)
    if not model.exact:
        return X.tolist()
    from ..exact import fmpq_from_float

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
        from ..exact import fmpq_from_float

        tnew = fmpq_from_float(tnew)
    tr.times.append(tnew)
    tr.states.append(_to_model(model, x1))
    tr.kinds.append(kind)
